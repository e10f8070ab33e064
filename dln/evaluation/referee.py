"""The referee: the paper's metrics (docs/metrics.md) as pure functions of an episode record.

    from dln.evaluation.referee import score_bag, score_messages, aggregate
    m = score_bag("episode.bag")          # one dict per episode (EPISODE_FIELDS)
    agg = aggregate([m1, m2, ...])        # one suite x method row (Table II)
    ext = aggregate_extended([m1, ...])   # its social-navigation row (evaluate's table_extended.md)

Definitions (per episode):
- duration_s: the episode's simulated duration (sim/episode ENDED, else the sim/state span);
  running time of a suite = sum of durations.
- distance_m: path length of the true robot pose (sim/state; odometry without sim/state).
- linear_vel_mps: mean |v| of the odometry over the episode's ticks (suites: over all ticks).
- reached / outcome: sim/episode's outcome (reached, tipped, timeout, aborted); failure = tipped.
- c_events: rising edges of "the scan's minimum valid range < 0.3 m".
- pc_events / ps_events: rising edges, per person id, of "robot-person centre distance
  < 0.5 m" / "< 1.2 m" (true positions from sim/state); a person counts again only after
  leaving the radius.
- min_person_m: closest robot-person centre distance.
- path_ratio: distance_m / length of the first global plan of the episode.
- time_to_goal_s: duration_s when reached, else empty.
- trace_sha: the fingerprint of the episode's states and applied commands
  (dln/evaluation/determinism.py); two lockstep runs of one scenario and method must agree.

Social-navigation metrics (docs/metrics.md#social-navigation-metrics; Francis et al. 2023,
arena-bench, SocNavBench), over the episode's sim/state messages (those before sim/episode
ENDED):
- collision: c_events > 0. outcome_class: tipped, else collision, else outcome.
- spl: reached * planned_m / max(distance_m, planned_m) (0 when not reached; empty without a plan).
- path_efficiency: planned_m / distance_m when reached, else empty.
- stalled_s: sum of the tick intervals whose starting state's true planar speed is
  < STALL_SPEED.
- min_ttc_s: smallest constant-velocity time to collision (robot circumscribed radius +
  PERSON_RADIUS) with any person, within TTC_HORIZON; empty when never on a collision course.
- jerk_mean: mean |d^2 v / dt^2| of the true forward speed v, per tick.
- intimate_pct / personal_pct: % of ticks whose closest person is < 0.45 m / in [0.45, 1.2) m.
- recoveries: the Nav. Stack's (and expert's) no-progress recoveries that started before the
  episode ended (navstack/recovery), as "behaviour:count" in order of first start, e.g.
  "escape:2 clear:1"; "" when none (or for controllers without them).
"""
import math

from dln.evaluation.determinism import Trace, trace_digest
from dln.robot import robot

C_RADIUS = 0.3    # m: lidar minimum range for a collision event
PC_RADIUS = 0.5   # m: personal contact
PS_RADIUS = 1.2   # m: personal space
INTIMATE_RADIUS = 0.45  # m: Hall's intimate zone (centre to centre, like PS)
STALL_SPEED = 0.05      # m/s: the robot is stalled below this true planar speed
PERSON_RADIUS = 0.3     # m: a person's disc for time to collision (the simulated torso is 0.25 m)
TTC_HORIZON = 10.0      # s: a collision further ahead than this is no collision course
OUTCOME_CLASSES = ["reached", "collision", "timeout", "tipped", "aborted"]

EPISODE_FIELDS = ["outcome", "reached", "tipped", "duration_s", "ticks", "distance_m", "linear_vel_mps", "linear_vel_ticks", "c_events",
                  "pc_events", "ps_events", "min_person_m", "planned_m", "path_ratio", "time_to_goal_s",
                  "missed_deadlines", "trace_sha", "collision", "outcome_class", "spl", "path_efficiency",
                  "stalled_s", "min_ttc_s", "jerk_mean", "intimate_pct", "personal_pct", "recoveries"]
TOPICS = ["/sim/state", "/sim/episode", "/odom", "/scan", "/global_plan", "/cmd_vel", "/navstack/recovery"]


class RisingEdges:
    """Counts entries into a condition, per key."""

    def __init__(self):
        self.inside = set()
        self.count = 0

    def update(self, key, condition):
        if condition:
            if key not in self.inside:
                self.inside.add(key)
                self.count += 1
        else:
            self.inside.discard(key)


def _path_length(poses):
    total = 0.0
    for a, b in zip(poses[:-1], poses[1:]):
        total += math.hypot(b.pose.position.x - a.pose.position.x, b.pose.position.y - a.pose.position.y)
    return total


