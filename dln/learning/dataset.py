"""Bags -> one HDF5 dataset of network inputs and labels (``scripts/build_dataset``).

    scripts/build_dataset --bags DIR_OR_BAG... --out data/dataset.h5 [--index index.csv|json]

Every input goes through ``dln.learning.features`` (the same code the navigation node runs).
One sample per ``spec.sample_rate`` (2 Hz), aligned on scan stamps; see docs/learning.md
for the schema and every choice. Works on simulator bags and on real-robot bags (scan,
odom, tf, tracked_persons, cmd_vel and a global plan: ``global_plan/sampled`` or only
the full ``global_plan``; no ``sim/state``, no ``clock`` needed). Bags of closed-loop
imitation (DAgger) also hold ``dagger/label``: the expert's command at every tick becomes the
command label, and each sample records who drove and whether its future poses are the
expert's own motion (``driver``, ``future_ok``).
"""
import argparse
import bisect
import collections
import csv
import json
import math
import os
import sys
import time

import numpy as np

from dln.learning import features as F
from dln.robot import robot

SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)  # version 1: no driver, future_ok, expert_fraction (read as ones)
GOAL_TOLERANCE = robot().goal_tolerance   # m, config/robot.yaml (docs/metrics.md)
STAMP_TOL = 1e-3          # s: two stamps this close are the same tick
ODOM_HOLD = 0.1           # s: a scan this much after the last odometry still uses it
TF_HOLD = 0.5             # s: a transform is held this long beyond its last (or before its first) sample
MAX_POSE_GAP = 1.0        # s: no interpolation across a longer odometry gap

# key -> (default topic, accepted types (None: any, read duck-typed), required)
TOPICS = {
    "scan": ("/scan", ("sensor_msgs/LaserScan",)),
    "odom": ("/odom", ("nav_msgs/Odometry",)),
    "tf": ("/tf", ("tf2_msgs/TFMessage", "tf/tfMessage")),
    "tf_static": ("/tf_static", ("tf2_msgs/TFMessage",)),
    "persons": ("/tracked_persons", None),
    "sampled": ("/global_plan/sampled", ("nav_msgs/Path",)),
    "plan": ("/global_plan", ("nav_msgs/Path",)),
    "subgoal": ("/global_plan/subgoal", ("geometry_msgs/PoseStamped",)),
    "cmd": ("/cmd_vel", ("geometry_msgs/Twist", "geometry_msgs/TwistStamped")),
    "state": ("/sim/state", ("deep_local_nav/SimState",)),
    "events": ("/sim/episode", ("deep_local_nav/EpisodeEvent",)),
    "label": ("/dagger/label", ("deep_local_nav/DaggerLabel",)),
}
REQUIRED = ("scan", "odom", "tf", "persons", "cmd")  # plus one of sampled / plan; cmd not with labels
DROP_REASONS = ("no odom", "no tf", "no plan", "no cmd", "no label", "no future")
DRIVER_EXPERT = 1         # DaggerLabel.EXPERT (LEARNER = 0)
UNLABELLED_WARN = 0.05    # warn when more than this share of an episode's ticks has no label


class BagError(Exception):
    """A bag that cannot be used; the message is one line. kind: missing | corrupt | error."""

    def __init__(self, kind, message):
        super().__init__(message)
        self.kind = kind


def _sec(stamp):
    return stamp.secs + 1e-9 * stamp.nsecs


def _frame(name):
    return (name or "").lstrip("/")


# --------------------------------------------------------------------------------------
# A tiny 2D tf buffer over a bag's tf / tf_static messages

class TfTree2D:
    """Planar transforms (x, y, yaw) per parent -> child edge, looked up at a time.

    Dynamic edges interpolate between their samples and hold their first / last value up
    to ``hold`` seconds outside; static edges hold forever. ``lookup(target, source, t)``
    gives T_target_source (a pose of ``source`` in ``target``), composing the chain through
    the tree; raises LookupError when no chain or no sample covers t.
    """

    def __init__(self, hold=TF_HOLD):
        self.hold = hold
        self._dyn = {}       # (parent, child) -> [(t, x, y, yaw)]
        self._static = {}    # (parent, child) -> (x, y, yaw)
        self._adj = collections.defaultdict(set)
        self._arrays = {}

    def add(self, parent, child, t, x, y, yaw, static=False):
        parent, child = _frame(parent), _frame(child)
        key = (parent, child)
        if static:
            self._static[key] = (x, y, yaw)
        else:
            self._dyn.setdefault(key, []).append((t, x, y, yaw))
            self._arrays.pop(key, None)
        self._adj[parent].add(child)
        self._adj[child].add(parent)

    def add_msg(self, msg, static=False):
        for tr in msg.transforms:
            q = tr.transform.rotation
            self.add(tr.header.frame_id, tr.child_frame_id, _sec(tr.header.stamp), tr.transform.translation.x,
                     tr.transform.translation.y, F.yaw_from_quaternion(q), static)

    def _edge(self, parent, child, t):
        key = (parent, child)
        if key in self._static:
            return self._static[key]
        arr = self._arrays.get(key)
        if arr is None:
            samples = sorted(self._dyn[key], key=lambda s: s[0])
            arr = (np.array([s[0] for s in samples]), [s[1:] for s in samples])
            self._arrays[key] = arr
        ts, poses = arr
        if t < ts[0] - self.hold or t > ts[-1] + self.hold:
            raise LookupError(f"no {parent} -> {child} transform at {t:.3f} (samples {ts[0]:.3f} .. {ts[-1]:.3f})")
        if t <= ts[0]:
            return poses[0]
        if t >= ts[-1]:
            return poses[-1]
        p = F.interpolate_pose(ts, poses, t, max_gap=float("inf"))
        return p

    def _chain(self, target, source):
        prev = {target: None}
        queue = collections.deque([target])
        while queue:
            f = queue.popleft()
            if f == source:
                break
            for g in sorted(self._adj[f]):
                if g not in prev:
                    prev[g] = f
                    queue.append(g)
        if source not in prev:
            raise LookupError(f"no transform chain {target} -> {source}")
        chain = [source]
        while chain[-1] != target:
            chain.append(prev[chain[-1]])
        return chain[::-1]  # target ... source

    def lookup(self, target, source, t):
        target, source = _frame(target), _frame(source)
        if target == source:
            return (0.0, 0.0, 0.0)
        chain = self._chain(target, source)
        out = (0.0, 0.0, 0.0)
        for a, b in zip(chain[:-1], chain[1:]):
            if (a, b) in self._static or (a, b) in self._dyn:
                step = self._edge(a, b, t)
            else:
                step = F.invert(self._edge(b, a, t))
            out = F.compose(out, step)
        return out


