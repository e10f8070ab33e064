#!/usr/bin/python3
"""A stand-in robot for test_robot_mode.py: replays the real Hokuyo bag's scans (re-stamped
to now) on --scan-topic, publishes a stationary odometry and tf (map->odom->base_link->laser)
at 10 Hz for --seconds, records cmd_vel, and prints one JSON line with what it saw."""
import argparse
import json
import math
import os
import time

import rosbag
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped, Twist
from nav_msgs.msg import Odometry

from dln import REPO

BAG = os.path.join(REPO, "test", "data", "leg_tracker_demo_stationary_simple_environment.bag")


def tf(parent, child, stamp, x=0.0, y=0.0):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y = x, y
    t.transform.rotation.w = 1.0
    return t


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--scan-topic", default="/front/scan")
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--x", type=float, default=10.0)
    p.add_argument("--y", type=float, default=8.0)
    args = p.parse_args()
    rospy.init_node("robot_replay", disable_signals=True)
    scans = [m for _, m, _ in rosbag.Bag(BAG).read_messages(topics=["/scan"])]
    from sensor_msgs.msg import LaserScan
    scan_pub = rospy.Publisher(args.scan_topic, LaserScan, queue_size=10)
    odom_pub = rospy.Publisher("/odom", Odometry, queue_size=10)
    cmds = []
    rospy.Subscriber("/cmd_vel", Twist, lambda m: cmds.append((m.linear.x, m.angular.z)))
    br = tf2_ros.TransformBroadcaster()
    tf2_ros.StaticTransformBroadcaster().sendTransform(tf("base_link", "laser", rospy.Time(0), 0.25))
    time.sleep(2.0)
    t0 = time.time()
    i = 0
    while time.time() - t0 < args.seconds:
        now = rospy.Time.now()
        br.sendTransform([tf("map", "odom", now), tf("odom", "base_link", now, args.x, args.y)])
        o = Odometry()
        o.header.stamp, o.header.frame_id, o.child_frame_id = now, "odom", "base_link"
        o.pose.pose.position.x, o.pose.pose.position.y = args.x, args.y
        o.pose.pose.orientation.w = 1.0
        odom_pub.publish(o)
        s = scans[i % len(scans)]
        s.header.stamp = now
        scan_pub.publish(s)
        i += 1
        time.sleep(0.1)
    time.sleep(0.5)
    finite = all(math.isfinite(v) and math.isfinite(w) for v, w in cmds)
    print(json.dumps({"scans": i, "cmds": len(cmds), "finite": finite,
                      "max_v": max((abs(v) for v, _ in cmds), default=0.0),
                      "max_w": max((abs(w) for _, w in cmds), default=0.0),
                      "moving": sum(1 for v, w in cmds if v != 0.0 or w != 0.0)}), flush=True)


if __name__ == "__main__":
    main()
