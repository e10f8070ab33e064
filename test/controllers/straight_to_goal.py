#!/usr/bin/python3
"""A controller outside the dln package, for --method external (docs/external_controller.md).

It follows the planner's waypoints G (global_plan/sampled, map frame): it heads for the first
waypoint at least ~lookahead metres from the robot, turning with a proportional gain and
slowing while it turns and near the goal. The robot's map pose is odom's pose composed with
tf's map -> odom. It answers each G once, with the odometry of the same stamp (the planner
stamps G like the odom it answers), so it also speaks the lockstep protocol
(--controller-lockstep): one cmd_vel per tick, after that tick's inputs. ~silent:=true
advertises cmd_vel and never publishes (a controller that hangs).
"""
import math
import threading

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry, Path
from tf2_msgs.msg import TFMessage


def yaw_of(q):
    """The yaw of a quaternion (rotation about z only, as on a planar robot)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def compose(a, b):
    """Pose b (x, y, yaw) given in frame a, expressed in a's parent."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def command(robot, waypoints, speed, lookahead, max_w):
    """(v, w) towards the first waypoint at least `lookahead` from the robot (else the last)."""
    target = next((p for p in waypoints if math.hypot(p[0] - robot[0], p[1] - robot[1]) >= lookahead),
                  waypoints[-1])
    goal = waypoints[-1]
    err = math.atan2(target[1] - robot[1], target[0] - robot[0]) - robot[2]
    err = math.atan2(math.sin(err), math.cos(err))
    w = max(-max_w, min(max_w, 1.5 * err))
    v = speed * max(0.0, math.cos(err)) * min(1.0, math.hypot(goal[0] - robot[0], goal[1] - robot[1]))
    return v, w


class StraightToGoal:
    """The node: the latest map -> odom, odometry by stamp, one answer per G."""

    def __init__(self):
        self.speed = float(rospy.get_param("~speed", 0.5))
        self.lookahead = float(rospy.get_param("~lookahead", 1.0))
        self.max_w = float(rospy.get_param("~max_angular_speed", 1.2))
        self.silent = bool(rospy.get_param("~silent", False))
        self.lock = threading.Lock()
        self.map_odom = (0.0, 0.0, 0.0)
        self.odom = {}        # stamp -> (x, y, yaw) in odom, the last few
        self.pending = {}     # stamp -> waypoints of a G whose odometry is not in yet
        self.pub = rospy.Publisher("cmd_vel", Twist, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber("tf", TFMessage, self.on_tf, queue_size=100, tcp_nodelay=True)
        rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=100, tcp_nodelay=True)
        rospy.Subscriber("global_plan/sampled", Path, self.on_plan, queue_size=100, tcp_nodelay=True)

    def on_tf(self, msg):
        for t in msg.transforms:
            if t.header.frame_id.lstrip("/") == "map" and t.child_frame_id.lstrip("/") == "odom":
                tr = t.transform.translation
                with self.lock:
                    self.map_odom = (tr.x, tr.y, yaw_of(t.transform.rotation))

    def on_odom(self, msg):
        p = msg.pose.pose
        with self.lock:
            self.odom[msg.header.stamp] = (p.position.x, p.position.y, yaw_of(p.orientation))
            for old in sorted(self.odom)[:-20]:
                del self.odom[old]
            waypoints = self.pending.pop(msg.header.stamp, None)
        if waypoints:
            self.answer(msg.header.stamp, waypoints)

    def on_plan(self, msg):
        waypoints = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
        if not waypoints:
            return
        with self.lock:
            ready = msg.header.stamp in self.odom
            if not ready:
                self.pending[msg.header.stamp] = waypoints
                for old in sorted(self.pending)[:-5]:
                    del self.pending[old]
        if ready:
            self.answer(msg.header.stamp, waypoints)

    def answer(self, stamp, waypoints):
        with self.lock:
            robot = compose(self.map_odom, self.odom[stamp])
        if self.silent:
            return
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = command(robot, waypoints, self.speed, self.lookahead, self.max_w)
        self.pub.publish(cmd)


def main():
    rospy.init_node("straight_to_goal")
    StraightToGoal()
    rospy.spin()


if __name__ == "__main__":
    main()