# --------------------------------------------------------------------------------------
# Reading a bag

def _iter_physical(bag, topics):
    """Messages of ``topics`` in the order they were written (rosbag's read_messages sorts by
    record time and breaks ties by connection, which loses the order of a command and the
    next tick's scan recorded in the same 0.1 s of simulated time)."""
    try:
        conns = list(bag._get_connections(topics))
        entries = sorted(bag._get_entries(conns), key=lambda e: e.position)
        read = bag._read_message
    except AttributeError:  # a rosbag without these internals: record-time order
        yield from bag.read_messages(topics=topics)
        return
    for e in entries:
        yield read(e.position)


def _person_list(msg):
    people = getattr(msg, "persons", None)
    if people is None:
        people = getattr(msg, "people", None)
    if people is None:
        raise BagError("error", f"tracked persons message {type(msg).__name__} has no persons/people field")
    out = []
    for p in people:
        pid = getattr(p, "id", None)
        if pid is None:
            pid = getattr(p, "track_id", getattr(p, "object_id", None))
        pose = getattr(p, "pose", None)
        if pose is not None:
            pos = getattr(getattr(pose, "pose", pose), "position", None)
        else:
            pos = getattr(p, "position", None)
        if pid is None or pos is None:
            raise BagError("error", "tracked person without id or position")
        try:
            pid = int(pid)
        except (TypeError, ValueError):
            pid = abs(hash(str(pid))) % (2 ** 31)
        out.append((pid, pos.x, pos.y))
    return out


class BagData:
    """What the converter keeps of one bag (phase 1), all in physical order."""

    def __init__(self):
        self.scan_stamps = []      # every scan: stamp (s)
        self.selected = []         # indices into scan_stamps of the sample ticks
        self.ranges = []           # model lidar input of each selected scan
        self.geometries = {}       # (n, angle_min, inc, range_max) -> beams outside FOV
        self.cmd_after = []        # per cmd_vel: number of scans written before it
        self.cmds = []             # (v, w)
        self.odom = []             # (t, x, y, yaw, v, w)
        self.odom_frame = None
        self.tf = TfTree2D()
        self.persons = []          # (t, frame, [(id, x, y)])
        self.sampled = []          # (t, frame, points [10, 2])
        self.plans = []            # (t, frame, points [N, 2]) full plans
        self.subgoals = []         # (t, frame, x, y, yaw)
        self.states = []           # (t, episode, scenario, tipped, (x, y), (gx, gy), missed_deadlines)
        self.outcomes = {}         # sim episode number -> outcome of its ENDED event (sim/episode)
        self.labels = []           # dagger/label: (t, expert_v, expert_w, driver)


def _select(stamp, due, period, tol):
    """Anchored 2 Hz grid over scan stamps: (selected?, next due)."""
    if due is None:
        return True, stamp + period
    if stamp >= due - tol:
        while due - tol <= stamp:
            due += period
        return True, due
    return False, due


def read_bag(path, topics, spec):
    """Phase 1: a BagData of the bag at ``path``; BagError (one line) when it cannot be used."""
    import rosbag
    try:
        bag = rosbag.Bag(path, "r")
    except rosbag.ROSBagUnindexedException:
        raise BagError("corrupt", "unindexed bag (truncated or still being recorded; `rosbag reindex` may repair it)")
    except Exception as e:  # noqa: BLE001 - every way a file can fail to be a bag
        raise BagError("corrupt", f"cannot open as a bag ({type(e).__name__}: {str(e).strip() or 'no detail'})")
    with bag:
        info = bag.get_type_and_topic_info().topics
        present = {}
        for key, (_default, types) in TOPICS.items():
            name = topics[key]
            if name in info:
                if types is not None and info[name].msg_type not in types:
                    raise BagError("missing", f"topic {name} has type {info[name].msg_type}, expected "
                                              f"{' or '.join(types)}")
                if info[name].message_count > 0:
                    present[key] = name
        # with labels the command labels come from them: cmd_vel is not needed
        required = [k for k in REQUIRED if not (k == "cmd" and "label" in present)]
        missing = [topics[k] for k in required if k not in present]
        if "sampled" not in present and "plan" not in present:
            missing.append(f"a global plan ({topics['sampled']} or {topics['plan']})")
        if missing:
            raise BagError("missing", "missing topics: " + ", ".join(missing))
        try:
            return _read_messages(bag, present, spec)
        except BagError:
            raise
        except Exception as e:  # noqa: BLE001 - a chunk that does not decompress, a record cut short...
            raise BagError("corrupt", f"unreadable bag data ({type(e).__name__}: {str(e).strip() or 'no detail'})")


def _read_messages(bag, present, spec):
    data = BagData()
    by_topic = {name: key for key, name in present.items()}
    period = 1.0 / spec.sample_rate
    tol = 0.1 * period
    due = None
    for topic, msg, _t in _iter_physical(bag, list(by_topic)):
        key = by_topic[topic]
        if key == "scan":
            stamp = _sec(msg.header.stamp)
            take, due = _select(stamp, due, period, tol)
            if take:
                r, outside = F.lidar_input_from_msg(msg, spec, return_outside=True)
                geom = (len(msg.ranges), round(msg.angle_min, 6), round(msg.angle_increment, 8),
                        round(msg.range_max, 3))
                data.geometries.setdefault(geom, outside)
                data.selected.append(len(data.scan_stamps))
                data.ranges.append(r)
            data.scan_stamps.append(stamp)
        elif key == "cmd":
            tw = getattr(msg, "twist", msg)
            data.cmd_after.append(len(data.scan_stamps))
            data.cmds.append((tw.linear.x, tw.angular.z))
        elif key == "odom":
            p = msg.pose.pose
            data.odom_frame = data.odom_frame or _frame(msg.header.frame_id)
            data.odom.append((_sec(msg.header.stamp), p.position.x, p.position.y, F.yaw_from_quaternion(p.orientation),
                              msg.twist.twist.linear.x, msg.twist.twist.angular.z))
        elif key in ("tf", "tf_static"):
            data.tf.add_msg(msg, static=(key == "tf_static"))
        elif key == "persons":
            data.persons.append((_sec(msg.header.stamp), _frame(msg.header.frame_id), _person_list(msg)))
        elif key in ("sampled", "plan"):
            pts = np.array([(ps.pose.position.x, ps.pose.position.y) for ps in msg.poses],
                           dtype=np.float64).reshape(-1, 2)
            stamp = _sec(msg.header.stamp) or _t.to_sec()
            (data.sampled if key == "sampled" else data.plans).append((stamp, _frame(msg.header.frame_id), pts))
        elif key == "subgoal":
            p = msg.pose
            data.subgoals.append((_sec(msg.header.stamp), _frame(msg.header.frame_id), p.position.x, p.position.y,
                                  F.yaw_from_quaternion(p.orientation)))
        elif key == "state":
            data.states.append((_sec(msg.header.stamp), int(msg.episode), msg.scenario, bool(msg.tipped),
                                (msg.robot_pose.position.x, msg.robot_pose.position.y), (msg.goal.x, msg.goal.y),
                                int(msg.missed_deadlines)))
        elif key == "events":
            if msg.event == 1 and msg.outcome:  # ENDED
                data.outcomes[int(msg.episode)] = msg.outcome
        elif key == "label":
            data.labels.append((_sec(msg.header.stamp), float(msg.expert_v), float(msg.expert_w), int(msg.driver)))
    return data


