"""The one module that turns raw inputs into network inputs (and labels).

Both the dataset builder (``dln.learning.dataset``) and the deep navigation node import it, so
training and deployment compute every input the same way. numpy only; nothing from ROS is
imported here (messages are read duck-typed), so it stays testable without a ROS install.

Inputs of the paper (Pokle et al. 2019, section III) and the choices made for them, all
held in :class:`FeatureSpec` (defaults in brackets):

R, lidar [1080 beams over 270 deg, clipped at 10 m]
    The simulated lidar and Pfeiffer et al.'s lidar ResNet (docs/architecture.md) both use 1080
    beams over 270 deg; beam i is at ``-fov/2 + i * fov/(beams-1)`` in the laser frame
    (the simulator's geometry). Ranges are clipped to [0, 10 m] as in Pfeiffer's model.
    REP 117: +inf (no return) and NaN (dropout / unknown) become the clip value (free up
    to the clip distance), -inf (too close) and anything below the sensor's range_min
    become 0, anything above its range_max is a no-return (clip). A scan of another
    geometry (e.g. the real Hokuyo bag: 512 beams over 180 deg, 5.6 m) is resampled by
    angle: each model beam takes the minimum of the (cleaned) real beams in its angular
    bin (the nearest real beam when the bin is empty); model beams outside the sensor's
    field of view get the clip value and are counted, so a caller can warn once.
    The result is never NaN or inf.

G, the down-sampled global plan [10 waypoints, 0.5 m apart]
    Paper III-A. In the robot frame (base_link: x ahead, y left). :func:`sample_plan` is
    an exact port of the C++ ``planning::samplePlan`` (closest point searched 2 m back to
    8 m ahead of the previous one, each next one >= 0.5 m further along the path, padded
    with the goal) for bags that hold only the full ``global_plan``.

Sub-goal of the Goal Controller baseline [2 m ahead on the path, distance clipped at 10 m]
    (angle, min(distance, 10), relative yaw) in the robot frame (docs/architecture.md). The relative
    yaw is ``wrap(yaw of the sub-goal pose - robot yaw)``. The global planner publishes the
    sub-goal pose facing away from the robot (its yaw is the bearing robot -> sub-goal in
    the map frame) and :func:`subgoal_pose_from_path` does the same, so with today's
    planner the relative yaw equals the angle. It is kept as its own input so a planner
    that orients the sub-goal along the path changes the data, not the network.

O, odometry
    (v, w) of the odometry message (m/s, rad/s), as the paper. Non-finite values -> 0.

H, people history [P = 10 people within 10 m, nearest first; k = 5 steps 0.4 s apart]
    Paper III-B, H' in R^{P x 2k}. Row = one person, columns (x_t, y_t, x_{t-0.4},
    y_{t-0.4}, ..., x_{t-1.6}, y_{t-1.6}) in the robot frame at t, each from the latest
    sample at or before that time. 0.4 s is the UCY/ETH annotation step (the real crowd
    data in test/data), so real trajectories can be fed at their own rate; 5 steps span
    1.6 s. A person seen for less than 1.6 s is padded with the oldest known position; a
    person not in the latest tracker message is dropped; rows beyond the real people
    are zeros and a mask (1 = real person) says which rows are people; if the latest
    message is older than 0.5 s there is nobody. People are kept in the odom frame
    (continuous; map->odom jumps when a real robot relocalises) and expressed in the robot
    frame at t with the odometry pose at t. A track not seen for 2 s is forgotten; an id
    that comes back after that, or moves more than 4 m/s x gap + 0.5 m between two
    sightings, starts a new track (a tracker reusing an id for someone else).

L, the local plan / labels [5 poses at 1 s steps]
    Paper III-B: (x, y, cos t, sin t) at t+1 ... t+5 s in the robot frame at t, from the
    expert's own odometry poses (linear interpolation between ticks; in lockstep
    simulation the ticks fall exactly on the times). An episode that ends earlier gives no
    label unless padding is asked for (the dataset pads when the episode ended at the
    goal: the expert stops there).

Sampling rate of the dataset [2 Hz]
    Every 5th tick of the 10 Hz simulation, on an anchored grid over the scan stamps:
    samples 0.1 s apart are nearly identical (the robot moves <= 6 cm), so 2 Hz keeps the
    dataset five times smaller at little loss; a 5 s label horizon still spans 10 samples.
"""
import bisect
import dataclasses
import functools
import hashlib
import json
import math
import operator
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np

