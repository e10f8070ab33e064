"""dln.evaluation.referee: the metrics of docs/metrics.md on hand-made episodes."""
import math

import numpy as np
import pytest
import rospy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan

from deep_local_nav.msg import EpisodeEvent, NavstackRecovery, SimState, TrackedPerson

from dln.evaluation import referee


def state(t, x, people=(), tipped=False, goal=(10.0, 0.0), v=0.0, y=0.0, yaw=0.0):
    """A sim/state at time t: the robot at (x, y) heading yaw with true forward speed v;
    people: (id, x, y) or (id, x, y, vx, vy) in map."""
    s = SimState()
    s.header.stamp = rospy.Time.from_sec(t)
    s.tick = int(round(t * 10))
    s.robot_pose.position.x, s.robot_pose.position.y = x, y
    s.robot_pose.orientation.z, s.robot_pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    s.robot_twist.linear.x = v
    s.tipped = tipped
    s.goal.x, s.goal.y = goal
    for pid, px, py, *pv in people:
        p = TrackedPerson()
        p.id = pid
        p.pose.position.x, p.pose.position.y = px, py
        p.twist.linear.x, p.twist.linear.y = pv or (0.0, 0.0)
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


# ----------------------------------------------------------------------------- social navigation

def drive(speeds, x0=0.0, dt=0.1, people=(), **kw):
    """sim/states at 0, dt, 2 dt, ...: the robot on the x axis with the true forward speed
    speeds[i] at state i, moving by speeds[i] * dt until the next."""
    out, x = [], x0
    for i, v in enumerate(speeds):
        out.append(("/sim/state", state(round(i * dt, 6), x, people, v=v, **kw)))
        x += v * dt
    return out


def test_spl_and_path_efficiency_from_the_first_plan():
    straight = drive([0.5] * 80 + [0.0])                # 0 -> 4.0 m, the plan's length
    m = referee.score_messages([("/global_plan", plan(4.0))] + straight + [("/global_plan", plan(9.0)),
                                                                             ("/sim/episode", ended("reached", 8.0))])
    assert m["distance_m"] == pytest.approx(4.0) and m["planned_m"] == 4.0   # the first plan counts
    assert (m["spl"], m["path_efficiency"]) == (1.0, 1.0)
    detour = referee.score_messages([("/global_plan", plan(4.0))] + drive([0.5] * 100 + [0.0])
                                    + [("/sim/episode", ended("reached", 10.0))])
    assert (detour["spl"], detour["path_efficiency"]) == (0.8, 0.8)             # 4 m planned, 5 m driven
    short = referee.score_messages([("/global_plan", plan(4.0))] + drive([0.5] * 70 + [0.0])
                                   + [("/sim/episode", ended("reached", 7.0))])
    assert (short["spl"], short["path_efficiency"]) == (1.0, round(4.0 / 3.5, 3))   # stopped within tolerance
    failed = referee.score_messages([("/global_plan", plan(4.0))] + straight + [("/sim/episode", ended("timeout", 90))])
    assert (failed["spl"], failed["path_efficiency"]) == (0.0, "")
    no_plan = referee.score_messages(straight + [("/sim/episode", ended("reached", 8.0))])
    assert (no_plan["spl"], no_plan["path_efficiency"]) == ("", "")


def test_stalled_time_counts_slow_ticks_until_the_end():
    speeds = [0.5] * 10 + [0.0] * 20 + [0.5] * 10 + [0.04] * 5 + [0.05] * 5 + [0.3]
    msgs = drive(speeds)
    m = referee.score_messages(msgs + [("/sim/episode", ended("timeout", 5.0))])
    assert m["stalled_s"] == pytest.approx(2.0 + 0.5)   # the 2 s stop and 5 ticks at 0.04 m/s (< 0.05)
    # states after sim/episode ENDED are not the episode's; the last state starts no interval
    after = drive([0.0] * 10, x0=10.0)
    for _, s in after:
        s.header.stamp += rospy.Duration(10.0)
    m2 = referee.score_messages(msgs + [("/sim/episode", ended("timeout", 5.0))] + after)
    assert m2["stalled_s"] == pytest.approx(2.5)
    stopped_at_goal = referee.score_messages(drive([0.5] * 10 + [0.0]))
    assert stopped_at_goal["stalled_s"] == 0.0
    # the lateral true speed counts too (the planar speed of the twist)
    s = [state(0.1 * i, 0.0) for i in range(11)]
    for st in s:
        st.robot_twist.linear.y = 0.2
    assert referee.score_messages([("/sim/state", st) for st in s])["stalled_s"] == 0.0


