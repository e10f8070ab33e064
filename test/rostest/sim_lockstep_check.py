#!/usr/bin/python3
"""rostest: the lockstep protocol of sim_node, seen from the controller's side."""
import queue
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from deep_local_nav.msg import SimState
from deep_local_nav.srv import LoadScenario

CONTROL_PERIOD = 0.1


class Lockstep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("sim_lockstep_check")
        cls.ticks = queue.Queue()
        cls.sub = rospy.Subscriber("odom", Odometry, cls.ticks.put, queue_size=1000, tcp_nodelay=True)
        cls.states = queue.Queue()
        cls.state_sub = rospy.Subscriber("sim/state", SimState, cls.states.put, queue_size=1000)
        cls.pub = rospy.Publisher("cmd_vel", Twist, queue_size=10, tcp_nodelay=True)
        cls.first = cls.ticks.get(timeout=60.0)  # the sim starts once our publisher exists

    def command(self, v, w=0.0):
        """Sends one command and returns the odometry of the tick it produced."""
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        self.pub.publish(msg)
        return self.ticks.get(timeout=10.0)

    def drain(self):
        while not self.ticks.empty():
            self.ticks.get()

    def test_1_n_commands_advance_clock_by_n_periods(self):
        start = self.first.header.stamp.to_sec()
        n = 40
        last = None
        for i in range(n):
            last = self.command(0.3)
            self.assertAlmostEqual(last.header.stamp.to_sec() - start, (i + 1) * CONTROL_PERIOD, places=6)
        self.assertAlmostEqual(last.header.stamp.to_sec() - start, n * CONTROL_PERIOD, places=6)
        self.assertAlmostEqual(last.twist.twist.linear.x, 0.3, places=2)

    def test_2_no_command_no_tick(self):
        time.sleep(1.0)
        self.assertTrue(self.ticks.empty(), "the sim advanced without a command")

    def test_3_nan_is_ignored_and_limits_clamp(self):
        before = self.command(0.3)
        after = self.command(float("nan"))
        self.assertAlmostEqual(after.header.stamp.to_sec() - before.header.stamp.to_sec(), CONTROL_PERIOD, places=6)
        self.assertAlmostEqual(after.twist.twist.linear.x, 0.3, places=2)  # kept the last valid command
        for _ in range(8):
            odom = self.command(5.0, 0.0)
        self.assertLessEqual(abs(odom.twist.twist.linear.x), 0.6 + 1e-3)
        self.assertGreater(abs(odom.twist.twist.linear.x), 0.55)
        for _ in range(12):
            odom = self.command(0.0, 9.0)
        self.assertLessEqual(abs(odom.twist.twist.angular.z), 1.2 + 1e-3)
        self.assertGreater(abs(odom.twist.twist.angular.z), 1.1)

    def test_4_load_scenario_starts_a_new_episode_with_monotonic_clock(self):
        last = self.command(0.0)
        rospy.wait_for_service("sim/load_scenario", timeout=10.0)
        load = rospy.ServiceProxy("sim/load_scenario", LoadScenario)
        bad = load("/nonexistent/scenario.yaml")
        self.assertFalse(bad.ok)
        self.assertIn("/nonexistent/scenario.yaml", bad.message)
        reply = load(rospy.get_param("~scenario"))
        self.assertTrue(reply.ok, reply.message)
        self.assertEqual(reply.episode, 2)
        first_of_new = self.ticks.get(timeout=10.0)
        self.assertGreater(first_of_new.header.stamp.to_sec(), last.header.stamp.to_sec())
        self.assertAlmostEqual(first_of_new.pose.pose.position.x, 0.0, places=6)  # odometry restarts
        while True:
            state = self.states.get(timeout=10.0)
            if state.episode == 2:
                break
        self.assertEqual(state.tick, 0)
        self.assertAlmostEqual(state.robot_pose.position.x, 9.0, places=3)


if __name__ == "__main__":
    rostest.rosrun("deep_local_nav", "sim_lockstep", Lockstep)