__all__ = [
    "FeatureSpec", "DEFAULT_SPEC", "lidar_input", "lidar_input_from_msg", "plan_input", "subgoal_input",
    "odom_input", "sample_plan", "path_arc_lengths", "closest_path_index", "sub_goal", "subgoal_pose_from_path",
    "PeopleHistory", "future_pose_labels", "interpolate_pose", "wrap_angle", "yaw_from_quaternion", "to_robot_frame",
    "compose", "invert",
]


@dataclasses.dataclass(frozen=True)
class FeatureSpec:
    """Everything that fixes the network inputs. Stored with datasets and model cards."""

    # R: lidar
    beams: int = 1080                 # model input beams (Pfeiffer et al. 2017; the sim lidar)
    fov_deg: float = 270.0            # beams span [-fov/2, +fov/2], first and last beam on the ends
    lidar_clip: float = 10.0          # m: ranges clipped to [0, lidar_clip]; no return -> lidar_clip
    # H: people history
    history_steps: int = 5            # k positions per person: t, t-dt, ..., t-(k-1)dt
    history_dt: float = 0.4           # s between them (UCY/ETH annotation step)
    max_people: int = 10              # P rows, nearest first
    people_radius: float = 10.0       # m: people farther from the robot are left out
    people_forget: float = 2.0        # s: a track not seen for longer is forgotten
    people_max_age: float = 0.5       # s: the latest tracker message older than this -> no people
    people_jump_speed: float = 4.0    # m/s: an id that moves faster between sightings is a new person
    # G: down-sampled global plan (C++ planning::SampledPlanConfig)
    plan_points: int = 10
    plan_spacing: float = 0.5         # m along the path
    plan_search_back: float = 2.0     # m: closest-point window behind the previous closest point...
    plan_search_ahead: float = 8.0    # m: ...and ahead of it
    # Goal Controller sub-goal
    subgoal_lookahead: float = 2.0    # m along the path
    subgoal_clip: float = 10.0        # m: distance input clipped
    # L: local plan labels
    future_steps: int = 5
    future_dt: float = 1.0            # s
    # dataset
    sample_rate: float = 2.0          # Hz (every 5th tick of the 10 Hz simulation)

    # -- derived geometry -------------------------------------------------------------
    @property
    def fov(self) -> float:
        return math.radians(self.fov_deg)

    @property
    def angle_min(self) -> float:
        return -0.5 * self.fov

    @property
    def angle_increment(self) -> float:
        return self.fov / (self.beams - 1)

    @property
    def people_dim(self) -> int:
        return 2 * self.history_steps

    @property
    def history_span(self) -> float:
        return (self.history_steps - 1) * self.history_dt

    def beam_angles(self) -> np.ndarray:
        return self.angle_min + np.arange(self.beams) * self.angle_increment

    # -- (de)serialisation --------------------------------------------------------------
    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "FeatureSpec":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"FeatureSpec: unknown field(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in d:
                kwargs[f.name] = type(f.default)(d[f.name])
        return cls(**kwargs)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "FeatureSpec":
        return cls.from_dict(json.loads(text))

    def fingerprint(self) -> str:
        """16 hex digits of SHA-256 over the canonical JSON (floats written with repr)."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]


DEFAULT_SPEC = FeatureSpec()


# --------------------------------------------------------------------------------------
# small 2D geometry helpers (pose = (x, y, yaw))

def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi): a float for a scalar, an array for an array."""
    if np.ndim(a):
        return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi
    return (float(a) + math.pi) % (2.0 * math.pi) - math.pi