# --------------------------------------------------------------------------------------
# cmd_vel alignment

def command_agreement(data, cmd_of_scan):
    """How often the odometry moves toward the command paired with a scan: (agree, total).

    For every scan k with a command and odometry stamped like scans k and k+1, each of v, w
    whose command differs from the measured velocity by more than 0.05 m/s / 0.1 rad/s counts;
    it agrees when the velocity at k+1 changed in the command's direction. A correct pairing
    agrees nearly always in simulation (the command acts from k to k+1); a pairing off by a
    tick does not.
    """
    by_stamp = {int(round(o[0] * 1e6)): o for o in data.odom}
    agree = total = 0
    for k in range(len(data.scan_stamps) - 1):
        c = cmd_of_scan[k]
        if c < 0:
            continue
        a = by_stamp.get(int(round(data.scan_stamps[k] * 1e6)))
        b = by_stamp.get(int(round(data.scan_stamps[k + 1] * 1e6)))
        if a is None or b is None:
            continue
        for cmd, v0, v1, threshold in ((data.cmds[c][0], a[4], b[4], 0.05), (data.cmds[c][1], a[5], b[5], 0.1)):
            if abs(cmd - v0) > threshold:
                total += 1
                agree += (v1 - v0) * (cmd - v0) > 0
    return agree, total


def align_commands(data, mode="auto"):
    """Command index for every scan (-1: none), the mode used and command_agreement of the result.

    fifo: the k-th cmd_vel written after the first scan answers the k-th scan. In lockstep
    the controller answers every tick exactly once, but rosbag record writes each topic
    from its own connection and lags on the heavy ones (in the simulator at 20x real time
    the scans were seen written up to 55 ticks behind the commands), so the written order
    says little about which tick a command answers; the count does. One command fewer than
    scans: the final tick's answer is missing, unless the odometry says the first one is
    (command_agreement decides). after: the first cmd_vel written after the scan
    (free-running robots, teleoperation at its own rate). auto: fifo when there are as many
    commands as scans, or one fewer, and the simulator, if any, reports no missed deadline;
    after otherwise.
    """
    n_scans, n_cmds = len(data.scan_stamps), len(data.cmds)
    first = bisect.bisect_right(data.cmd_after, 0)  # commands written before any scan answer nothing
    cmd_idx = list(range(first, n_cmds))
    missed = max((s[6] for s in data.states), default=0)
    if mode == "auto":
        mode = "fifo" if len(cmd_idx) in (n_scans, n_scans - 1) and missed == 0 else "after"
    out = np.full(n_scans, -1, dtype=np.int64)
    if mode == "fifo":
        for k, c in enumerate(cmd_idx[:n_scans]):
            out[k] = c
        if len(cmd_idx) == n_scans - 1 and n_scans > 1:
            lost_first = np.full(n_scans, -1, dtype=np.int64)
            lost_first[1:] = cmd_idx
            a0, t0 = command_agreement(data, out)
            a1, t1 = command_agreement(data, lost_first)
            if t1 - a1 < t0 - a0 and t0 - a0 >= 2:
                return lost_first, "fifo (first command lost)", (a1, t1)
    else:
        after = np.asarray(data.cmd_after, dtype=np.int64)
        for k in range(n_scans):
            j = int(np.searchsorted(after, k + 1))  # first command with > k scans before it
            out[k] = j if j < n_cmds else -1
    return out, mode, command_agreement(data, out)


# --------------------------------------------------------------------------------------
# Phase 2: samples

class _PlanCursor:
    """The full global plan in effect at a time, with the planner's hint chain."""

    def __init__(self, plans, spec):
        self.plans = sorted(enumerate(plans), key=lambda ip: (ip[1][0], ip[0]))
        self.stamps = [p[1][0] for p in self.plans]
        self.spec = spec
        self.current = None
        self.arc = None
        self.hint = None

    def at(self, t):
        i = bisect.bisect_right(self.stamps, t + STAMP_TOL) - 1
        if i < 0:
            return None
        plan = self.plans[i][1]
        if plan is not self.current:
            self.current = plan
            self.arc = F.path_arc_lengths(plan[2])
            self.hint = 0  # the planner restarts its hint at 0 after every new plan
        return plan if len(plan[2]) else None

    def advance(self, t, robot_xy):
        """One planner step at time t (every odometry message): returns (G, closest)."""
        plan = self.at(t)
        if plan is None:
            return None
        s = self.spec
        g, closest = F.sample_plan(plan[2], robot_xy, self.hint, s.plan_points, s.plan_spacing,
                                   s.plan_search_back, s.plan_search_ahead, arc_lengths=self.arc)
        self.hint = closest
        return g, closest


def _near(stamps, t):
    """Index of the element of sorted ``stamps`` within STAMP_TOL of t (the last such), or -1."""
    i = bisect.bisect_right(stamps, t + STAMP_TOL) - 1
    return i if i >= 0 and abs(stamps[i] - t) <= STAMP_TOL else -1


def _segments(data):
    """Episodes in the bag: [(start, end, state or None)], from sim/state's episode number."""
    if not data.states:
        return [(-math.inf, math.inf, None)]
    states = sorted(data.states, key=lambda s: s[0])
    segs = []
    start, last = states[0], states[0]
    for s in states[1:]:
        if s[1] != last[1]:
            segs.append((start[0], last[0], start, last))
            start = s
        last = s
    segs.append((start[0], last[0], start, last))
    out = []
    for k, (a, b, first, final) in enumerate(segs):
        lo = -math.inf if k == 0 else a - STAMP_TOL
        hi = math.inf if k == len(segs) - 1 else segs[k + 1][0] - STAMP_TOL
        out.append((lo, hi, (first, final)))
    return out