def test_min_ttc_constant_velocity():
    R = referee.robot().circumscribed_radius + referee.PERSON_RADIUS
    assert R == pytest.approx(0.75)
    # toward a person standing 5 m ahead at 0.5 m/s, stopping at x = 3: the last moving tick
    # (x = 2.95) is the closest call, (5 - 2.95 - 0.75) / 0.5 s
    msgs = drive([0.5] * 60 + [0.0] * 10, people=[(1, 5.0, 0.0)])
    m = referee.score_messages(msgs)
    assert m["min_ttc_s"] == pytest.approx((5.0 - 2.95 - R) / 0.5, abs=1e-3)
    # head-on: closing at 1 m/s from 6 m
    head_on = referee.score_messages(drive([0.5], people=[(1, 6.0, 0.0, -0.5, 0.0)]))
    assert head_on["min_ttc_s"] == pytest.approx(6.0 - R)
    # passing a standing person 0.6 m to the side: |d + u t| = 0.75 at x = 5 - 0.45
    beside = referee.score_messages(drive([0.5], people=[(1, 5.0, 0.6)]))
    assert beside["min_ttc_s"] == pytest.approx((5.0 - 0.45) / 0.5)
    # no collision course: 1 m to the side, behind, beyond the 10 s horizon, a robot standing still
    for people, v in (([(1, 5.0, 1.0)], 0.5), ([(1, -3.0, 0.0)], 0.5), ([(1, 20.0, 0.0)], 0.5), ([(1, 3.0, 0.0)], 0.0)):
        assert referee.score_messages(drive([v], people=people))["min_ttc_s"] == "", people
    # already within the collision radius: 0; the closest of several people counts
    assert referee.score_messages(drive([0.0], people=[(1, 0.7, 0.0), (2, 3.0, 0.0)]))["min_ttc_s"] == 0.0
    assert referee.score_messages(drive([0.5], people=[(1, 9.0, 0.0), (2, 3.0, 0.0)]))["min_ttc_s"] == \
        pytest.approx((3.0 - R) / 0.5)
    # heading +y (yaw 90 degrees): the twist is turned into map; a person at (0, 3) is ahead,
    # one at (3, 0) beside
    turned = referee.score_messages([("/sim/state", state(0.0, 0.0, [(1, 0.0, 3.0)], v=0.5, yaw=math.pi / 2))])
    assert turned["min_ttc_s"] == pytest.approx((3.0 - R) / 0.5)
    beside = referee.score_messages([("/sim/state", state(0.0, 0.0, [(1, 3.0, 0.0)], v=0.5, yaw=math.pi / 2))])
    assert beside["min_ttc_s"] == ""
    assert referee.score_messages(drive([0.5] * 3))["min_ttc_s"] == ""      # nobody


def test_min_time_to_collision_function():
    assert referee.min_time_to_collision([(4.0, 0.0, -1.0, 0.0)], 1.0) == pytest.approx(3.0)
    assert referee.min_time_to_collision([(4.0, 0.0, -1.0, 0.0)], 1.0, horizon=2.9) is None
    assert referee.min_time_to_collision([(3.0, 4.0, -3.0, -4.0)], 0.0) == pytest.approx(1.0)   # exact hit
    assert referee.min_time_to_collision([(3.0, 4.0, 0.0, 0.0)], 2.0) is None
    assert referee.min_time_to_collision([], 1.0) is None


def test_jerk_mean_of_the_true_forward_speed():
    # a = 0, 1, 1, 1, 0, 0 m/s^2 -> jerk 10, 0, 0, -10, 0 m/s^3: mean |jerk| 4
    speeds = [0.0, 0.0, 0.1, 0.2, 0.3, 0.3, 0.3]
    m = referee.score_messages(drive(speeds))
    assert m["jerk_mean"] == pytest.approx(4.0)
    constant_accel = referee.score_messages(drive([0.1 * i for i in range(6)]))
    assert constant_accel["jerk_mean"] == pytest.approx(0.0, abs=1e-9)
    # a repeated state (same stamp) is left out; fewer than three states: empty
    msgs = drive(speeds)
    assert referee.score_messages(msgs[:3] + [msgs[2]] + msgs[3:])["jerk_mean"] == pytest.approx(4.0)
    assert referee.score_messages(drive([0.1, 0.2]))["jerk_mean"] == ""
    # non-uniform ticks: v 0, 0.1, 0.3 at t 0, 0.1, 0.3 -> a 1, 1 -> jerk 0
    t = [0.0, 0.1, 0.3]
    assert referee.mean_abs_jerk(np.array(t), np.array([0.0, 0.1, 0.3])) == pytest.approx(0.0, abs=1e-9)


def test_intimate_and_personal_space_shares():
    closest = [2.0, 1.0, 0.4, 0.45, 1.2, 0.3, 3.0, 1.19, None, 5.0]
    msgs = []
    for i, d in enumerate(closest):
        people = [] if d is None else [(1, d, 0.0), (2, d + 0.5, 0.0)]   # the closest person counts
        msgs.append(("/sim/state", state(0.1 * i, 0.0, people)))
    m = referee.score_messages(msgs)
    assert m["intimate_pct"] == 20.0     # 0.4, 0.3 (< 0.45 m) of 10 ticks
    assert m["personal_pct"] == 30.0     # 1.0, 0.45, 1.19 (0.45 to 1.2 m)
    assert m["min_person_m"] == 0.3
    nobody = referee.score_messages(drive([0.5] * 5))
    assert (nobody["intimate_pct"], nobody["personal_pct"], nobody["min_person_m"]) == ("", "", "")