def yaw_from_quaternion(q) -> float:
    """Yaw of a quaternion with attributes x, y, z, w (a geometry_msgs/Quaternion) or a tuple (x, y, z, w)."""
    if hasattr(q, "w"):
        x, y, z, w = q.x, q.y, q.z, q.w
    else:
        x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def compose(a, b):
    """a o b for 2D poses: b expressed in a's parent frame."""
    ax, ay, ath = a
    bx, by, bth = b
    c, s = math.cos(ath), math.sin(ath)
    return (ax + c * bx - s * by, ay + s * bx + c * by, ath + bth)


def invert(a):
    x, y, th = a
    c, s = math.cos(th), math.sin(th)
    return (-c * x - s * y, s * x - c * y, -th)


def to_robot_frame(points_xy, robot_pose) -> np.ndarray:
    """Points [N, 2] in the robot's parent frame -> robot frame (float64)."""
    p = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    x, y, yaw = robot_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


# --------------------------------------------------------------------------------------
# R: lidar

@functools.lru_cache(maxsize=32)
def _resample_plan(n: int, angle_min: float, angle_increment: float, beams: int, fov_deg: float):
    """Index arrays mapping a scan geometry onto the model's beams (cached per geometry).

    Returns (order, starts, bins, nearest, outside): the real beams sorted by model bin
    (``order``), where each nonempty bin's run starts (``starts``) and which bin it is
    (``bins``); for every model beam the nearest real beam (``nearest``) and whether it is
    outside the sensor's field of view (``outside``, bool[beams]).
    """
    spec = FeatureSpec(beams=beams, fov_deg=fov_deg)
    model = spec.beam_angles()
    inc_m = spec.angle_increment
    real = wrap_angle(angle_min + np.arange(n) * angle_increment)
    k = np.rint((real - model[0]) / inc_m).astype(np.int64)
    inside = (k >= 0) & (k < beams)
    idx = np.nonzero(inside)[0]
    order = idx[np.argsort(k[idx], kind="stable")]
    ks = k[order]
    if len(ks):
        starts = np.concatenate([[0], np.nonzero(np.diff(ks))[0] + 1])
        bins = ks[starts]
    else:
        starts = np.zeros(0, np.int64)
        bins = np.zeros(0, np.int64)
    # nearest real beam of each model beam (angular distance, with wrap for 360 deg sensors)
    srt = np.argsort(real, kind="stable")
    rs = real[srt]
    pos = np.searchsorted(rs, model)
    cand = np.stack([(pos - 1) % n, pos % n, np.zeros_like(pos), np.full_like(pos, n - 1)], axis=1)
    dist = np.abs(wrap_angle(rs[cand] - model[:, None]))
    pick = np.argmin(dist, axis=1)
    nearest = srt[cand[np.arange(beams), pick]]
    nearest_dist = dist[np.arange(beams), pick]
    covered = np.zeros(beams, dtype=bool)
    covered[bins] = True
    covered |= nearest_dist <= 0.5 * abs(angle_increment) + 1e-6
    for a in (order, starts, bins, nearest, covered):
        a.setflags(write=False)
    return order, starts, bins, nearest, ~covered


def _clean_ranges(ranges, range_min, range_max, clip) -> np.ndarray:
    r = np.array(ranges, dtype=np.float32, copy=True).reshape(-1)
    lo = range_min if range_min is not None and math.isfinite(range_min) else None
    hi = range_max if range_max is not None and math.isfinite(range_max) and range_max > 0 else None
    if r.size:
        # the common case (a healthy scan: every value finite and inside the sensor's
        # limits) needs only the clip; np.min/max propagate NaN, so any NaN takes the full path
        r_min, r_max = float(r.min()), float(r.max())
        if math.isfinite(r_min) and math.isfinite(r_max) and (lo is None or r_min >= lo) \
                and (hi is None or r_max <= hi):
            return np.clip(r, np.float32(0.0), np.float32(clip), out=r)
    nan = np.isnan(r)
    neg_inf = np.isneginf(r)
    out = np.where(nan | np.isposinf(r), np.float32(clip), r)
    out = np.where(neg_inf, np.float32(0.0), out)
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(r)
        if lo is not None:
            out = np.where(finite & (r < lo), np.float32(0.0), out)
        if hi is not None:
            out = np.where(finite & (r > hi), np.float32(clip), out)
    return np.clip(out, 0.0, clip).astype(np.float32)