def _outcome(final_state, data, tf, seg_odom):
    """reached | tipped | timeout (sim/episode's words) | not reached (sim, no event) | unknown (robot)."""
    if final_state is not None:
        _, episode, scenario, tipped, (x, y), (gx, gy), _ = final_state
        if episode in data.outcomes:
            return data.outcomes[episode]
        if tipped:
            return "tipped"
        if math.hypot(gx - x, gy - y) < GOAL_TOLERANCE:
            return "reached"
        return "not reached"
    # real robot: the goal is the end of the last global plan
    plans = [p for p in data.plans if len(p[2])] or [p for p in data.sampled if len(p[2])]
    if not plans or not seg_odom:
        return "unknown"
    t, x, y, yaw = seg_odom[-1][:4]
    _, frame, pts = max(plans, key=lambda p: p[0])
    try:
        pose = F.compose(tf.lookup(frame, data.odom_frame, t), (x, y, yaw))
    except LookupError:
        return "unknown"
    return "reached" if math.hypot(pts[-1][0] - pose[0], pts[-1][1] - pose[1]) < GOAL_TOLERANCE else "unknown"


def _subgoal_from_plan_points(points, robot_xy, lookahead):
    """Sub-goal walked along G itself (no full plan in the bag)."""
    s = F._arc_lengths(np.asarray(points))
    ahead = np.nonzero(s >= lookahead)[0]
    g = points[ahead[0]] if len(ahead) else points[-1]
    return float(g[0]), float(g[1]), math.atan2(g[1] - robot_xy[1], g[0] - robot_xy[0])


class _Labels:
    """A bag's dagger/label messages (one per control tick of a learner driving with the expert
    watching), sorted by stamp: the expert's command and who drove."""

    def __init__(self, labels):
        labels = sorted(labels, key=lambda lab: lab[0])
        self.t = [lab[0] for lab in labels]
        self.cmd = [(lab[1], lab[2]) for lab in labels]
        self.driver = np.array([lab[3] for lab in labels], dtype=np.uint8)

    def __bool__(self):
        return bool(self.t)

    def at(self, t):
        """Index of the label of the tick stamped t, or -1."""
        return _near(self.t, t)

    def _range(self, t0, t1):
        return bisect.bisect_left(self.t, t0), bisect.bisect_right(self.t, t1)

    def expert_throughout(self, t0, t1):
        """Whether every label stamped in [t0, t1] has driver EXPERT."""
        i, j = self._range(t0, t1)
        return bool(np.all(self.driver[i:j] == DRIVER_EXPERT))

    def expert_fraction(self, lo, hi):
        """Share of the labels in [lo, hi] whose command the expert drove (NaN without labels)."""
        i, j = self._range(lo, hi)
        return float(np.mean(self.driver[i:j] == DRIVER_EXPERT)) if j > i else math.nan


class _Drop(Exception):
    """A sample tick left out; the message is its drop reason (DROP_REASONS)."""


class _Bag:
    """What every episode of a bag shares: the odometry, plans, sub-goals and people sorted by
    stamp, the command of every scan and the labels."""

    def __init__(self, data, spec, cmd_of_scan):
        self.data = data
        odom = np.asarray(data.odom, dtype=np.float64).reshape(-1, 6)
        self.odom = odom[np.argsort(odom[:, 0], kind="stable")]
        self.odom_t = self.odom[:, 0]
        self.odom_pose = [tuple(p) for p in self.odom[:, 1:4]]
        self.tf = data.tf
        self.odom_frame = data.odom_frame or "odom"
        self.sampled = sorted(data.sampled, key=lambda s: s[0])
        self.sampled_t = [s[0] for s in self.sampled]
        self.subgoals = sorted(data.subgoals, key=lambda s: s[0])
        self.subgoal_t = [s[0] for s in self.subgoals]
        self.persons = sorted(enumerate(data.persons), key=lambda ip: (ip[1][0], ip[0]))
        # the planner's hint chain is stepped only when G or the sub-goal of some tick must come
        # from the full plan
        self.need_cursor = bool(data.plans) and any(
            _near(self.sampled_t, data.scan_stamps[i]) < 0 or _near(self.subgoal_t, data.scan_stamps[i]) < 0
            for i in data.selected)
        self.cmd_of_scan = cmd_of_scan
        self.labels = _Labels(data.labels)


