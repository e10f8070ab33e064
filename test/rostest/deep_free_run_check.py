#!/usr/bin/python3
"""rostest: deep_nav_node free-running (wall time, as on a real robot) on synthetic inputs.

Publishes at 10 Hz what a robot and the planner would (scan of an open corridor, odom,
tf map->odom->base_link->laser, tracked_persons, a straight global plan, G and the sub-goal
4 m ahead), then:
1. the policy (~method) commands motion: some cmd_vel with v > ~min_v;
2. every command is within the limits (|v| <= 0.6, |w| <= 1.2);
3. the scan stops (the rest goes on): the first zero command comes at most ~max_stop_delay
   (0.5 s) after the last scan, and the robot stays stopped;
4. what rviz shows (deep_nav/markers): the footprint at the robot, and each tracked person
   (two, one walking) as a body and an id label at a position the tracker sent for that id;
   with ~expect_local_plan (proposed): local_plan holds 5 poses in map, and attention's
   a_* and b_* each sum to 1, with attention bars and labels among the markers.
"""
import math
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan

from visualization_msgs.msg import MarkerArray

from deep_local_nav.msg import Attention, PlannerStatus, TrackedPerson, TrackedPersons

PEOPLE = {7: (3.0, 2.0), 12: (4.0, -2.5)}   # id: start (x, y) in odom; 7 walks along +y


def transform(parent, child, stamp, x=0.0):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x = x
    t.transform.rotation.w = 1.0
    return t


def path(stamp, xs):
    p = Path()
    p.header.stamp, p.header.frame_id = stamp, "map"
    for x in xs:
        ps = PoseStamped()
        ps.header = p.header
        ps.pose.position.x = x
        ps.pose.orientation.w = 1.0
        p.poses.append(ps)
    return p


