"""dln.evaluation.freeze: the stall of an episode's last 30 s and its cause, on hand-made message
lists (no ROS master), and its command line on bad input (one line, no traceback)."""
import csv
import math
import subprocess
import sys

import numpy as np
import pytest
import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Path
from sensor_msgs.msg import LaserScan

from deep_local_nav.msg import SimState, TrackedPerson
from dln import REPO
from dln.evaluation import freeze

DT = 0.1


def state(t, x, y, yaw=0.0, people=()):
    s = SimState()
    s.header.stamp, s.header.frame_id = rospy.Time.from_sec(t), "map"
    s.robot_pose.position.x, s.robot_pose.position.y = x, y
    s.robot_pose.orientation.z, s.robot_pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    for i, (px, py) in enumerate(people):
        p = TrackedPerson(id=i)
        p.pose.position.x, p.pose.position.y = px, py
        s.persons.append(p)
    return s


def path(t, points):
    p = Path()
    p.header.stamp, p.header.frame_id = rospy.Time.from_sec(t), "map"
    for x, y in points:
        q = PoseStamped()
        q.pose.position.x, q.pose.position.y, q.pose.orientation.w = x, y, 1.0
        p.poses.append(q)
    return p


def scan(t, ranges, fov=math.radians(270)):
    s = LaserScan()
    s.header.stamp, s.header.frame_id = rospy.Time.from_sec(t), "laser"
    s.angle_min, s.angle_increment = -fov / 2, fov / (len(ranges) - 1)
    s.range_min, s.range_max = 0.05, 25.0
    s.ranges = list(ranges)
    return s


def twist(v, w):
    c = Twist()
    c.linear.x, c.angular.z = v, w
    return c


def episode(n=600, v=0.0, w=0.0, plan=None, ranges=None, g=None, people=(), drive=0.0, local_plan=True):
    """n ticks of a robot at the origin facing +x (driving `drive` m/s), commanding (v, w) a
    moment after each tick, with L = `plan` (robot frame offsets), a scan of `ranges` and G =
    `g` (once, at the start); as rosbag's read_messages lists them: (topic, msg, time)."""
    plan = [(0.1 * k, 0.0) for k in range(1, 6)] if plan is None else plan
    ranges = [5.0] * 37 if ranges is None else ranges
    msgs = [("/global_plan", path(0.0, g), rospy.Time.from_sec(0.0))] if g is not None else []
    for i in range(n):
        t = 1.0 + i * DT
        x = drive * i * DT
        stamp = rospy.Time.from_sec(t)
        msgs.append(("/scan", scan(t, ranges), stamp))
        msgs.append(("/sim/state", state(t, x, 0.0, people=people), stamp))
        if local_plan:
            msgs.append(("/local_plan", path(t, [(x + px, py) for px, py in plan]), stamp))
        msgs.append(("/cmd_vel", twist(v, w), rospy.Time.from_sec(t + 1e-6)))
    return msgs


def test_plan_length_counts_from_the_robot():
    assert freeze.plan_length((0.0, 0.0), [(0.3, 0.4), (0.3, 1.4), (0.3, 1.4)]) == pytest.approx(1.5)


def test_a_short_plan_while_stopped_is_the_planner_stopping():
    r = freeze.classify(episode(v=0.01, plan=[(0.05 * k, 0.0) for k in range(1, 6)]))
    assert r["cause"] == "short L"
    assert r["plan_m"] == pytest.approx(0.25) and r["first_m"] == pytest.approx(0.05)
    assert r["stall_s"] == pytest.approx(30.0, abs=0.11)


def test_a_long_plan_while_stopped_is_the_controller_stopping():
    r = freeze.classify(episode(v=-0.02, plan=[(0.25 * k, 0.0) for k in range(1, 6)]))
    assert r["cause"] == "controller stops on a long L" and r["plan_m"] == pytest.approx(1.25)


def test_a_plan_between_the_two_is_other():
    assert freeze.classify(episode(plan=[(0.15 * k, 0.0) for k in range(1, 6)]))["cause"] == "other (L 0.5-1.0 m)"


def test_turning_on_the_spot_is_turning_in_place():
    assert freeze.classify(episode(v=0.0, w=0.8))["cause"] == "turning in place"


def test_a_robot_that_drives_has_no_stall():
    r = freeze.classify(episode(v=0.4, drive=0.4, plan=[(0.4 * k, 0.0) for k in range(1, 6)]))
    assert r["cause"] == "no stall" and r["stall_s"] == 0.0


def test_only_the_last_30_s_count():
    # stopped for the first 40 s, then driving: no stall at the end
    msgs = episode(n=900, v=0.0)
    msgs = [(tp, twist(0.3, 0.0) if tp == "/cmd_vel" and t.to_sec() > 41.0 else m, t) for tp, m, t in msgs]
    assert freeze.classify(msgs)["cause"] == "no stall"


def test_nearest_obstacle_person_and_g_free():
    # one return 0.6 m straight ahead of the lidar (0.25 m ahead of the robot): on G
    ranges = [5.0] * 37
    ranges[18] = 0.6
    g = [(0.1 * k, 0.0) for k in range(40)]
    r = freeze.classify(episode(ranges=ranges, g=g, people=[(0.0, 1.2), (3.0, 0.0)]))
    assert r["obstacle_m"] == pytest.approx(0.6)
    assert r["person_m"] == pytest.approx(1.2)
    assert r["g_free"] == 0.0
    assert r["l_off_g"] == pytest.approx(0.0)
    # G going left, clear of that return by more than half the robot's width
    left = [(0.0, 0.1 * k) for k in range(40)]
    r = freeze.classify(episode(ranges=ranges, g=left))
    assert r["g_free"] == 1.0 and r["l_off_g"] == pytest.approx(90.0)


def test_no_local_plan_is_one_error():
    with pytest.raises(freeze.FreezeError, match="no /local_plan"):
        freeze.classify(episode(n=20, local_plan=False))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dln.evaluation.freeze", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=60)


def test_bad_input_is_one_line(tmp_path):
    r = _cli(str(tmp_path))
    assert r.returncode == 1 and r.stderr.strip().splitlines() == [
        "freeze: error: %s: no episodes.csv (not a scripts/evaluate output)" % tmp_path]
    import rosbag
    bag = str(tmp_path / "e.bag")
    with rosbag.Bag(bag, "w") as b:
        for topic, msg, t in episode(n=20, local_plan=False):
            b.write(topic, msg, t)
    with open(tmp_path / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["method", "name", "bag", "outcome", "reached", "error"])
        w.writeheader()
        w.writerow({"method": "proposed", "name": "e", "bag": bag, "outcome": "timeout", "reached": "False"})
    r = _cli(str(tmp_path), "--method", "proposed")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0].startswith("freeze: error: %s: no /local_plan" % bag)


def test_the_report_counts_causes(tmp_path):
    short = [(0.05 * k, 0.0) for k in range(1, 6)]
    rows = [{"name": "a", "outcome": "timeout", **freeze.classify(episode(n=320, v=0.0, plan=short))},
            {"name": "b", "outcome": "timeout", **freeze.classify(episode(n=320, v=0.0, w=1.0))},
            {"name": "c", "outcome": "timeout", **freeze.classify(episode(n=320, v=0.0, w=1.0))}]
    text = freeze.to_markdown(rows, "proposed", 10)
    assert text.startswith("proposed: 3 of 10 episodes did not reach their goal")
    assert "| short L | 1 |" in text and "| turning in place | 2 |" in text
    assert "| a | timeout | 30.0 | 0.25 |" in text and np.isfinite(rows[0]["obstacle_m"])