class _Episode:
    """The samples of one episode (the bag's ticks in [lo, hi]), built tick by tick in stamp order."""

    def __init__(self, bag, spec, lo, hi, states, drops):
        self.bag, self.spec, self.lo, self.hi, self.drops = bag, spec, lo, hi, drops
        self.first_state, final_state = states if states else (None, None)
        in_seg = (bag.odom_t >= lo) & (bag.odom_t <= hi)
        self.seg_idx = np.nonzero(in_seg)[0]
        seg_odom = [tuple(bag.odom[i]) for i in self.seg_idx]
        self.seg_t = bag.odom_t[self.seg_idx]
        self.seg_pose = [bag.odom_pose[i] for i in self.seg_idx]
        self.outcome = _outcome(final_state, bag.data, bag.tf, seg_odom)
        self.pad = self.outcome == "reached"
        self.poses_for_labels = np.array([(p[0], p[1], p[2], p[3]) for p in seg_odom]).reshape(-1, 4)
        self.history = F.PeopleHistory(spec)
        self.cursor = _PlanCursor(bag.data.plans, spec)
        self.next_person = 0
        self.next_odom = 0  # index into seg_idx for the plan cursor's per-odometry steps
        self.last_step = None
        self.future_unavailable = 0
        self.rows = collections.defaultdict(list)

    def _feed_people(self, t):
        """Every tracker message up to t feeds the history (not only the sampled ticks)."""
        bag = self.bag
        while self.next_person < len(bag.persons) and bag.persons[self.next_person][1][0] <= t + STAMP_TOL:
            pt, pframe, plist = bag.persons[self.next_person][1]
            self.next_person += 1
            if not (self.lo <= pt <= self.hi):
                continue
            if pframe and pframe != bag.odom_frame:
                try:
                    T = bag.tf.lookup(bag.odom_frame, pframe, pt)
                except LookupError:
                    continue
                plist = [(pid,) + tuple(F.compose(T, (x, y, 0.0))[:2]) for pid, x, y in plist]
            self.history.update(pt, plist)

    def _step_planner(self, t):
        """Planner steps (hint chain) at every odometry message up to t."""
        bag = self.bag
        while bag.need_cursor and self.next_odom < len(self.seg_idx) and self.seg_t[self.next_odom] <= t + STAMP_TOL:
            ot = self.seg_t[self.next_odom]
            op = self.seg_pose[self.next_odom]
            self.next_odom += 1
            plan = self.cursor.at(ot)
            if plan is None:
                continue
            try:
                rp = F.compose(bag.tf.lookup(plan[1], bag.odom_frame, ot), op)
            except LookupError:
                continue
            self.last_step = (ot, self.cursor.advance(ot, rp[:2]))

    def _odometry(self, t):
        """(pose in odom, v, w) at t."""
        seg_t, seg_pose = self.seg_t, self.seg_pose
        pose = F.interpolate_pose(seg_t, seg_pose, t, MAX_POSE_GAP) if len(seg_t) else None
        if pose is None and len(seg_t) and 0 <= t - seg_t[-1] <= ODOM_HOLD:
            pose = seg_pose[-1]
        if pose is None:
            raise _Drop("no odom")
        j = int(np.searchsorted(seg_t, t + STAMP_TOL)) - 1
        v, w = self.bag.odom[self.seg_idx[max(j, 0)], 4:6]
        return pose, v, w

    def _lookup(self, frame, t):
        try:
            return self.bag.tf.lookup(frame, self.bag.odom_frame, t)
        except LookupError:
            raise _Drop("no tf")

    def _global_plan(self, t, pose):
        """G at t: (frame, points, full plan in effect or None, closest index or None, robot pose in G's frame)."""
        bag, spec = self.bag, self.spec
        gi = _near(bag.sampled_t, t)
        plan = self.cursor.at(t)
        closest = None
        if gi >= 0 and len(bag.sampled[gi][2]) == spec.plan_points:
            g_frame, g_pts = bag.sampled[gi][1], bag.sampled[gi][2]
        elif plan is not None:
            g_frame = plan[1]
            if self.last_step is None or abs(self.last_step[0] - t) > STAMP_TOL or self.last_step[1] is None:
                rp = F.compose(self._lookup(g_frame, t), pose)
                self.last_step = (t, self.cursor.advance(t, rp[:2]))
            g_pts, closest = self.last_step[1]
        else:
            raise _Drop("no plan")
        robot_map = F.compose(self._lookup(g_frame, t), pose)
        return g_frame, g_pts, plan, closest, robot_map

    def _subgoal(self, t, pose, g_frame, g_pts, plan, closest, robot_map):
        """The sub-goal input: the recorded sub-goal, else 2 m along the full plan, else along G."""
        bag, spec = self.bag, self.spec
        si = _near(bag.subgoal_t, t)
        if si >= 0:
            _, s_frame, sx, sy, syaw = bag.subgoals[si]
            robot_s = robot_map if s_frame == g_frame else F.compose(self._lookup(s_frame, t), pose)
            return F.subgoal_input((sx, sy), robot_s, syaw, spec)
        if plan is not None and plan[1] == g_frame:
            last = self.last_step
            if closest is None and last is not None and abs(last[0] - t) <= STAMP_TOL and last[1]:
                closest = last[1][1]
            if closest is None:
                closest = F.closest_path_index(plan[2], robot_map[:2], self.cursor.hint, spec.plan_search_back,
                                               spec.plan_search_ahead)
            sx, sy, syaw = F.subgoal_pose_from_path(plan[2], closest, robot_map[:2], spec.subgoal_lookahead)
        else:
            sx, sy, syaw = _subgoal_from_plan_points(g_pts, robot_map[:2], spec.subgoal_lookahead)
        return F.subgoal_input((sx, sy), robot_map, syaw, spec)

    def _command(self, t, scan_i):
        """(cmd label, driver): the label's expert command in a labelled bag, else the cmd_vel
        that answered the tick (the expert's own: driver EXPERT)."""
        labels = self.bag.labels
        if labels:
            li = labels.at(t)
            if li < 0:
                raise _Drop("no label")
            return labels.cmd[li], int(labels.driver[li])
        c = self.bag.cmd_of_scan[scan_i]
        if c < 0:
            raise _Drop("no cmd")
        return self.bag.data.cmds[c], DRIVER_EXPERT

    def _future(self, t):
        """(future poses, future_ok). Without labels every future is the expert's own motion and a
        tick without one is dropped; with labels such a tick is kept with zeros and future_ok 0,
        and future_ok is 1 only when the expert drove every tick of [t, t + horizon]."""
        spec, labels = self.spec, self.bag.labels
        future = F.future_pose_labels(self.poses_for_labels, t, spec, pad=self.pad, max_gap=MAX_POSE_GAP)
        if not labels:
            if future is None:
                raise _Drop("no future")
            return future, 1
        if future is None:
            self.future_unavailable += 1
            return np.zeros((spec.future_steps, 4), dtype=np.float32), 0
        horizon = spec.future_steps * spec.future_dt
        ok = labels.expert_throughout(max(t - STAMP_TOL, self.lo), min(t + horizon + STAMP_TOL, self.hi))
        return future, int(ok)

    def tick(self, sel_k, scan_i):
        """One sample tick: appends its row, or counts its drop reason."""
        t = self.bag.data.scan_stamps[scan_i]
        self._feed_people(t)
        self._step_planner(t)
        try:
            pose, v, w = self._odometry(t)
            g_frame, g_pts, plan, closest, robot_map = self._global_plan(t, pose)
            subgoal = self._subgoal(t, pose, g_frame, g_pts, plan, closest, robot_map)
            cmd, driver = self._command(t, scan_i)
            future, future_ok = self._future(t)
        except _Drop as d:
            self.drops[str(d)] += 1
            return
        people, mask = self.history.features(pose, t, self.spec)
        rows = self.rows
        rows["ranges"].append(self.bag.data.ranges[sel_k])
        rows["plan"].append(F.plan_input(g_pts, robot_map, self.spec))
        rows["subgoal"].append(subgoal)
        rows["odom"].append(F.odom_input(v, w))
        rows["people"].append(people)
        rows["people_mask"].append(mask)
        rows["cmd"].append(np.asarray(cmd, dtype=np.float32))
        rows["future"].append(future)
        rows["t"].append(t)
        rows["pose_map"].append(robot_map)
        rows["driver"].append(driver)
        rows["future_ok"].append(future_ok)

    def label_coverage(self):
        """(scan ticks of the episode, how many of them have no label); (0, 0) without labels."""
        labels = self.bag.labels
        if not labels:
            return 0, 0
        stamps = [t for t in self.bag.data.scan_stamps if self.lo <= t <= self.hi]
        return len(stamps), sum(labels.at(t) < 0 for t in stamps)

    def result(self):
        scenario_path = self.first_state[2] if self.first_state else ""
        t_lo = self.seg_t[0] if len(self.seg_t) else math.nan
        t_hi = self.seg_t[-1] if len(self.seg_t) else math.nan
        labels = self.bag.labels
        ticks, unlabelled = self.label_coverage()
        return {
            "scenario": os.path.splitext(os.path.basename(scenario_path))[0] if scenario_path else "",
            "scenario_path": scenario_path,
            "sim_episode": self.first_state[1] if self.first_state else -1,
            "outcome": self.outcome,
            "duration": float(t_hi - t_lo),
            "rows": self.rows,
            "expert_fraction": labels.expert_fraction(self.lo, self.hi) if labels else 1.0,
            "ticks": ticks,
            "unlabelled_ticks": unlabelled,
            "future_unavailable": self.future_unavailable,
        }


