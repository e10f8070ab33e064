#!/usr/bin/python3
"""rostest: global_planner_node against the simulator and the map server."""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry, Path

from deep_local_nav.msg import PlannerStatus, SimState

ROBOT_RADIUS = 0.45


class Latest:
    def __init__(self, topic, msg_type, keep=400):
        self.lock = threading.Lock()
        self.msgs = []
        self.keep = keep
        rospy.Subscriber(topic, msg_type, self.on_msg, queue_size=100)

    def on_msg(self, msg):
        with self.lock:
            self.msgs.append((time.time(), msg))
            del self.msgs[:-self.keep]

    def since(self, wall):
        with self.lock:
            return [m for t, m in self.msgs if t >= wall]

    def wait_for(self, predicate, timeout, since=0.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            for m in self.since(since):
                if predicate(m):
                    return m
            time.sleep(0.01)
        return None


class GlobalPlannerCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("global_planner_check")
        cls.grid = rospy.wait_for_message("map", OccupancyGrid, timeout=30.0)
        cls.plan = Latest("global_plan", Path)
        cls.sampled = Latest("global_plan/sampled", Path)
        cls.subgoal = Latest("global_plan/subgoal", PoseStamped)
        cls.status = Latest("global_plan/status", PlannerStatus)
        cls.odom = Latest("odom", Odometry)
        cls.state = Latest("sim/state", SimState)
        cls.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber("global_plan/sampled", Path, cls.drive, queue_size=10, tcp_nodelay=True)
        cls.goal_pub = rospy.Publisher("move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        deadline = time.time() + 30
        while cls.goal_pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        assert cls.odom.wait_for(lambda m: True, 30.0), "no odometry"

    @classmethod
    def drive(cls, g):
        """The lockstep partner: creep forward, one command per G."""
        cmd = Twist()
        cmd.linear.x = 0.1
        cls.cmd_pub.publish(cmd)

    def send_goal(self, x, y):
        goal = PoseStamped()
        goal.header.frame_id = "map"
        goal.header.stamp = rospy.Time.now()
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        sent = time.time()
        self.goal_pub.publish(goal)
        return sent

    def occupied_points(self):
        info = self.grid.info
        data = np.array(self.grid.data, dtype=np.int16).reshape(info.height, info.width)
        rows, cols = np.nonzero((data >= 65) | (data < 0))
        xs = info.origin.position.x + (cols + 0.5) * info.resolution
        ys = info.origin.position.y + (rows + 0.5) * info.resolution
        return xs, ys

    def test_1_goal_gives_a_collision_free_plan_within_one_second(self):
        sent = self.send_goal(20.5, 16.6)
        plan = self.plan.wait_for(lambda m: len(m.poses) > 0, 1.0, since=sent)
        self.assertIsNotNone(plan, "no global_plan within 1 s of the goal")
        self.assertEqual(plan.header.frame_id, "map")
        end = plan.poses[-1].pose.position
        self.assertAlmostEqual(end.x, 20.5, places=6)
        self.assertAlmostEqual(end.y, 16.6, places=6)
        xs, ys = self.occupied_points()
        for pose in plan.poses:
            p = pose.pose.position
            clearance = np.min(np.hypot(xs - p.x, ys - p.y))
            self.assertGreaterEqual(clearance, ROBOT_RADIUS - 1e-3, f"path point ({p.x:.2f}, {p.y:.2f})")
        status = self.status.wait_for(lambda m: m.state == PlannerStatus.FOLLOWING, 2.0, since=sent)
        self.assertIsNotNone(status)

    def test_2_g_and_subgoal_arrive_for_each_odom_with_its_stamp(self):
        time.sleep(1.0)
        start = time.time()
        time.sleep(1.0)
        odoms = [m.header.stamp for m in self.odom.since(start)][5:-5]
        self.assertGreater(len(odoms), 20)
        sampled = {m.header.stamp: m for m in self.sampled.since(start - 1.0)}
        subgoals = {m.header.stamp for m in self.subgoal.since(start - 1.0)}
        states = self.state.since(start)
        self.assertEqual(states[-1].missed_deadlines, states[0].missed_deadlines, "lockstep waited in vain for G")
        for stamp in odoms:
            self.assertIn(stamp, sampled, f"no G for the odometry at {stamp.to_sec():.1f}")
            self.assertIn(stamp, subgoals)
            g = sampled[stamp]
            self.assertEqual(len(g.poses), 10)
            self.assertEqual(g.header.frame_id, "map")
            pts = [(p.pose.position.x, p.pose.position.y) for p in g.poses]
            for a, b in zip(pts, pts[1:]):
                gap = math.hypot(b[0] - a[0], b[1] - a[1])
                # 0.5 m apart along the path (exact checks in gtest); a chord of a bend is shorter.
                self.assertTrue(gap >= 0.35 or gap == 0.0 or b == pts[-1], f"G spacing {gap:.3f}")

    def test_3_unreachable_goal_fails_and_the_node_keeps_running(self):
        sent = self.send_goal(12.85, 11.55)  # inside a round pillar
        status = self.status.wait_for(lambda m: m.state == PlannerStatus.FAILED, 2.0, since=sent)
        self.assertIsNotNone(status, "no FAILED status for a goal inside a pillar")
        self.assertIn("goal", status.reason)
        self.assertIsNotNone(self.plan.wait_for(lambda m: len(m.poses) == 0, 1.0, since=sent))
        self.assertEqual(len(self.plan.since(0.0)[-1].poses), 0, "a failed goal must leave no path")
        time.sleep(0.5)
        late = time.time()
        time.sleep(0.5)
        self.assertEqual(self.sampled.since(late), [], "G published for a failed goal")
        sent = self.send_goal(60.0, 5.0)  # outside the map
        status = self.status.wait_for(lambda m: m.state == PlannerStatus.FAILED and "outside" in m.reason, 2.0,
                                      since=sent)
        self.assertIsNotNone(status)
        # Still alive: a reachable goal plans again.
        sent = self.send_goal(20.5, 16.6)
        self.assertIsNotNone(self.plan.wait_for(lambda m: len(m.poses) > 0, 2.0, since=sent))
        self.assertIsNotNone(self.sampled.wait_for(lambda m: len(m.poses) == 10, 2.0, since=sent))

    def test_4_a_sensed_obstacle_on_the_path_makes_it_replan_round_it(self):
        # contract.yaml's box (0.6 m, at (14.2, 9.0)) is not in the static map; the static
        # plan to (16.5, 9.0) runs straight through it.
        box_x, box_y, half = 14.2, 9.0, 0.3
        sent = self.send_goal(16.5, 9.0)
        status = self.status.wait_for(lambda m: m.state == PlannerStatus.FOLLOWING
                                      and "blocked by a sensed obstacle" in m.reason, 5.0, since=sent)
        self.assertIsNotNone(status, "no replan for the box that the lidar sees on the path")
        self.assertGreaterEqual(status.plans, 2)
        time.sleep(0.3)
        plan = self.plan.since(sent)[-1]
        self.assertGreater(len(plan.poses), 0)
        for pose in plan.poses:
            p = pose.pose.position
            dx, dy = max(abs(p.x - box_x) - half, 0.0), max(abs(p.y - box_y) - half, 0.0)
            # the lethal rule counts from the hit cells' centres: half a cell of slack
            self.assertGreaterEqual(math.hypot(dx, dy), ROBOT_RADIUS - 0.05,
                                    f"replanned path point ({p.x:.2f}, {p.y:.2f}) next to the box")
        costmap = rospy.wait_for_message("global_plan/costmap", OccupancyGrid, timeout=5.0)
        info = costmap.info
        col = int((box_x - half - info.origin.position.x) / info.resolution)   # the box's sensed face
        row = int((box_y - info.origin.position.y) / info.resolution)
        self.assertGreaterEqual(max(costmap.data[row * info.width + c] for c in range(col - 2, col + 3)), 99)


if __name__ == "__main__":
    rostest.rosrun("deep_local_nav", "global_planner_node", GlobalPlannerCheck)