def min_valid_range(scan):
    """The smallest finite range within [range_min, range_max]; -inf (REP 117: closer than
    range_min) counts as range_min; NaN and +inf are no reading. In numpy: a Python loop over
    1,080 beams was most of the time to score an episode."""
    import numpy as np
    r = np.asarray(scan.ranges, dtype=np.float64)
    valid = r[np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)]
    best = float(valid.min()) if valid.size else math.inf
    if np.any(r == -math.inf):
        best = min(best, scan.range_min)
    return best


def outcome_class(outcome, tipped, collision):
    """The episode's class in OUTCOME_CLASSES, by precedence: tipped, then collision (any C
    event), then the outcome (reached, timeout, aborted). Arguments may be strings of a CSV."""
    if _true(tipped) or outcome == "tipped":
        return "tipped"
    if _true(collision):
        return "collision"
    return outcome


def _true(value):
    return value is True or str(value) in ("True", "true", "1")


def stalled_time(t, speed, threshold=STALL_SPEED):
    """Seconds of the intervals [t[i], t[i+1]) whose starting speed[i] is below threshold."""
    import numpy as np
    dt = np.diff(t)
    return float(np.sum(dt[(speed[:-1] < threshold) & (dt > 0)]))


def mean_abs_jerk(t, v):
    """Mean |jerk| (m/s^3) of the speed samples v at times t: accelerations of consecutive
    samples at the midpoints of their intervals, jerks of consecutive accelerations; samples
    whose stamp is not later than every one before are left out. None for fewer than 3."""
    import numpy as np
    keep = np.concatenate(([True], t[1:] > np.maximum.accumulate(t)[:-1])) if len(t) else np.zeros(0, bool)
    t, v = t[keep], v[keep]
    if len(t) < 3:
        return None
    a = np.diff(v) / np.diff(t)
    return float(np.mean(np.abs(np.diff(a) / (0.5 * (t[2:] - t[:-2])))))


def min_time_to_collision(rel, radius, horizon=TTC_HORIZON):
    """The smallest t in [0, horizon] with |d + u t| <= radius over the rows (dx, dy, ux, uy)
    of rel (a person's position and velocity relative to the robot's); 0 for a person already
    within radius; None when no row is on a collision course within the horizon."""
    import numpy as np
    rel = np.asarray(rel, dtype=np.float64).reshape(-1, 4)
    dx, dy, ux, uy = rel.T
    c = dx * dx + dy * dy - radius * radius
    b = dx * ux + dy * uy                   # < 0: closing in
    a = ux * ux + uy * uy
    disc = b * b - a * c
    ttc = np.full(len(rel), math.inf)
    ttc[c <= 0] = 0.0
    hit = (c > 0) & (b < 0) & (disc >= 0)
    with np.errstate(over="ignore"):  # a vanishing closing speed gives inf: never within the horizon
        ttc[hit] = c[hit] / (np.sqrt(disc[hit]) - b[hit])   # the first root, (-b - sqrt(disc)) / a, without cancellation
    best = float(ttc.min()) if len(ttc) else math.inf
    return best if best <= horizon else None