def build_samples(data, spec, cmd_mode="auto"):
    """Phase 2: (episode dicts with their sample rows, drop counts, cmd alignment mode, (agree, checked)
    of command_agreement). In a bag with dagger/label messages the command labels come from them
    (mode "label") instead of the cmd_vel alignment."""
    drops = collections.Counter()
    if data.labels:
        cmd_of_scan, mode, agreement = np.full(len(data.scan_stamps), -1, dtype=np.int64), "label", (0, 0)
    else:
        cmd_of_scan, mode, agreement = align_commands(data, cmd_mode)
    bag = _Bag(data, spec, cmd_of_scan)
    episodes = []
    for lo, hi, states in _segments(data):
        ep = _Episode(bag, spec, lo, hi, states, drops)
        for sel_k, scan_i in enumerate(data.selected):
            if lo <= data.scan_stamps[scan_i] <= hi:
                ep.tick(sel_k, scan_i)
        episodes.append(ep.result())
    return episodes, drops, mode, agreement


# --------------------------------------------------------------------------------------
# HDF5 output

def _columns(spec):
    P, K = spec.max_people, spec.people_dim
    return {  # name: (per-sample shape, dtype, compression)
        "ranges": ((spec.beams,), np.float16, "lzf"),
        "plan": ((spec.plan_points, 2), np.float32, None),
        "subgoal": ((3,), np.float32, None),
        "odom": ((2,), np.float32, None),
        "people": ((P, K), np.float32, "lzf"),
        "people_mask": ((P,), np.float32, None),
        "cmd": ((2,), np.float32, None),
        "future": ((spec.future_steps, 4), np.float32, None),
        "episode": ((), np.int32, None),
        "t": ((), np.float64, None),
        "pose_map": ((3,), np.float64, None),
        "driver": ((), np.uint8, None),
        "future_ok": ((), np.uint8, None),
    }


# per-sample columns of schema 2 that rows of plain demonstrations may leave out (all ones: the
# expert drove, and the future is the expert's own motion)
ONES_BY_DEFAULT = ("driver", "future_ok")


class H5Writer:
    def __init__(self, path, spec):
        import h5py
        self.h5 = h5py.File(path, "w")
        self.spec = spec
        self.cols = _columns(spec)
        self.n = 0
        for name, (shape, dtype, comp) in self.cols.items():
            self.h5.create_dataset(name, shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype,
                                   chunks=(256,) + shape, compression=comp, track_times=False)
        self.episodes = collections.defaultdict(list)
        self.skipped = []

    def add_episode(self, bag_name, bag_path, ep, cmd_mode):
        rows = ep["rows"]
        n = len(rows["t"])
        index = len(self.episodes["bag"])
        if n:
            for name, (shape, dtype, _) in self.cols.items():
                ds = self.h5[name]
                if name == "episode":
                    arr = np.full(n, index, dtype=dtype)
                elif name in ONES_BY_DEFAULT:
                    arr = np.asarray(rows[name] if name in rows else np.ones(n), dtype=np.int64).astype(dtype)
                else:
                    arr = np.asarray(rows[name], dtype=np.float64 if dtype == np.float64 else np.float32)
                    arr = arr.astype(dtype).reshape((n,) + shape)
                ds.resize(self.n + n, axis=0)
                ds[self.n:self.n + n] = arr
        e = self.episodes
        e["bag"].append(bag_name)
        e["bag_path"].append(bag_path)
        e["scenario"].append(ep["scenario"])
        e["scenario_path"].append(ep["scenario_path"])
        e["outcome"].append(ep["outcome"])
        e["cmd_alignment"].append(cmd_mode)
        e["sim_episode"].append(ep["sim_episode"])
        e["first"].append(self.n)
        e["count"].append(n)
        e["duration"].append(ep["duration"])
        e["expert_fraction"].append(ep.get("expert_fraction", 1.0))
        self.n += n

    def close(self, extra_attrs):
        import h5py
        strs = h5py.string_dtype("utf-8")
        g = self.h5.create_group("episodes")
        for name in ("bag", "bag_path", "scenario", "scenario_path", "outcome", "cmd_alignment"):
            g.create_dataset(name, data=np.array(self.episodes[name], dtype=object), dtype=strs, track_times=False)
        g.create_dataset("sim_episode", data=np.array(self.episodes["sim_episode"], dtype=np.int64), track_times=False)
        g.create_dataset("first", data=np.array(self.episodes["first"], dtype=np.int64), track_times=False)
        g.create_dataset("count", data=np.array(self.episodes["count"], dtype=np.int64), track_times=False)
        g.create_dataset("duration", data=np.array(self.episodes["duration"], dtype=np.float64), track_times=False)
        g.create_dataset("expert_fraction", data=np.array(self.episodes["expert_fraction"], dtype=np.float64),
                         track_times=False)
        s = self.h5.create_group("skipped")
        s.create_dataset("bag", data=np.array([b for b, _ in self.skipped], dtype=object), dtype=strs,
                         track_times=False)
        s.create_dataset("reason", data=np.array([r for _, r in self.skipped], dtype=object), dtype=strs,
                         track_times=False)
        a = self.h5.attrs
        a["schema_version"] = SCHEMA_VERSION
        a["feature_spec"] = self.spec.to_json()
        a["feature_fingerprint"] = self.spec.fingerprint()
        a["num_samples"] = self.n
        a["num_episodes"] = len(self.episodes["bag"])
        for k, v in extra_attrs.items():
            a[k] = v
        self.h5.close()