def lidar_input(ranges, angle_min, angle_increment, range_min=0.0, range_max=float("inf"),
                spec: FeatureSpec = None, return_outside: bool = False):
    """float32[spec.beams] model lidar input, clipped to [0, spec.lidar_clip], never NaN/inf.

    With ``return_outside=True`` returns ``(ranges, n_outside)``: n_outside is the number of
    model beams outside the sensor's field of view (filled with the clip value); 0 when the
    scan has the model's geometry.
    """
    spec = spec or DEFAULT_SPEC
    clip = float(spec.lidar_clip)
    vals = _clean_ranges(ranges, range_min, range_max, clip)
    n = vals.size
    if n == 0:
        out = np.full(spec.beams, clip, dtype=np.float32)
        return (out, spec.beams) if return_outside else out
    same = (n == spec.beams and abs(float(angle_min) - spec.angle_min) <= 1e-5
            and abs(float(angle_increment) - spec.angle_increment) <= 1e-7)
    if same:
        return (vals, 0) if return_outside else vals
    order, starts, bins, nearest, outside = _resample_plan(n, float(angle_min), float(angle_increment),
                                                           spec.beams, float(spec.fov_deg))
    out = vals[nearest].copy()
    if len(order):
        out[bins] = np.minimum.reduceat(vals[order], starts)
    out[outside] = clip
    n_out = int(np.count_nonzero(outside))
    return (out, n_out) if return_outside else out


def lidar_input_from_msg(scan, spec: FeatureSpec = None, return_outside: bool = False):
    """:func:`lidar_input` of a sensor_msgs/LaserScan (or anything with the same fields)."""
    return lidar_input(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max,
                       spec=spec, return_outside=return_outside)


# --------------------------------------------------------------------------------------
# G, sub-goal, O

def plan_input(plan_xy_map, robot_pose_map, spec: FeatureSpec = None) -> np.ndarray:
    """G [N, 2] (plan frame, normally map) -> float32[N, 2] in the robot frame.

    ``robot_pose_map`` is (x, y, yaw) of base_link in the plan's frame. With a spec, N
    must equal spec.plan_points.
    """
    p = np.asarray(plan_xy_map, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"plan_input: expected [N, 2] waypoints, got shape {p.shape}")
    if spec is not None and p.shape[0] != spec.plan_points:
        raise ValueError(f"plan_input: expected {spec.plan_points} waypoints, got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ValueError("plan_input: non-finite waypoint")
    return to_robot_frame(p, robot_pose_map).astype(np.float32)


def subgoal_input(subgoal_xy_map, robot_pose_map, subgoal_yaw: Optional[float] = None,
                  spec: FeatureSpec = None) -> np.ndarray:
    """float32[3]: (angle, min(distance, clip), relative yaw) of the sub-goal in the robot frame.

    angle = atan2(y, x) of the sub-goal in the robot frame; relative yaw =
    wrap(subgoal_yaw - robot yaw), where ``subgoal_yaw`` is the yaw of the sub-goal pose in
    the map frame; None means the global planner's convention (the bearing robot ->
    sub-goal), which makes relative yaw equal to the angle.
    """
    spec = spec or DEFAULT_SPEC
    sx, sy = float(subgoal_xy_map[0]), float(subgoal_xy_map[1])
    rx, ry, ryaw = robot_pose_map
    if subgoal_yaw is None:
        subgoal_yaw = math.atan2(sy - ry, sx - rx) if (sx, sy) != (rx, ry) else ryaw
    local = to_robot_frame([[sx, sy]], robot_pose_map)[0]
    dist = math.hypot(local[0], local[1])
    angle = math.atan2(local[1], local[0]) if dist > 0.0 else 0.0
    out = np.array([angle, min(dist, spec.subgoal_clip), wrap_angle(subgoal_yaw - ryaw)], dtype=np.float32)
    if not np.all(np.isfinite(out)):
        raise ValueError("subgoal_input: non-finite input")
    return out


def odom_input(v, w) -> np.ndarray:
    """float32[2] (v, w); non-finite values become 0."""
    out = np.array([v, w], dtype=np.float64)
    out[~np.isfinite(out)] = 0.0
    return out.astype(np.float32)


# --------------------------------------------------------------------------------------
# Port of src/planning/global_path.cpp (closestPathIndex, samplePlan, subGoal). Keep the
# arithmetic the same (sequential arc lengths with the C library's hypot), so G computed
# here equals the global planner's bit for bit.

def path_arc_lengths(path_xy) -> np.ndarray:
    """Cumulative length along the path at each point (the C++ arcLengths)."""
    return _arc_lengths(np.asarray(path_xy, dtype=np.float64).reshape(-1, 2))


def _arc_lengths(path: np.ndarray) -> np.ndarray:
    d = np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1]))
    s = np.zeros(len(path))
    if len(d):
        s[1:] = np.add.accumulate(d)  # sequential, like the C++ loop
    return s