class FreeRunCheck(unittest.TestCase):
    def test_free_run(self):
        rospy.init_node("deep_free_run_check")
        min_v = rospy.get_param("~min_v", 0.05)
        max_delay = rospy.get_param("~max_stop_delay", 0.5)
        expect_local_plan = bool(rospy.get_param("~expect_local_plan", False))
        cmds, lock = [], threading.Lock()
        seen = {"markers": [], "local_plan": [], "attention": []}
        rospy.Subscriber("cmd_vel", Twist, lambda m: cmds.append((time.time(), m.linear.x, m.angular.z)))
        rospy.Subscriber("deep_nav/markers", MarkerArray, lambda m: seen["markers"].append(m))
        rospy.Subscriber("local_plan", Path, lambda m: seen["local_plan"].append(m))
        rospy.Subscriber("attention", Attention, lambda m: seen["attention"].append(m))
        sent_people = {pid: set() for pid in PEOPLE}
        pubs = {
            "scan": rospy.Publisher("scan", LaserScan, queue_size=10),
            "odom": rospy.Publisher("odom", Odometry, queue_size=10),
            "people": rospy.Publisher("tracked_persons", TrackedPersons, queue_size=10),
            "G": rospy.Publisher("global_plan/sampled", Path, queue_size=10),
            "sub": rospy.Publisher("global_plan/subgoal", PoseStamped, queue_size=10),
            "plan": rospy.Publisher("global_plan", Path, queue_size=1, latch=True),
            "status": rospy.Publisher("global_plan/status", PlannerStatus, queue_size=1, latch=True),
        }
        tf_pub = tf2_ros.TransformBroadcaster()
        static = tf2_ros.StaticTransformBroadcaster()
        static.sendTransform(transform("base_link", "laser", rospy.Time(0), 0.2))
        deadline = time.time() + 20
        while pubs["scan"].get_num_connections() == 0 or pubs["G"].get_num_connections() == 0:
            self.assertLess(time.time(), deadline, "deep_nav_node did not subscribe")
            time.sleep(0.05)
        status = PlannerStatus()
        status.state = PlannerStatus.PLANNING
        pubs["status"].publish(status)
        pubs["plan"].publish(path(rospy.Time.now(), [0.5 * i for i in range(21)]))
        time.sleep(0.5)
        last_scan = None
        t_end = time.time() + 6.0
        stop_scan_at = time.time() + 3.0
        while time.time() < t_end:
            now = rospy.Time.now()
            tf_pub.sendTransform([transform("map", "odom", now), transform("odom", "base_link", now)])
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id, odom.child_frame_id = now, "odom", "base_link"
            odom.pose.pose.orientation.w = 1.0
            odom.twist.twist.linear.x = 0.3
            pubs["odom"].publish(odom)
            people = TrackedPersons()
            people.header.stamp, people.header.frame_id = now, "odom"
            for pid, (x, y) in PEOPLE.items():
                person = TrackedPerson(id=pid)
                person.pose.position.x = x
                person.pose.position.y = y + (0.2 * (6.0 - (t_end - time.time())) if pid == 7 else 0.0)
                person.pose.orientation.w = 1.0
                people.persons.append(person)
                sent_people[pid].add((person.pose.position.x, person.pose.position.y))
            pubs["people"].publish(people)
            pubs["G"].publish(path(now, [0.5 * i for i in range(10)]))
            sub = PoseStamped()
            sub.header.stamp, sub.header.frame_id = now, "map"
            sub.pose.position.x = 2.0
            sub.pose.orientation.w = 1.0
            pubs["sub"].publish(sub)
            if time.time() < stop_scan_at:
                scan = LaserScan()
                scan.header.stamp, scan.header.frame_id = now, "laser"
                scan.angle_min, scan.angle_max = -2.35619449, 2.35619449
                scan.angle_increment = 4.71238898 / 1079
                scan.range_min, scan.range_max = 0.05, 25.0
                # a 3 m wide corridor along x: side walls at +-1.5 m
                scan.ranges = [min(25.0, 1.5 / max(abs(math.sin(scan.angle_min + i * scan.angle_increment)), 1e-3))
                               for i in range(1080)]
                pubs["scan"].publish(scan)
                last_scan = time.time()
            time.sleep(0.1)
        before = [c for c in cmds if c[0] <= last_scan]
        after = [c for c in cmds if c[0] > last_scan]
        self.assertGreater(len(before), 10, "too few commands while inputs flowed")
        self.assertTrue(any(v > min_v for _, v, _ in before), f"no forward motion: {before[-5:]}")
        for _, v, w in cmds:
            self.assertLessEqual(abs(v), 0.6 + 1e-6)
            self.assertLessEqual(abs(w), 1.2 + 1e-6)
        zeros = [c for c in after if c[1] == 0.0 and c[2] == 0.0]
        self.assertTrue(zeros, "no zero command after the scan stopped")
        delay = zeros[0][0] - last_scan
        rospy.loginfo("deep_free_run_check: zero command %.3f s after the last scan", delay)
        self.assertLessEqual(delay, max_delay)
        moving_after = [c for c in after if c[0] > zeros[0][0] and (c[1] != 0.0 or c[2] != 0.0)]
        self.assertFalse(moving_after, "moved again without a scan")
        self.check_viz(seen, sent_people, expect_local_plan)

    def check_viz(self, seen, sent_people, expect_local_plan):
        self.assertGreaterEqual(len(seen["markers"]), 3, "deep_nav/markers: fewer than 3 arrays in 3 s (2 Hz)")
        for k, array in enumerate(seen["markers"]):
            by_ns = {}
            for m in array.markers:
                by_ns.setdefault(m.ns, []).append(m)
            fp = by_ns["footprint"][0]
            self.assertEqual(fp.header.frame_id, "map")
            self.assertAlmostEqual(fp.pose.position.x, 0.0)   # the robot stays at the map's origin here
            bodies = {m.id: (m.pose.position.x, m.pose.position.y) for m in by_ns.get("people", [])}
            labels = {m.id: (m.text, m.pose.position.x, m.pose.position.y) for m in by_ns.get("people_ids", [])}
            # the first array may come before the first people message (free-running)
            self.assertTrue(set(bodies) <= set(PEOPLE), f"people markers {sorted(bodies)}")
            if k > 0:
                self.assertEqual(set(bodies), set(PEOPLE), f"people markers {sorted(bodies)} (array {k})")
            for pid, xy in bodies.items():
                self.assertIn(xy, sent_people[pid], f"person {pid}'s marker at {xy}: never sent there")
                self.assertEqual(labels[pid], (str(pid),) + xy, f"person {pid}'s label")
            if expect_local_plan:
                self.assertEqual(len(by_ns.get("attention", [])), 7)
                self.assertEqual(len(by_ns.get("attention_labels", [])), 7)
        if expect_local_plan:
            self.assertGreater(len(seen["local_plan"]), 10, "too few local_plan messages")
            for path in seen["local_plan"]:
                self.assertEqual((path.header.frame_id, len(path.poses)), ("map", 5))
                for ps in path.poses:
                    self.assertTrue(all(map(math.isfinite, (ps.pose.position.x, ps.pose.position.y))))
                    self.assertAlmostEqual(math.hypot(ps.pose.orientation.z, ps.pose.orientation.w), 1.0, places=6)
            self.assertGreater(len(seen["attention"]), 10, "too few attention messages")
            for a in seen["attention"]:
                self.assertAlmostEqual(a.a_g + a.a_r + a.a_h + a.a_o, 1.0, places=4)
                self.assertAlmostEqual(a.b_l + a.b_r + a.b_g, 1.0, places=4)


if __name__ == "__main__":
    rostest.rosrun("deep_local_nav", "deep_free_run_check", FreeRunCheck)