def open_dataset(path):
    """(h5py.File, FeatureSpec) of a dataset written here (schema 1 or 2; read the columns with
    read_column); refuses another schema version."""
    import h5py
    h5 = h5py.File(path, "r")
    version = int(h5.attrs.get("schema_version", -1))
    if version not in READABLE_VERSIONS:
        h5.close()
        raise ValueError(f"{path}: dataset schema version {version}, this code reads "
                         f"{' and '.join(map(str, READABLE_VERSIONS))}")
    return h5, F.FeatureSpec.from_json(h5.attrs["feature_spec"])


def read_column(h5, name, n=None):
    """The first n rows (all: None) of a dataset of an open_dataset file, e.g. "cmd" or
    "episodes/expert_fraction". A version-1 file has no driver, future_ok, expert_fraction: they
    read as ones (its samples are plain demonstrations)."""
    if name in h5:
        return h5[name][:n] if n is not None else h5[name][:]
    if int(h5.attrs["schema_version"]) == 1:
        if name in ONES_BY_DEFAULT:
            total = h5["t"].shape[0]
            return np.ones(total if n is None else min(n, total), dtype=np.uint8)
        if name == "episodes/expert_fraction":
            return np.ones(h5["episodes/first"].shape[0], dtype=np.float64)[:n]
    raise ValueError(f"{h5.filename}: no dataset {name!r} (schema {int(h5.attrs['schema_version'])})")


# --------------------------------------------------------------------------------------
# CLI

def find_bags(inputs):
    """Bag files of the arguments (folders searched recursively), sorted by name then path."""
    found, missing = set(), []
    for item in inputs:
        if os.path.isdir(item):
            for root, _dirs, files in os.walk(item):
                for f in files:
                    if f.endswith(".bag"):
                        found.add(os.path.abspath(os.path.join(root, f)))
        elif os.path.isfile(item):
            found.add(os.path.abspath(item))
        else:
            missing.append(item)
    return sorted(found, key=lambda p: (os.path.basename(p), p)), missing


def _warn(msg):
    from tqdm import tqdm
    tqdm.write(f"build_dataset: {msg}", file=sys.stderr)


def _geometry_warning(bag_name, geoms, spec, warned):
    for (n, amin, inc, rmax), outside in geoms.items():
        key = (n, amin, inc)
        if key in warned:
            continue
        same = n == spec.beams and abs(amin - spec.angle_min) <= 1e-5 and abs(inc - spec.angle_increment) <= 1e-7
        if same:
            continue
        warned.add(key)
        span = math.degrees(inc * (n - 1))
        _warn(f"warning: {bag_name}: scan geometry {n} beams from {math.degrees(amin):.1f} deg over {span:.1f} deg "
              f"(max {rmax:g} m) differs from the model's {spec.beams} beams over {spec.fov_deg:g} deg: resampled by "
              f"angle; {outside} model beams outside the sensor's field of view read {spec.lidar_clip:g} m (free)")


def _label_warning(path, episodes, topic):
    """One line for a labelled bag where more than 5 % of an episode's ticks have no label."""
    bad = [ep for ep in episodes if ep["ticks"] and ep["unlabelled_ticks"] > UNLABELLED_WARN * ep["ticks"]]
    if bad:
        worst = max(bad, key=lambda ep: ep["unlabelled_ticks"] / ep["ticks"])
        _warn(f"warning: {path}: {len(bad)} of {len(episodes)} episode(s) have more than {UNLABELLED_WARN:.0%} of "
              f"their ticks without a {topic} message (worst {worst['unlabelled_ticks']} of {worst['ticks']}); "
              f"those sample ticks are dropped (no label)")


def convert(bags, out, spec, topics, index_path=None, cmd_mode="auto", debug=False, progress=None, outcomes=None):
    """Converts ``bags`` into ``out``. Returns (exit status, summary dict)."""
    from dln.progress import bar as progress_bar
    started = time.time()
    rows_index = []
    tmp = out + ".partial"
    os.makedirs(os.path.dirname(os.path.abspath(out)) or ".", exist_ok=True)
    writer = H5Writer(tmp, spec)
    warned = set()
    total_drops = collections.Counter()
    labelled = {"bags": 0, "labels": 0, "expert": 0, "future_unavailable": 0}
    single = len(bags) == 1
    ok_bags = 0
    try:
        for path in progress_bar(bags, desc="build_dataset", unit="bag", disable=progress):
            name = os.path.basename(path)
            t0 = time.time()
            row = {"bag": name, "path": path, "status": "converted", "reason": "", "samples": 0, "episodes": 0,
                   "cmd_alignment": "", "cmd_check": "", "dropped": "", "future_unavailable": 0,
                   "expert_fraction": 1.0, "seconds": 0.0}
            try:
                data = read_bag(path, topics, spec)
                episodes, drops, mode, (agree, checked) = build_samples(data, spec, cmd_mode)
            except BagError as e:
                kind = {"missing": "skipped (missing topics)",
                        "corrupt": "skipped (corrupt)"}.get(e.kind, "skipped (error)")
                row.update(status=kind, reason=str(e))
                writer.skipped.append((name, str(e)))
                if single:
                    _warn(f"error: {path}: {e}")
                else:
                    _warn(f"warning: skipping {path}: {e}")
                rows_index.append(row)
                continue
            except Exception as e:  # noqa: BLE001 - one line per bad bag, never a traceback wall
                if debug:
                    raise
                msg = f"conversion failed ({type(e).__name__}: {str(e).strip() or 'no detail'}; --debug shows where)"
                row.update(status="skipped (error)", reason=msg)
                writer.skipped.append((name, msg))
                _warn(f"error: {path}: {msg}" if single else f"warning: skipping {path}: {msg}")
                rows_index.append(row)
                continue
            _geometry_warning(name, data.geometries, spec, warned)
            _label_warning(path, episodes, topics["label"])
            n = 0
            kept = [ep for ep in episodes if outcomes is None or ep["outcome"] in outcomes]
            for ep in episodes:
                if ep not in kept:
                    drops["episode outcome " + str(ep["outcome"])] += len(ep["rows"]["t"])
            episodes = kept
            for ep in episodes:
                writer.add_episode(name, path, ep, mode)
                n += len(ep["rows"]["t"])
            total_drops.update(drops)
            ok_bags += 1
            if data.labels:
                expert = sum(lab[3] == DRIVER_EXPERT for lab in data.labels)
                unavailable = sum(ep["future_unavailable"] for ep in episodes)
                labelled["bags"] += 1
                labelled["labels"] += len(data.labels)
                labelled["expert"] += expert
                labelled["future_unavailable"] += unavailable
                row.update(future_unavailable=unavailable, expert_fraction=round(expert / len(data.labels), 4))
            if checked >= 20 and agree < 0.8 * checked:
                _warn(f"warning: {path}: the odometry follows the paired cmd_vel at only {agree} of {checked} ticks "
                      f"({mode}): the commands may be misaligned (try --cmd-align)")
            row.update(samples=n, episodes=len(episodes), cmd_alignment=mode, cmd_check=f"{agree}/{checked}",
                       # the tick reasons, then the episodes left out by --outcomes (a failed
                       # episode's bag is otherwise "empty" for a reason it did not have)
                       dropped=";".join(f"{k}={drops[k]}" for k in (*DROP_REASONS, *sorted(set(drops) - set(DROP_REASONS)))
                                        if drops[k]),
                       seconds=round(time.time() - t0, 3))
            if n == 0:
                row.update(status="empty", reason="no usable sample (" + (row["dropped"] or "no sample tick") + ")")
                _warn(f"warning: {path}: {row['reason']}")
            rows_index.append(row)
        writer.close({"num_bags": len(bags), "num_skipped": len(writer.skipped)})
    except BaseException:
        writer.h5.close()
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    summary = {"bags": len(bags), "converted": ok_bags, "skipped": len(writer.skipped), "samples": writer.n,
               "episodes": len(writer.episodes["bag"]), "drops": dict(total_drops), "labelled": labelled,
               "seconds": time.time() - started, "index": rows_index}
    if index_path:
        write_index(index_path, rows_index)
    if writer.n == 0:
        os.remove(tmp)
        if ok_bags:
            _warn(f"error: no usable sample in {len(bags)} bag(s); {out} not written")
        elif not single:
            _warn(f"error: no bag could be converted; {out} not written")
        return 1, summary
    os.replace(tmp, out)
    return 0, summary


