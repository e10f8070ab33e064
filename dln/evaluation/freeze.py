"""Why the proposed policy stops among obstacles: for every episode of a method that did not
reach its goal, the stall of its last 30 s and what its two stages did during it.

    python3 -m dln.evaluation.freeze RESULTS_DIR [--method proposed] [--out FILE.md]

RESULTS_DIR is a `scripts/evaluate` output (episodes.csv, bags/). For each failed episode of
the method, its bag (/sim/state, /cmd_vel, /local_plan, /scan, /global_plan) gives, per
simulator tick, the commanded v and w, the length of the local plan L (from the robot through
its 5 poses, the sum of the segment lengths), the nearest obstacle (the lidar's minimum valid
range), the nearest person (centre to centre, /sim/state) and whether G's first points are
free. The **stall** is the ticks of the last LAST_S seconds whose commanded |v| < STOP_V; over
them the medians are taken, and the cause is named by the first rule that holds:

- ``no stall``: the stall is shorter than STALL_SHARE of the last LAST_S s (the robot drove);
- ``turning in place``: the median commanded |w| is TURN_W or more (it turns, not frozen);
- ``short L``: the median L is under SHORT_L (the local planner stops);
- ``controller stops on a long L``: the median L is LONG_L or more, yet |v| < STOP_V (the
  velocity controller stops);
- ``other (L 0.5-1.0 m)``: an L between the two (``other (no L)``: no L during the stall).

G's first points are free at a tick when every point of the latest /global_plan between
G_FROM and G_TO along it, counted from its point nearest the robot, lies farther than half
the robot's width from every lidar return (the returns put in the map with the true pose).
L's first step is the distance from the robot to L's first pose (where L puts it 1 s on).
L off G is the angle between the bearings from the robot to L's last pose and to the last of
G's first points (0: L heads where G goes). An episode without a bag is ``no bag``. The study
reads only episodes.csv and the bags; it changes nothing.
"""
import argparse
import csv
import math
import os
import sys

import numpy as np

LAST_S = 30.0        # s: the end of the episode studied
STOP_V = 0.05        # m/s: a commanded |v| under this is a stop
STALL_SHARE = 0.5    # share of LAST_S the stops must cover to be a stall
TURN_W = 0.3         # rad/s: a median commanded |w| this large while stopped is turning in place
SHORT_L = 0.5        # m: a median L under this is a short L
LONG_L = 1.0         # m: a median L this long is a long L
G_FROM, G_TO = 0.3, 1.5   # m along G from its point nearest the robot: G's first points
TOPICS = ["/sim/state", "/cmd_vel", "/local_plan", "/scan", "/global_plan"]
CAUSES = ["short L", "controller stops on a long L", "turning in place", "other (L 0.5-1.0 m)", "other (no L)",
          "no stall", "no bag"]


class FreezeError(Exception):
    """Bad input: a results folder without episodes.csv, a bag without /local_plan."""


def _key(t):
    """A stamp as a dictionary key (ms)."""
    return int(round(t * 1000.0))


def _yaw(q):
    """The yaw of a geometry_msgs/Quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def plan_length(robot_xy, poses):
    """The length of a local plan from the robot: robot to its first pose, then pose to pose."""
    pts = np.vstack([np.asarray(robot_xy, float).reshape(1, 2), np.asarray(poses, float).reshape(-1, 2)])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def scan_points(msg, pose, laser_x):
    """The lidar's valid returns of a LaserScan in the map, [N, 2], the robot at pose (x, y, yaw)."""
    r = np.asarray(msg.ranges, dtype=np.float64)
    a = msg.angle_min + msg.angle_increment * np.arange(len(r))
    ok = np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max)
    x, y, yaw = pose
    lx, ly = x + laser_x * math.cos(yaw), y + laser_x * math.sin(yaw)
    return np.stack([lx + r[ok] * np.cos(yaw + a[ok]), ly + r[ok] * np.sin(yaw + a[ok])], axis=1)


def g_ahead(plan, robot_xy, start=G_FROM, end=G_TO):
    """The points of G between start and end m along it from its point nearest the robot."""
    plan = np.asarray(plan, float).reshape(-1, 2)
    if len(plan) == 0:
        return plan
    k = int(np.argmin(np.hypot(plan[:, 0] - robot_xy[0], plan[:, 1] - robot_xy[1])))
    rest = plan[k:]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(rest, axis=0).T))])
    return rest[(along >= start) & (along <= end)]