def score_messages(messages, dt=0.1):
    """Metrics of one episode from (topic, message) pairs in time order (decoded messages of
    TOPICS; others are ignored)."""
    import numpy as np
    distance, last, first_state, state = 0.0, None, None, None
    pc, ps, c = RisingEdges(), RisingEdges(), RisingEdges()
    min_person = math.inf
    speeds = []
    planned = None
    outcome = None
    duration = None
    trace = Trace()
    # per state: stamp, orientation, true twist (base_link), closest person, its tick and whether
    # it came before ENDED; per person and state: the state's index, position relative to the
    # robot, velocity. Which states belong to the episode is settled after the loop
    # (_episode_states), not by arrival order: ENDED carries the final state's own stamp.
    ticks, nearest, owner, people, state_ticks, before_end = [], [], [], [], [], []
    over, ended_ticks = False, 0
    recoveries = {}   # the DWA's no-progress recovery behaviours, in order of first start
    for topic, msg in messages:
        topic = "/" + topic.lstrip("/")
        trace.add(topic, msg)
        if topic == "/sim/state":
            state = msg
            first_state = first_state or msg
            p = msg.robot_pose.position
            if last is not None:
                distance += math.hypot(p.x - last[0], p.y - last[1])
            last = (p.x, p.y)
            k = len(ticks)
            q, tw = msg.robot_pose.orientation, msg.robot_twist.linear
            ticks.append((msg.header.stamp.to_sec(), q.x, q.y, q.z, q.w, tw.x, tw.y))
            state_ticks.append(int(msg.tick))
            before_end.append(not over)
            closest = math.inf
            for person in msg.persons:
                dx, dy = person.pose.position.x - p.x, person.pose.position.y - p.y
                d = math.hypot(dx, dy)
                if d < closest:
                    closest = d
                pc.update(person.id, d < PC_RADIUS)
                ps.update(person.id, d < PS_RADIUS)
                owner.append(k)
                people.append((dx, dy, person.twist.linear.x, person.twist.linear.y))
            min_person = min(min_person, closest)
            nearest.append(closest)
        elif topic == "/odom":
            speeds.append(abs(msg.twist.twist.linear.x))
        elif topic == "/scan":
            c.update(0, min_valid_range(msg) < C_RADIUS)
        elif topic == "/global_plan":
            if planned is None and msg.poses:
                planned = _path_length(msg.poses)
        elif topic == "/navstack/recovery":
            if not over:
                recoveries[msg.behaviour] = recoveries.get(msg.behaviour, 0) + 1
        elif topic == "/sim/episode":
            if msg.event == msg.ENDED:
                outcome, duration = msg.outcome, msg.duration
                over, ended_ticks = True, int(msg.ticks)
    if state is None:
        raise ValueError("no sim/state messages: the referee scores simulated episodes")
    if duration is None:
        duration = (state.header.stamp - first_state.header.stamp).to_sec()
    if outcome is None:
        gx, gy = state.goal.x - state.robot_pose.position.x, state.goal.y - state.robot_pose.position.y
        outcome = "tipped" if state.tipped else ("reached" if math.hypot(gx, gy) <= robot().goal_tolerance else "timeout")
    reached = outcome == "reached"
    tipped = outcome == "tipped" or bool(state.tipped)
    keep = _episode_states(np.asarray(state_ticks), np.asarray(before_end, dtype=bool), ended_ticks)
    ticks = np.asarray(ticks, dtype=np.float64).reshape(-1, 7)[keep]
    nearest = np.asarray(nearest, dtype=np.float64)[keep]
    if people:
        owner = np.asarray(owner)
        in_episode = keep[owner]
        renumber = np.cumsum(keep) - 1
        people = [p for p, k in zip(people, in_episode) if k]
        owner = renumber[owner[in_episode]]
    t, qx, qy, qz, qw, v, v_lateral = ticks.T
    jerk = mean_abs_jerk(t, v)
    ttc = None
    if people:   # the robot's true velocity in map: its twist turned by its yaw
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        rel = np.asarray(people, dtype=np.float64)
        cy, sy = np.cos(yaw)[owner], np.sin(yaw)[owner]
        rel[:, 2] -= v[owner] * cy - v_lateral[owner] * sy
        rel[:, 3] -= v[owner] * sy + v_lateral[owner] * cy
        ttc = min_time_to_collision(rel, robot().circumscribed_radius + PERSON_RADIUS)
    near = np.asarray(nearest, dtype=np.float64)
    with_people = bool(np.isfinite(near).any())
    return {
        "outcome": outcome, "reached": reached, "tipped": tipped,
        "duration_s": round(duration, 3), "ticks": int(state.tick), "distance_m": round(distance, 3),
        "linear_vel_mps": round(sum(speeds) / len(speeds), 4) if speeds else 0.0, "linear_vel_ticks": len(speeds),
        "c_events": c.count, "pc_events": pc.count, "ps_events": ps.count,
        "min_person_m": round(min_person, 3) if math.isfinite(min_person) else "",
        "planned_m": round(planned, 3) if planned else "",
        "path_ratio": round(distance / planned, 3) if planned else "",
        "time_to_goal_s": round(duration, 3) if reached else "",
        "missed_deadlines": int(state.missed_deadlines),
        "trace_sha": trace_digest(trace),
        "collision": c.count > 0,
        "outcome_class": outcome_class(outcome, tipped, c.count > 0),
        "spl": (round(planned / max(distance, planned), 3) if reached else 0.0) if planned else "",
        "path_efficiency": round(planned / distance, 3) if planned and reached and distance > 0 else "",
        "stalled_s": round(stalled_time(t, np.hypot(v, v_lateral)), 3),
        "min_ttc_s": round(ttc, 3) if ttc is not None else "",
        "jerk_mean": round(jerk, 4) if jerk is not None else "",
        "intimate_pct": round(100.0 * np.count_nonzero(near < INTIMATE_RADIUS) / near.size, 2) if with_people else "",
        "personal_pct": round(100.0 * np.count_nonzero((near >= INTIMATE_RADIUS) & (near < PS_RADIUS)) / near.size, 2)
        if with_people else "",
        "recoveries": " ".join(f"{name}:{n}" for name, n in recoveries.items()),
    }