def write_index(path, rows):
    fields = ["bag", "path", "status", "reason", "samples", "episodes", "cmd_alignment", "cmd_check", "dropped",
              "future_unavailable", "expert_fraction", "seconds"]
    os.makedirs(os.path.dirname(os.path.abspath(path)) or ".", exist_ok=True)
    if path.endswith(".json"):
        with open(path, "w") as f:
            json.dump(rows, f, indent=1)
            f.write("\n")
    else:
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            for r in rows:
                w.writerow({k: r.get(k, "") for k in fields})


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/build_dataset",
                                description="Converts bags into one HDF5 dataset of network inputs and labels.")
    p.add_argument("--bags", nargs="+", required=True, metavar="DIR_OR_BAG",
                   help="bag files and folders (searched recursively for *.bag)")
    p.add_argument("--out", required=True, help="output HDF5 file (written atomically)")
    p.add_argument("--index", default=None, help="also write a per-bag index (.csv, or .json)")
    p.add_argument("--topic", action="append", default=[], metavar="KEY=TOPIC",
                   help="topic name for one input, e.g. scan=/front/scan (keys: " + ", ".join(TOPICS) + ")")
    p.add_argument("--cmd-align", choices=["auto", "fifo", "after"], default="auto",
                   help="how cmd_vel is matched to ticks (default auto: fifo for lockstep bags)")
    p.add_argument("--spec", default=None, help="FeatureSpec JSON file overriding the defaults")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--outcomes", default=None,
                   help="keep only episodes with these outcomes, comma-separated (e.g. reached: successful "
                        "demonstrations only; not for DAgger bags, whose failed episodes are the most "
                        "valuable); default: all")
    p.add_argument("--debug", action="store_true", help="let conversion errors raise (traceback)")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    topics = {k: v[0] for k, v in TOPICS.items()}
    for item in args.topic:
        key, sep, name = item.partition("=")
        if not sep or key not in TOPICS or not name:
            print(f"build_dataset: error: --topic {item}: expected KEY=TOPIC with KEY one of {', '.join(TOPICS)}",
                  file=sys.stderr)
            return 2
        topics[key] = name if name.startswith("/") else "/" + name
    spec = F.DEFAULT_SPEC
    if args.spec:
        try:
            with open(args.spec) as f:
                spec = F.FeatureSpec.from_json(f.read())
        except (OSError, ValueError) as e:
            print(f"build_dataset: error: --spec {args.spec}: {e}", file=sys.stderr)
            return 2
    bags, missing = find_bags(args.bags)
    for m in missing:
        print(f"build_dataset: warning: {m}: no such file or folder", file=sys.stderr)
    if not bags:
        print(f"build_dataset: error: no bag found in {' '.join(args.bags)}", file=sys.stderr)
        return 1
    outcomes = {o.strip() for o in args.outcomes.split(",") if o.strip()} if args.outcomes else None
    status, s = convert(bags, args.out, spec, topics, args.index, args.cmd_align, args.debug,
                        progress=True if args.no_progress else None, outcomes=outcomes)
    if len(bags) == 1 and s["skipped"]:
        return status  # the error line said it all
    drops = ", ".join(f"{k} {v}" for k, v in sorted(s["drops"].items(), key=lambda kv: (kv[0] not in DROP_REASONS, kv[0]))
                      if v)
    print(f"build_dataset: {s['bags']} bag(s): {s['converted']} converted, {s['skipped']} skipped; "
          f"{s['samples']} samples in {s['episodes']} episode(s) in {s['seconds']:.1f} s")
    if drops:
        print(f"build_dataset: ticks dropped: {drops}")
    lab = s["labelled"]
    if lab["bags"]:
        print(f"build_dataset: {lab['bags']} bag(s) with {topics['label']}: the expert drove "
              f"{100.0 * lab['expert'] / lab['labels']:.1f} % of their {lab['labels']} ticks; kept with future_ok 0: "
              f"future unavailable {lab['future_unavailable']}")
    if status == 0:
        print(f"build_dataset: wrote {args.out} ({os.path.getsize(args.out) / 1e6:.1f} MB, features "
              f"{spec.fingerprint()}, schema {SCHEMA_VERSION})" + (f"; index {args.index}" if args.index else ""))
    return status


if __name__ == "__main__":
    sys.exit(main())