def bearing_off(robot_xy, l_end, g_points):
    """The angle (deg, 0-180) between the bearings from the robot to L's last pose and to the
    last of G's first points; NaN when either is missing or on the robot."""
    if len(g_points) == 0:
        return float("nan")
    dl = np.asarray(l_end, float) - robot_xy
    dg = np.asarray(g_points[-1], float) - robot_xy
    if np.hypot(*dl) < 1e-6 or np.hypot(*dg) < 1e-6:
        return float("nan")
    return abs(math.degrees(math.remainder(math.atan2(dl[1], dl[0]) - math.atan2(dg[1], dg[0]), 2.0 * math.pi)))


def g_free(points, returns, clearance):
    """Whether every point is farther than clearance from every lidar return (None: no point)."""
    if len(points) == 0:
        return None
    if len(returns) == 0:
        return True
    d = np.hypot(points[:, None, 0] - returns[None, :, 0], points[:, None, 1] - returns[None, :, 1])
    return bool(d.min() > clearance)


class Episode:
    """The ticks of one episode bag (its /sim/state stamps) and, per tick, the commanded v and w,
    L's length, the nearest obstacle and person, and whether G's first points are free; fed
    (topic, msg, bag time) in bag order, as rosbag's read_messages gives them."""

    def __init__(self, laser_x=0.25, half_width=0.28):
        self.laser_x, self.half_width = laser_x, half_width
        self.states, self.scans, self.plans = [], {}, {}
        self.cmds, self.globals = [], []

    def add(self, topic, msg, t):
        """One message; t is its bag time (the stamp of /cmd_vel, which has no header)."""
        if topic == "/sim/state":
            p = msg.robot_pose.position
            people = [(h.pose.position.x, h.pose.position.y) for h in msg.persons]
            self.states.append((msg.header.stamp.to_sec(), p.x, p.y, _yaw(msg.robot_pose.orientation), people))
        elif topic == "/cmd_vel":
            self.cmds.append((_t(t), msg.linear.x, msg.angular.z))
        elif topic == "/scan":
            self.scans[_key(msg.header.stamp.to_sec())] = msg
        elif topic == "/local_plan" and msg.poses:
            self.plans[_key(msg.header.stamp.to_sec())] = [(q.pose.position.x, q.pose.position.y) for q in msg.poses]
        elif topic == "/global_plan" and msg.poses:
            points = [(q.pose.position.x, q.pose.position.y) for q in msg.poses]
            self.globals.append((msg.header.stamp.to_sec(), points))

    def finish(self):
        """The per-tick arrays: t, v, w, plan_m, first_m, obstacle_m, person_m, g_free, l_off_g
        (NaN: unknown)."""
        n = len(self.states)
        self.t = np.asarray([s[0] for s in self.states], float)
        self.v, self.w = self._commands()
        self.plan_m, self.obstacle_m = np.full(n, np.nan), np.full(n, np.nan)
        self.person_m, self.g_free = np.full(n, np.nan), np.full(n, np.nan)
        self.l_off_g, self.first_m = np.full(n, np.nan), np.full(n, np.nan)
        self.has_plan = bool(self.plans)
        for i, (t, x, y, yaw, people) in enumerate(self.states):
            self._tick(i, t, (x, y, yaw), people)
        return self

    def _commands(self):
        """The commanded (v, w) in force at each tick: the last /cmd_vel up to half a tick after
        it (a lockstep command answers its tick a moment later); 0 before the first."""
        v, w = np.zeros(len(self.t)), np.zeros(len(self.t))
        if self.cmds:
            ct = np.asarray([c[0] for c in self.cmds])
            k = np.searchsorted(ct, self.t + 0.05, side="right") - 1
            ok = k >= 0
            v[ok] = np.asarray([c[1] for c in self.cmds])[k[ok]]
            w[ok] = np.asarray([c[2] for c in self.cmds])[k[ok]]
        return v, w

    def _tick(self, i, t, pose, people):
        """Fill tick i's L length and first step, nearest obstacle and person, G's first points
        free and L's bearing off G's."""
        from dln.evaluation.referee import min_valid_range
        plan, scan, g = self.plans.get(_key(t)), self.scans.get(_key(t)), self._global_at(t)
        if plan is not None:
            self.plan_m[i] = plan_length(pose[:2], plan)
            self.first_m[i] = math.hypot(plan[0][0] - pose[0], plan[0][1] - pose[1])
            if g is not None:
                self.l_off_g[i] = bearing_off(pose[:2], plan[-1], g_ahead(g, pose[:2]))
        if people:
            self.person_m[i] = min(math.hypot(px - pose[0], py - pose[1]) for px, py in people)
        if scan is None:
            return
        self.obstacle_m[i] = min_valid_range(scan)
        if g is not None:
            free = g_free(g_ahead(g, pose[:2]), scan_points(scan, pose, self.laser_x), self.half_width)
            self.g_free[i] = np.nan if free is None else float(free)

    def _global_at(self, t):
        """The latest /global_plan stamped at or before t."""
        best = None
        for stamp, pts in self.globals:
            if stamp <= t + 1e-6:
                best = pts
        return best


