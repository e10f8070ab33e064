#!/usr/bin/python3
"""rostest: topics, types, frames, rates and tf tree of sim_node + map_server_node."""
import math
import threading
import unittest

import rospy
import rostest
import rostopic
import tf2_ros
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from deep_local_nav.msg import SimState, TrackedPersons

CONTROL_PERIOD = 0.1


class Collector:
    """Keeps the messages of one topic."""

    def __init__(self, topic, msg_type, keep=60):
        self.msgs = []
        self.keep = keep
        self.event = threading.Event()
        self.sub = rospy.Subscriber(topic, msg_type, self._on_msg, queue_size=100)

    def _on_msg(self, msg):
        if len(self.msgs) < self.keep:
            self.msgs.append(msg)
        else:
            self.event.set()

    def wait(self, timeout=30.0):
        return self.event.wait(timeout)


class SimContract(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("sim_contract_check")
        cls.scan = Collector("scan", LaserScan)
        cls.odom = Collector("odom", Odometry)
        cls.persons = Collector("tracked_persons", TrackedPersons)
        cls.state = Collector("sim/state", SimState)
        cls.clock = Collector("clock", Clock)
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        for c in (cls.scan, cls.odom, cls.persons, cls.state, cls.clock):
            assert c.wait(60.0), f"no {c.keep} messages on {c.sub.name} within 60 s"

    def test_topic_types(self):
        expected = {
            "/clock": "rosgraph_msgs/Clock",
            "/scan": "sensor_msgs/LaserScan",
            "/odom": "nav_msgs/Odometry",
            "/tracked_persons": "deep_local_nav/TrackedPersons",
            "/sim/state": "deep_local_nav/SimState",
            "/map": "nav_msgs/OccupancyGrid",
            "/tf": "tf2_msgs/TFMessage",
            "/tf_static": "tf2_msgs/TFMessage",
        }
        for topic, type_name in expected.items():
            actual, _, _ = rostopic.get_topic_type(topic)
            self.assertEqual(actual, type_name, topic)

    def test_frames(self):
        scan = self.scan.msgs[-1]
        self.assertEqual(scan.header.frame_id, "laser")
        self.assertEqual(len(scan.ranges), 1080)
        self.assertAlmostEqual(scan.angle_max - scan.angle_min, math.radians(270), places=5)
        odom = self.odom.msgs[-1]
        self.assertEqual((odom.header.frame_id, odom.child_frame_id), ("odom", "base_link"))
        self.assertEqual(self.persons.msgs[-1].header.frame_id, "odom")
        self.assertEqual(self.state.msgs[-1].header.frame_id, "map")
        self.assertGreater(len(self.persons.msgs[-1].persons), 0, "people within the tracking radius")
        self.assertEqual(len(self.state.msgs[-1].persons), 3)

    def test_map_is_latched_in_map_frame(self):
        grid = rospy.wait_for_message("map", OccupancyGrid, timeout=10.0)
        self.assertEqual(grid.header.frame_id, "map")
        self.assertAlmostEqual(grid.info.resolution, 0.05, places=6)
        self.assertEqual(len(grid.data), grid.info.width * grid.info.height)

    def test_rates_in_sim_time(self):
        # One message per control tick on every sensor topic, stamped 0.1 s apart.
        for collector in (self.scan, self.odom, self.persons, self.state):
            stamps = [m.header.stamp.to_sec() for m in collector.msgs]
            steps = [b - a for a, b in zip(stamps, stamps[1:])]
            for step in steps:
                self.assertAlmostEqual(step, CONTROL_PERIOD, places=6, msg=collector.sub.name)
        # The same tick carries the same stamp on each topic: a scan received now has an
        # odometry message of its stamp. (The collected windows need not overlap: each holds
        # the first 60 messages after its own subscription connected, and under load those can
        # be more than 60 ticks apart.)
        odom_stamps = []
        sub = rospy.Subscriber("odom", Odometry, lambda m: odom_stamps.append(m.header.stamp), queue_size=100)
        try:
            rospy.sleep(0.5)   # sim time: the odometry subscription is usually connected by then
            # under load it may connect later than a scan subscription: take a scan of a tick
            # the odometry subscription has seen or passed
            for _ in range(50):
                scan = rospy.wait_for_message("scan", LaserScan, timeout=10.0)
                if odom_stamps and scan.header.stamp >= odom_stamps[0]:
                    break
            deadline = rospy.Time.now() + rospy.Duration(5.0)
            while not (odom_stamps and odom_stamps[-1] >= scan.header.stamp) and rospy.Time.now() < deadline:
                rospy.sleep(0.1)
            self.assertIn(scan.header.stamp, odom_stamps)
        finally:
            sub.unregister()

    def test_tf_tree_is_complete(self):
        # A scan (and below, a state) sent now, not one of the collected ones: those can be
        # older than the listener's first transform, whose subscription may connect later
        # (60 ticks are a fraction of a second of wall time here)
        stamp = rospy.wait_for_message("scan", LaserScan, timeout=10.0).header.stamp
        for parent, child in (("map", "odom"), ("odom", "base_link"), ("base_link", "laser"), ("map", "laser")):
            t = self.tf_buffer.lookup_transform(parent, child, stamp, rospy.Duration(5.0))
            self.assertEqual(t.header.frame_id, parent)
        laser = self.tf_buffer.lookup_transform("base_link", "laser", rospy.Time(0), rospy.Duration(5.0))
        self.assertAlmostEqual(laser.transform.translation.x, 0.25, places=6)
        self.assertAlmostEqual(laser.transform.translation.z, 0.30, places=6)
        # map -> base_link through tf equals the simulator's true pose (no odometry noise).
        state = rospy.wait_for_message("sim/state", SimState, timeout=10.0)
        mb = self.tf_buffer.lookup_transform("map", "base_link", state.header.stamp, rospy.Duration(5.0))
        self.assertAlmostEqual(mb.transform.translation.x, state.robot_pose.position.x, places=3)
        self.assertAlmostEqual(mb.transform.translation.y, state.robot_pose.position.y, places=3)

    def test_robot_moves_under_the_controller(self):
        first, last = self.state.msgs[0], self.state.msgs[-1]
        moved = math.hypot(last.robot_pose.position.x - first.robot_pose.position.x,
                           last.robot_pose.position.y - first.robot_pose.position.y)
        self.assertGreater(moved, 0.1)
        self.assertEqual(last.missed_deadlines, 0)


if __name__ == "__main__":
    rostest.rosrun("deep_local_nav", "sim_contract", SimContract)