def test_outcome_class_keeps_collisions_apart():
    def episode(outcome, scans, tipped=False):
        msgs = []
        for i, r in enumerate(scans):
            msgs += [("/sim/state", state(0.1 * i, 0.1 * i, tipped=tipped and i == len(scans) - 1)), ("/scan", scan(r))]
        return referee.score_messages(msgs + [("/sim/episode", ended(outcome, 0.1 * len(scans)))])
    cases = [("reached", [1.0, 1.0], False, False, "reached"),
             ("reached", [1.0, 0.2, 1.0], False, True, "collision"),
             ("timeout", [1.0, 1.0], False, False, "timeout"),
             ("timeout", [0.1], False, True, "collision"),
             ("aborted", [1.0], False, False, "aborted"),
             ("aborted", [0.2], False, True, "collision"),
             ("tipped", [0.2, 1.0], True, True, "tipped")]
    for outcome, scans, tipped, collision, cls in cases:
        m = episode(outcome, scans, tipped)
        assert (m["outcome"], m["collision"], m["outcome_class"]) == (outcome, collision, cls), (outcome, scans)
    # from the columns of a CSV row
    assert referee.outcome_class("timeout", "True", "True") == "tipped"
    assert referee.outcome_class("reached", "False", "True") == "collision"
    assert referee.outcome_class("reached", "False", "False") == "reached"


def test_recoveries_counted_by_behaviour_until_the_episode_ends():
    def recovery(behaviour):
        r = NavstackRecovery()
        r.behaviour = behaviour
        return ("/navstack/recovery", r)
    msgs = [("/sim/state", state(0.0, 0.0)), recovery("escape"), ("/sim/state", state(0.1, 0.1)), recovery("clear"),
            recovery("escape"), ("/sim/episode", ended("timeout", 0.1)), recovery("backup")]  # after the end
    m = referee.score_messages(msgs)
    assert m["recoveries"] == "escape:2 clear:1"
    assert referee.score_messages(drive([0.5] * 5))["recoveries"] == ""
    assert "/navstack/recovery" in referee.TOPICS
    # not part of the trace: a controller's own recoveries do not change trace_sha
    assert m["trace_sha"] == referee.score_messages([x for x in msgs if x[0] != "/navstack/recovery"])["trace_sha"]


def test_new_columns_are_episode_fields():
    m = referee.score_messages(drive([0.5] * 5, people=[(1, 3.0, 0.0)]))
    assert list(m) == referee.EPISODE_FIELDS
    for k in ("trace_sha", "collision", "outcome_class", "spl", "path_efficiency", "stalled_s", "min_ttc_s",
              "jerk_mean", "intimate_pct", "personal_pct", "min_person_m"):
        assert k in referee.EPISODE_FIELDS
    assert "/cmd_vel" in referee.TOPICS


def test_aggregate_extended():
    rows = [
        {"outcome": "reached", "tipped": "False", "c_events": "0", "outcome_class": "reached", "spl": "1.0",
         "path_efficiency": "0.9", "stalled_s": "1.0", "min_person_m": "0.8", "min_ttc_s": "2.0", "jerk_mean": "1.0",
         "intimate_pct": "0.0", "personal_pct": "10.0"},
        {"outcome": "reached", "tipped": "False", "c_events": "2", "outcome_class": "collision", "spl": "0.5",
         "path_efficiency": "0.5", "stalled_s": "3.0", "min_person_m": "0.4", "min_ttc_s": "0.0", "jerk_mean": "2.0",
         "intimate_pct": "5.0", "personal_pct": "20.0"},
        {"outcome": "timeout", "tipped": "False", "c_events": "0", "outcome_class": "timeout", "spl": "0.0",
         "path_efficiency": "", "stalled_s": "50.0", "min_person_m": "", "min_ttc_s": "", "jerk_mean": "3.0",
         "intimate_pct": "", "personal_pct": ""},
        # a row of an episodes.csv from before the columns: its class from outcome, tipped, c_events
        {"outcome": "aborted", "tipped": "False", "c_events": "1", "min_person_m": "1.5", "min_ttc_s": "5.0"},
    ]
    a = referee.aggregate_extended(rows)
    assert a == {"episodes": 4, "spl_mean": 0.5, "path_efficiency_mean": 0.7, "stalled_s_mean": 18.0,
                 "min_person_m_mean": 0.9, "min_person_m_min": 0.4, "min_ttc_s_median": 2.0, "ttc_episodes": 3,
                 "jerk_mean": 2.0, "intimate_pct": 2.5, "personal_pct": 15.0,
                 "n_reached": 1, "n_collision": 2, "n_timeout": 1, "n_tipped": 0, "n_aborted": 0}
    assert list(a) == referee.EXTENDED_FIELDS
    assert referee.aggregate_extended(rows[:2])["min_ttc_s_median"] == 1.0     # even count: mean of the middle two
    empty = referee.aggregate_extended([{"outcome": "timeout", "tipped": "False", "c_events": "0"}])
    assert (empty["spl_mean"], empty["min_ttc_s_median"], empty["ttc_episodes"], empty["n_timeout"]) == ("", "", 0, 1)