def _t(t):
    """Seconds of a rospy.Time, or a number."""
    return t.to_sec() if hasattr(t, "to_sec") else float(t)


def _median(x):
    """The median of the finite values (NaN when none)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def stall(ep, last=LAST_S):
    """The mask of the stall's ticks: those of the last `last` s with commanded |v| < STOP_V."""
    if len(ep.t) == 0:
        return np.zeros(0, bool)
    return (ep.t > ep.t[-1] - last + 1e-6) & (np.abs(ep.v) < STOP_V)


def cause(stall_s, w_abs, plan_m):
    """The cause of a stall (the module's rules) from its length in s, its median commanded |w|
    and its median L length."""
    if not stall_s >= STALL_SHARE * LAST_S:
        return "no stall"
    if w_abs >= TURN_W:
        return "turning in place"
    if plan_m < SHORT_L:
        return "short L"
    if plan_m >= LONG_L:
        return "controller stops on a long L"
    return "other (L %.1f-%.1f m)" % (SHORT_L, LONG_L) if np.isfinite(plan_m) else "other (no L)"


def summarise(ep):
    """The stall of an Episode: a dict of stall_s, plan_m, first_m, obstacle_m, person_m, g_free
    (share of the stall's ticks, NaN when unknown), w_abs, l_off_g (medians over the stall) and
    cause."""
    mask = stall(ep)
    dt = 0.1 if len(ep.t) < 2 else float(np.median(np.diff(ep.t)))
    gf = ep.g_free[mask] if len(mask) else np.zeros(0)
    gf = gf[np.isfinite(gf)]
    out = {"stall_s": float(mask.sum() * dt), "plan_m": _median(ep.plan_m[mask]),
           "first_m": _median(ep.first_m[mask]),
           "obstacle_m": _median(ep.obstacle_m[mask]), "person_m": _median(ep.person_m[mask]),
           "g_free": float(gf.mean()) if gf.size else float("nan"), "w_abs": _median(np.abs(ep.w[mask])),
           "l_off_g": _median(ep.l_off_g[mask])}
    out["cause"] = cause(out["stall_s"], out["w_abs"] if np.isfinite(out["w_abs"]) else 0.0, out["plan_m"])
    return out


def classify(messages, laser_x=0.25, half_width=0.28):
    """summarise() of an episode given as (topic, msg, t) triples; FreezeError without /local_plan."""
    ep = Episode(laser_x, half_width)
    for topic, msg, t in messages:
        ep.add(topic, msg, t)
    ep.finish()
    if not ep.has_plan:
        raise FreezeError("no /local_plan messages (only the proposed policy publishes its local plan L)")
    return summarise(ep)


def read_bag(path):
    """summarise() of an episode bag; FreezeError names the bag when it cannot be read or has no L."""
    import rosbag
    from dln import robot
    if not os.path.exists(path):
        raise FreezeError("%s: no such bag" % path)
    try:
        r = robot.load()
        with rosbag.Bag(path) as bag:
            return classify(bag.read_messages(topics=TOPICS), r.laser_x, 0.5 * r.footprint_width)
    except FreezeError as e:
        raise FreezeError("%s: %s" % (path, e)) from None
    except Exception as e:  # noqa: BLE001 - an unreadable bag: one line
        raise FreezeError("%s: %s" % (path, (str(e).splitlines() or [type(e).__name__])[0])) from None