def closest_path_index(path_xy, robot_xy, hint: Optional[int] = None,
                       search_back: float = 2.0, search_ahead: float = 8.0, _s: np.ndarray = None) -> int:
    """Index of the path point closest to the robot in [hint - search_back, hint + search_ahead]
    (metres along the path); hint None (or past the end) searches the whole path."""
    path = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0:
        return 0
    lo, hi = 0, len(path) - 1
    if hint is not None and 0 <= hint < len(path):
        s = _arc_lengths(path) if _s is None else _s
        while lo < hint and s[hint] - s[lo] > search_back:
            lo += 1
        hi = hint
        while hi + 1 < len(path) and s[hi + 1] - s[hint] <= search_ahead:
            hi += 1
    d = np.hypot(path[lo:hi + 1, 0] - robot_xy[0], path[lo:hi + 1, 1] - robot_xy[1])
    return lo + int(np.argmin(d))  # first minimum, like `d < best_d`


def sample_plan(path_xy, robot_xy, hint: Optional[int] = None, num: int = 10, spacing: float = 0.5,
                search_back: float = 2.0, search_ahead: float = 8.0,
                arc_lengths: Optional[np.ndarray] = None) -> Tuple[np.ndarray, int]:
    """G from the full path: ``(points float64[num, 2], closest_index)``.

    The closest path point to the robot (searched around ``hint``, the previous
    closest_index; None searches everything; the planner uses 0 right after a new plan),
    then each next path point at least ``spacing`` metres along the path from the previous
    one, then the goal repeated. An empty path gives ``(float64[0, 2], 0)``.
    ``arc_lengths`` (of this path, from :func:`path_arc_lengths`) only saves recomputing them.
    """
    path = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0:
        return np.zeros((0, 2)), 0
    s = _arc_lengths(path) if arc_lengths is None else arc_lengths
    closest = closest_path_index(path, robot_xy, hint, search_back, search_ahead, _s=s)
    picked = [closest]
    last = closest
    j = last + 1
    while j < len(path) and len(picked) < num:
        if s[j] - s[last] >= spacing:
            picked.append(j)
            last = j
        j += 1
    picked += [len(path) - 1] * (num - len(picked))
    return path[picked].copy(), closest


def sub_goal(path_xy, closest_index: int, lookahead: float = 2.0) -> np.ndarray:
    """The path point ``lookahead`` metres along the path ahead of ``closest_index``; the goal
    when less remains (C++ planning::subGoal)."""
    path = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0:
        return np.zeros(2)
    s = _arc_lengths(path)
    c = min(int(closest_index), len(path) - 1)
    ahead = np.nonzero(s[c:] - s[c] >= lookahead)[0]
    return path[c + ahead[0]].copy() if len(ahead) else path[-1].copy()


