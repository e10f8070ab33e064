"""dln.evaluation.referee: the metrics of docs/metrics.md on hand-made episodes."""
import math

import pytest
import rospy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan

from deep_local_nav.msg import EpisodeEvent, SimState, TrackedPerson

from dln.evaluation import referee


def state(t, x, people=(), tipped=False, goal=(10.0, 0.0)):
    s = SimState()
    s.header.stamp = rospy.Time.from_sec(t)
    s.tick = int(round(t * 10))
    s.robot_pose.position.x = x
    s.robot_pose.orientation.w = 1.0
    s.tipped = tipped
    s.goal.x, s.goal.y = goal
    for pid, px, py in people:
        p = TrackedPerson()
        p.id = pid
        p.pose.position.x, p.pose.position.y = px, py
        s.persons.append(p)
    return s


def odom(v):
    o = Odometry()
    o.twist.twist.linear.x = v
    return o


def scan(min_range):
    s = LaserScan()
    s.range_min, s.range_max = 0.05, 25.0
    s.ranges = [5.0, min_range, float("inf"), float("nan")]
    return s


def plan(length):
    p = Path()
    for x in (0.0, length):
        ps = PoseStamped()
        ps.pose.position.x = x
        p.poses.append(ps)
    return p


def ended(outcome, duration):
    e = EpisodeEvent()
    e.event, e.outcome, e.duration = EpisodeEvent.ENDED, outcome, duration
    return e


def test_events_are_rising_edges_per_person():
    msgs = [("/global_plan", plan(4.0))]
    # person 1 enters PS (< 1.2 m), leaves, enters again and comes within PC (< 0.5 m);
    # person 2 stays inside PS the whole time (one event)
    track1 = [2.0, 1.1, 1.0, 1.5, 1.19, 0.4, 0.45, 0.6, 0.3, 2.0]
    for i, d in enumerate(track1):
        msgs.append(("/sim/state", state(0.1 * i, 0.4 * i, [(1, 0.4 * i, d), (2, 0.4 * i + 1.0, 0.0)])))
        msgs.append(("/odom", odom(0.4 if i % 2 else 0.2)))
        msgs.append(("/scan", scan([1.0, 0.2, 0.25, 1.0, 0.1, 1.0, 1.0, 1.0, 1.0, 1.0][i])))
    msgs.append(("/sim/episode", ended("reached", 0.9)))
    m = referee.score_messages(msgs)
    assert m["ps_events"] == 2 + 1
    assert m["pc_events"] == 2          # 0.4 (enter), 0.45 (inside), 0.6 (leave), 0.3 (enter)
    assert m["c_events"] == 2           # 0.2, 0.25 one event; 0.1 another
    assert m["min_person_m"] == 0.3
    assert m["distance_m"] == pytest.approx(3.6)
    assert m["path_ratio"] == pytest.approx(0.9)
    assert m["linear_vel_mps"] == pytest.approx(0.3)
    assert (m["outcome"], m["reached"], m["tipped"], m["duration_s"], m["time_to_goal_s"]) == \
        ("reached", True, False, 0.9, 0.9)


def test_outcome_without_episode_event_and_aggregate():
    tipped = referee.score_messages([("/sim/state", state(0.0, 0.0)), ("/sim/state", state(1.0, 0.5, tipped=True))])
    assert (tipped["outcome"], tipped["tipped"], tipped["reached"], tipped["time_to_goal_s"]) == ("tipped", True, False, "")
    near = referee.score_messages([("/sim/state", state(0.0, 9.7))])
    assert near["outcome"] == "reached"
    with pytest.raises(ValueError, match="no sim/state"):
        referee.score_messages([("/odom", odom(0.1))])
    a = referee.aggregate([
        {"reached": True, "tipped": False, "duration_s": 30, "distance_m": 10, "linear_vel_mps": 0.5,
         "linear_vel_ticks": 300, "c_events": 1, "pc_events": 0, "ps_events": 2},
        {"reached": "False", "tipped": "True", "duration_s": 90, "distance_m": 5, "linear_vel_mps": 0.1,
         "linear_vel_ticks": 100, "c_events": 0, "pc_events": 1, "ps_events": 1}])
    assert a == {"episodes": 2, "running_time_min": 2.0, "distance_m": 15.0, "linear_vel_mps": 0.4, "rg_pct": 50.0,
                 "failures": 1, "c": 1, "pc": 1, "ps": 3}
    assert math.isclose(a["linear_vel_mps"], (0.5 * 300 + 0.1 * 100) / 400)