def failed_rows(results_dir, method):
    """The episodes.csv rows of the method that did not reach their goal."""
    path = os.path.join(results_dir, "episodes.csv")
    if not os.path.isfile(path):
        raise FreezeError("%s: no episodes.csv (not a scripts/evaluate output)" % results_dir)
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("method") == method]
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise FreezeError("%s: %s" % (path, e)) from None
    if not rows:
        raise FreezeError("%s: no episodes of method %r" % (path, method))
    return [r for r in rows if r.get("reached") != "True"], len(rows)


def _bag_path(results_dir, row):
    """The row's bag: its recorded path, else bags/<name>_<method>.bag of the results folder."""
    bag = row.get("bag") or ""
    if bag and os.path.exists(bag):
        return bag
    return os.path.join(results_dir, "bags", "%s_%s.bag" % (row.get("name", ""), row.get("method", "")))


def study(results_dir, method="proposed"):
    """(rows, episodes): one dict per failed episode (its csv row and its summarise()), and how
    many episodes the method ran."""
    failed, total = failed_rows(results_dir, method)
    rows = []
    for row in failed:
        if not os.path.exists(_bag_path(results_dir, row)):
            rows.append({**row, "stall_s": float("nan"), "cause": "no bag"})
            continue
        rows.append({**row, **read_bag(_bag_path(results_dir, row))})
    return rows, total


def _f(x, fmt="%.2f"):
    """A number for the table; '-' when unknown."""
    return "-" if x is None or not np.isfinite(x) else fmt % x


def cause_table(rows):
    """The markdown table of failed episodes per cause."""
    counts = {}
    for r in rows:
        counts[r["cause"]] = counts.get(r["cause"], 0) + 1
    order = [c for c in CAUSES if c in counts] + sorted(c for c in counts if c not in CAUSES)
    lines = ["| cause | failed episodes |", "|---|---|"]
    lines += ["| %s | %d |" % (c, counts[c]) for c in order]
    return lines


def episode_table(rows):
    """The markdown table, one row per failed episode."""
    lines = ["| scenario | outcome | stall (s of the last 30) | median L (m) | L's first step (m) | "
             "nearest obstacle (m) | nearest person (m) | G's first points free | L off G (deg) | "
             "median \\|w\\| (rad/s) | cause |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r.get("name", ""), r.get("outcome") or r.get("error", ""), _f(r["stall_s"], "%.1f"),
            _f(r.get("plan_m")), _f(r.get("first_m")), _f(r.get("obstacle_m")), _f(r.get("person_m")),
            _f(100.0 * r["g_free"] if "g_free" in r else None, "%.0f %%"), _f(r.get("l_off_g"), "%.0f"),
            _f(r.get("w_abs")), r["cause"]))
    return lines


def to_markdown(rows, method, total):
    """The study's report: the counts per cause, then one row per failed episode."""
    head = ["%s: %d of %d episodes did not reach their goal; the stall of each one's last %.0f s "
            "(commanded |v| < %.2f m/s), medians over it." % (method, len(rows), total, LAST_S, STOP_V), ""]
    return "\n".join(head + cause_table(rows) + [""] + episode_table(rows)) + "\n"


def main(argv=None):
    """The command line (the module's docstring)."""
    ap = argparse.ArgumentParser(prog="python3 -m dln.evaluation.freeze", description=__doc__.split("\n")[0])
    ap.add_argument("results_dir")
    ap.add_argument("--method", default="proposed", help="the method of episodes.csv to study (default proposed)")
    ap.add_argument("--out", default="", help="write the markdown here (default: print it)")
    args = ap.parse_args(argv)
    try:
        rows, total = study(args.results_dir, args.method)
    except FreezeError as e:
        sys.exit("freeze: error: %s" % e)
    text = to_markdown(rows, args.method, total)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
        print("freeze: %d failed episodes of %s: %s" % (len(rows), args.method, args.out))
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