def subgoal_pose_from_path(path_xy, closest_index: int, robot_xy, lookahead: float = 2.0):
    """(x, y, yaw) of the sub-goal as global_planner_node publishes it: yaw = bearing robot -> sub-goal."""
    g = sub_goal(path_xy, closest_index, lookahead)
    return float(g[0]), float(g[1]), math.atan2(g[1] - robot_xy[1], g[0] - robot_xy[0])


# --------------------------------------------------------------------------------------
# H: people history

_SAMPLE_TIME = operator.itemgetter(0)  # a track sample is (t, x, y)


class PeopleHistory:
    """Recent positions of tracked people (odom frame) -> H' [P, 2k] in the robot frame.

    ``update(stamp, people)`` with people = iterable of (id, x, y) from one tracker message
    (call in stamp order; an older or equal stamp than the last one replaces nothing and is
    ignored, except the same stamp again, which replaces that message). ``features`` gives
    the people of the latest message at or before ``stamp``. Deterministic.
    """

    _EPS = 1e-4  # s: stamps are ns-exact; float seconds are not

    def __init__(self, spec: FeatureSpec = None):
        self.spec = spec or DEFAULT_SPEC
        self.reset()

    def reset(self):
        self._tracks = {}    # id -> list of (t, x, y), increasing t
        self._frames = []    # list of (t, tuple of ids), increasing t
        self.ignored = 0     # out-of-order messages ignored

    @property
    def last_stamp(self) -> Optional[float]:
        return self._frames[-1][0] if self._frames else None

    def update(self, stamp: float, people: Iterable[Sequence[float]]):
        stamp = float(stamp)
        people = [(int(p[0]), float(p[1]), float(p[2])) for p in people]
        people = [p for p in people if math.isfinite(p[1]) and math.isfinite(p[2])]
        if self._frames and stamp < self._frames[-1][0] - self._EPS:
            self.ignored += 1
            return
        if self._frames and abs(stamp - self._frames[-1][0]) <= self._EPS:
            # the same message again (or a second one at the same stamp): it replaces the first
            t_prev = self._frames.pop()[0]
            for tr in self._tracks.values():
                if tr and abs(tr[-1][0] - t_prev) <= self._EPS:
                    tr.pop()
            self._tracks = {k: v for k, v in self._tracks.items() if v}
        spec = self.spec
        ids = []
        for pid, x, y in people:
            if pid in ids:
                continue  # duplicate id in one message: keep the first
            tr = self._tracks.get(pid)
            if tr:
                t_last, x_last, y_last = tr[-1]
                gap = stamp - t_last
                if gap > spec.people_forget or math.hypot(x - x_last, y - y_last) > spec.people_jump_speed * gap + 0.5:
                    tr = None  # id reuse: a new person
            if not tr:
                tr = []
                self._tracks[pid] = tr
            tr.append((stamp, x, y))
            ids.append(pid)
        self._frames.append((stamp, tuple(ids)))
        self._prune(stamp)

    def _prune(self, now: float):
        spec = self.spec
        self._tracks = {k: v for k, v in self._tracks.items() if now - v[-1][0] <= spec.people_forget}
        keep_after = now - spec.history_span - spec.people_forget
        for tr in self._tracks.values():
            # keep one sample at or before the horizon (the "latest at or before" lookup needs it)
            i = 0
            while i + 1 < len(tr) and tr[i + 1][0] <= keep_after:
                i += 1
            if i:
                del tr[:i]
        while len(self._frames) > 1 and self._frames[1][0] <= keep_after:
            self._frames.pop(0)

    @staticmethod
    def _sample_at(track, t, end):
        """Latest sample at or before t among track[:end] (times increase); the oldest one
        when the track starts later."""
        i = bisect.bisect_right(track, t + PeopleHistory._EPS, 0, end, key=_SAMPLE_TIME)
        return track[i - 1] if i else track[0]

    def features(self, robot_pose_odom, stamp: float, spec: FeatureSpec = None):
        """(float32[P, 2k] people history in the robot frame, float32[P] mask)."""
        spec = spec or self.spec
        P, k = spec.max_people, spec.history_steps
        hist = np.zeros((P, 2 * k), dtype=np.float32)
        mask = np.zeros(P, dtype=np.float32)
        stamp = float(stamp)
        frame = None
        for f in self._frames:
            if f[0] <= stamp + self._EPS:
                frame = f
            else:
                break
        if frame is None or stamp - frame[0] > spec.people_max_age:
            return hist, mask
        t_frame = frame[0]
        rows = []
        rx, ry, ryaw = robot_pose_odom
        c, s = math.cos(ryaw), math.sin(ryaw)
        for pid in frame[1]:
            track = self._tracks.get(pid, [])
            end = bisect.bisect_right(track, t_frame + self._EPS, key=_SAMPLE_TIME)  # samples up to the frame
            if not end or abs(track[end - 1][0] - t_frame) > self._EPS:
                continue
            row = []
            for j in range(k):
                _, x, y = self._sample_at(track, stamp - j * spec.history_dt, end)
                dx, dy = x - rx, y - ry  # to_robot_frame's arithmetic, per point
                row += (c * dx + s * dy, -s * dx + c * dy)
            d = math.hypot(row[0], row[1])
            if d <= spec.people_radius:
                rows.append((d, pid, row))
        rows.sort(key=lambda r: (r[0], r[1]))
        for i, (_, _, row) in enumerate(rows[:P]):
            hist[i] = row
            mask[i] = 1.0
        return hist, mask