def _episode_states(state_ticks, before_end, ended_ticks):
    """The mask of the states that belong to the episode: those up to ENDED's tick count when
    it has one (the simulator's), else those that came before ENDED."""
    return (state_ticks <= ended_ticks) if ended_ticks > 0 else before_end


def read_bag(path):
    """The (topic, decoded message) pairs of TOPICS in a bag, in time order. Read raw and
    decoded here: rosbag's own decoding costs twice as much, and scans decode straight into
    numpy arrays (rospy.numpy_msg)."""
    import rosbag
    from rospy.numpy_msg import numpy_msg
    numpy_types = {}
    out = []
    with rosbag.Bag(path) as bag:
        for topic, (datatype, data, _md5, _pos, pytype), _ in bag.read_messages(topics=TOPICS, raw=True):
            if datatype == "sensor_msgs/LaserScan":
                pytype = numpy_types.setdefault(pytype, numpy_msg(pytype))
            msg = pytype()
            msg.deserialize(data)
            out.append((topic, msg))
    return out


def score_bag(path):
    return score_messages(read_bag(path))


def aggregate(rows):
    """Table II's row for a set of episodes (dicts of score_messages, strings allowed)."""
    def f(r, k):
        return float(r[k]) if r.get(k) not in (None, "") else 0.0
    n = len(rows)
    ticks = sum(f(r, "linear_vel_ticks") for r in rows)
    vel = sum(f(r, "linear_vel_mps") * f(r, "linear_vel_ticks") for r in rows) / ticks if ticks else 0.0
    reached = sum(1 for r in rows if str(r["reached"]) in ("True", "true", "1"))
    return {
        "episodes": n,
        "running_time_min": round(sum(f(r, "duration_s") for r in rows) / 60.0, 2),
        "distance_m": round(sum(f(r, "distance_m") for r in rows), 1),
        "linear_vel_mps": round(vel, 3),
        "rg_pct": round(100.0 * reached / n, 1) if n else 0.0,
        "failures": sum(1 for r in rows if str(r["tipped"]) in ("True", "true", "1")),
        "c": int(sum(f(r, "c_events") for r in rows)),
        "pc": int(sum(f(r, "pc_events") for r in rows)),
        "ps": int(sum(f(r, "ps_events") for r in rows)),
    }


EXTENDED_FIELDS = ["episodes", "spl_mean", "path_efficiency_mean", "stalled_s_mean", "min_person_m_mean",
                   "min_person_m_min", "min_ttc_s_median", "ttc_episodes", "jerk_mean", "intimate_pct", "personal_pct",
                   "n_reached", "n_collision", "n_timeout", "n_tipped", "n_aborted"]


def aggregate_extended(rows):
    """The social-navigation row for a set of episodes (dicts of score_messages, strings
    allowed; docs/metrics.md#per-suite-the-extended-table): means over the episodes that have
    the value (an empty cell is left out), min_ttc_s as the median over the episodes ever on
    a collision course (ttc_episodes of them), min_person_m as mean and minimum, and the
    number of episodes of each outcome class (from outcome, tipped and c_events where a row
    has no outcome_class). A statistic without any value is ''."""
    def values(k):
        return [float(r[k]) for r in rows if r.get(k) not in (None, "")]

    def mean(k, digits):
        xs = values(k)
        return round(sum(xs) / len(xs), digits) if xs else ""

    ttc = sorted(values("min_ttc_s"))
    median = ""
    if ttc:
        mid = len(ttc) // 2
        median = round(ttc[mid] if len(ttc) % 2 else 0.5 * (ttc[mid - 1] + ttc[mid]), 3)
    classes = dict.fromkeys(OUTCOME_CLASSES, 0)
    for r in rows:
        collided = r.get("c_events") not in (None, "") and float(r["c_events"]) > 0
        cls = r.get("outcome_class") or outcome_class(r.get("outcome", ""), r.get("tipped", False), collided)
        classes[cls] = classes.get(cls, 0) + 1
    people = values("min_person_m")
    return {
        "episodes": len(rows),
        "spl_mean": mean("spl", 3),
        "path_efficiency_mean": mean("path_efficiency", 3),
        "stalled_s_mean": mean("stalled_s", 2),
        "min_person_m_mean": round(sum(people) / len(people), 3) if people else "",
        "min_person_m_min": round(min(people), 3) if people else "",
        "min_ttc_s_median": median,
        "ttc_episodes": len(ttc),
        "jerk_mean": mean("jerk_mean", 3),
        "intimate_pct": mean("intimate_pct", 2),
        "personal_pct": mean("personal_pct", 2),
        **{f"n_{k}": classes[k] for k in OUTCOME_CLASSES},
    }