# --------------------------------------------------------------------------------------
# L: future pose labels

def interpolate_pose(ts, poses, t, max_gap=1.0):
    """Pose (x, y, yaw) at time t from increasing times ``ts`` and poses [(x, y, yaw)], by linear
    interpolation (yaw the short way round); None outside [ts[0], ts[-1]] or across a gap
    longer than ``max_gap`` seconds."""
    eps = 1e-4
    if t < ts[0] - eps or t > ts[-1] + eps:
        return None
    i = int(np.searchsorted(ts, t - eps))  # first index with ts >= t - eps
    i = min(max(i, 0), len(ts) - 1)
    if abs(ts[i] - t) <= eps:
        return poses[i]
    if i == 0:
        return poses[0]
    t0, t1 = ts[i - 1], ts[i]
    if t1 - t0 > max_gap:
        return None
    f = (t - t0) / (t1 - t0)
    p0, p1 = poses[i - 1], poses[i]
    return (p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]),
            p0[2] + f * wrap_angle(p1[2] - p0[2]))


def future_pose_labels(poses_odom, t0: float, spec: FeatureSpec = None, pad: bool = False,
                       max_gap: float = 1.0) -> Optional[np.ndarray]:
    """float32[steps, 4]: (x, y, cos, sin) of the poses at t0 + dt ... t0 + steps*dt in the robot
    frame at t0.

    ``poses_odom``: sequence (or [N, 4] array) of (t, x, y, yaw), increasing t, in one
    continuous frame (odom). Poses between ticks are interpolated linearly (yaw the short
    way round). Returns None when t0 is not covered, when two poses around a needed time
    are more than ``max_gap`` seconds apart, or when the poses end before t0 + steps*dt,
    unless ``pad``: then the missing poses repeat the last pose (an expert stopped there).
    """
    spec = spec or DEFAULT_SPEC
    arr = np.asarray(poses_odom, dtype=np.float64).reshape(-1, 4)
    if len(arr) == 0:
        return None
    ts = arr[:, 0]
    poses = arr[:, 1:]
    base = interpolate_pose(ts, poses, float(t0), max_gap)
    if base is None:
        return None
    inv = invert(base)
    out = np.zeros((spec.future_steps, 4), dtype=np.float32)
    for i in range(spec.future_steps):
        t = float(t0) + (i + 1) * spec.future_dt
        p = interpolate_pose(ts, poses, t, max_gap)
        if p is None:
            if pad and t > ts[-1]:
                p = poses[-1]
            else:
                return None
        x, y, th = compose(inv, p)
        out[i] = (x, y, math.cos(th), math.sin(th))
    return out
