"""dln.learning.features: every network input and label against hand-computed values."""
import math
import os

import numpy as np
import pytest

from dln import REPO
from dln.learning import features as F
from dln.learning.features import DEFAULT_SPEC, FeatureSpec, PeopleHistory

HOKUYO_BAG = os.path.join(REPO, "test", "data", "leg_tracker_demo_stationary_simple_environment.bag")
SPEC = DEFAULT_SPEC


# -- FeatureSpec ------------------------------------------------------------------------

def test_spec_defaults_and_geometry():
    s = FeatureSpec()
    assert (s.beams, s.fov_deg, s.lidar_clip) == (1080, 270.0, 10.0)
    assert (s.history_steps, s.history_dt, s.max_people, s.people_radius) == (5, 0.4, 10, 10.0)
    assert (s.plan_points, s.plan_spacing, s.future_steps, s.future_dt, s.sample_rate) == (10, 0.5, 5, 1.0, 2.0)
    assert s.people_dim == 10
    a = s.beam_angles()
    assert a[0] == pytest.approx(-3 * math.pi / 4) and a[-1] == pytest.approx(3 * math.pi / 4)
    # the simulator's geometry (float32 in the LaserScan message)
    assert abs(np.float32(s.angle_increment) - np.float32(0.004367366898804903)) == 0


def test_spec_round_trip_and_fingerprint():
    s = FeatureSpec()
    assert FeatureSpec.from_dict(s.to_dict()) == s
    assert FeatureSpec.from_json(s.to_json()) == s
    assert s.fingerprint() == FeatureSpec().fingerprint() and len(s.fingerprint()) == 16
    assert FeatureSpec(history_dt=0.5).fingerprint() != s.fingerprint()
    assert FeatureSpec.from_dict({"beams": 512}).beams == 512
    with pytest.raises(ValueError, match="colour"):
        FeatureSpec.from_dict({"colour": 1})


# -- R: lidar ---------------------------------------------------------------------------

def sim_scan(values):
    return dict(ranges=values, angle_min=np.float32(SPEC.angle_min), angle_increment=np.float32(SPEC.angle_increment),
                range_min=0.05, range_max=25.0)


def test_lidar_special_values_and_clipping():
    r = np.full(1080, 3.0, dtype=np.float32)
    r[0], r[1], r[2], r[3], r[4], r[5] = np.inf, np.nan, -np.inf, 0.01, 12.0, 30.0
    out, outside = F.lidar_input(**sim_scan(r), return_outside=True)
    assert out.dtype == np.float32 and out.shape == (1080,) and outside == 0
    assert np.all(np.isfinite(out))
    assert out[0] == 10.0      # +inf: no return -> free at the clip
    assert out[1] == 10.0      # NaN: dropout -> clip
    assert out[2] == 0.0       # -inf: too close
    assert out[3] == 0.0       # below range_min
    assert out[4] == 10.0      # clipped
    assert out[5] == 10.0      # beyond range_max: no return
    assert np.all(out[6:] == 3.0)


def test_lidar_same_geometry_is_passed_through():
    rng = np.random.default_rng(0)
    r = rng.uniform(0.1, 9.9, 1080).astype(np.float32)
    out = F.lidar_input(**sim_scan(r))
    assert np.array_equal(out, r)


def test_lidar_resampling_takes_the_minimum_in_each_bin():
    # a sensor twice as dense over the same 270 deg: each model beam covers about 2 real beams
    n = 2159
    inc = SPEC.fov / (n - 1)
    r = np.full(n, 5.0, dtype=np.float32)
    r[1000] = 1.5                      # one short real beam
    a_short = SPEC.angle_min + 1000 * inc
    out, outside = F.lidar_input(r, SPEC.angle_min, inc, 0.05, 25.0, return_outside=True)
    assert outside == 0
    k = int(np.argmin(np.abs(SPEC.beam_angles() - a_short)))
    assert out[k] == 1.5
    assert np.count_nonzero(out == 1.5) == 1 and np.all(np.delete(out, k) == 5.0)


def test_lidar_resampling_narrow_sparse_sensor():
    # 180 deg, 512 beams (the real Hokuyo's geometry): sparser than the model's beams
    n, amin, inc = 512, -1.5707963705062866, 0.006135923322290182
    angles = amin + inc * np.arange(n)
    r = np.where(np.abs(angles) < 0.1, 2.0, 4.0).astype(np.float32)
    r[5] = np.nan
    out, outside = F.lidar_input(r, amin, inc, 0.02, 5.6, return_outside=True)
    model = SPEC.beam_angles()
    assert np.all(np.isfinite(out)) and out.shape == (1080,)
    beyond = np.abs(model) > math.radians(90.5)
    assert np.all(out[beyond] == 10.0)
    assert outside == np.count_nonzero(out[np.abs(model) > math.radians(89.5)] == 10.0)
    assert 355 <= outside <= 365
    assert np.all(out[np.abs(model) < 0.09] == 2.0)
    inside = (np.abs(model) < math.radians(89.0)) & (np.abs(model) > 0.11)
    assert np.all((out[inside] == 4.0) | (out[inside] == 10.0))  # 10 only at the NaN beam
    assert np.count_nonzero(out[inside] == 10.0) <= 2


def test_lidar_resampling_of_the_real_hokuyo_bag():
    rosbag = pytest.importorskip("rosbag")
    model = SPEC.beam_angles()
    beyond = np.abs(model) > math.radians(90.5)
    n = 0
    with rosbag.Bag(HOKUYO_BAG) as bag:
        for _, msg, _ in bag.read_messages(topics=["/scan"]):
            out, outside = F.lidar_input_from_msg(msg, return_outside=True)
            assert out.shape == (1080,) and out.dtype == np.float32
            assert np.all(np.isfinite(out)) and out.min() >= 0.0 and out.max() <= 10.0
            assert np.all(out[beyond] == 10.0)
            assert outside == 361
            real = np.asarray(msg.ranges)
            valid = real[np.isfinite(real)]
            # inside the FOV only real readings (<= 5.6 m) or no-return (10 m)
            seen = out[np.abs(model) < math.radians(89.0)]
            assert np.all((seen <= 5.6) | (seen == 10.0))
            if len(valid):  # every real beam lands in one model bin: the closest reading survives
                assert out.min() == np.float32(valid.min())
            n += 1
            if n >= 200:
                break
    assert n == 200


# -- G, sub-goal, O ----------------------------------------------------------------------

def test_plan_input_rotated_robot():
    robot = (2.0, 1.0, math.pi / 2)       # facing +y in the map
    G = np.array([[2.0, 3.0], [1.0, 1.0], [3.0, 1.0], [2.0, 1.0]] + [[2.0, 3.0]] * 6)
    out = F.plan_input(G, robot, SPEC)
    assert out.dtype == np.float32 and out.shape == (10, 2)
    np.testing.assert_allclose(out[0], [2.0, 0.0], atol=1e-6)   # 2 m ahead
    np.testing.assert_allclose(out[1], [0.0, 1.0], atol=1e-6)   # to the robot's left
    np.testing.assert_allclose(out[2], [0.0, -1.0], atol=1e-6)  # to its right
    np.testing.assert_allclose(out[3], [0.0, 0.0], atol=1e-6)
    # a general pose, by hand
    robot = (-1.0, 0.5, 2.5)
    p = (3.0, -2.0)
    c, s = math.cos(2.5), math.sin(2.5)
    want = (c * (p[0] + 1.0) + s * (p[1] - 0.5), -s * (p[0] + 1.0) + c * (p[1] - 0.5))
    np.testing.assert_allclose(F.plan_input([p], robot)[0], want, atol=1e-6)
    with pytest.raises(ValueError):
        F.plan_input(G[:5], robot, SPEC)


def test_subgoal_input_angle_distance_relative_yaw():
    robot = (1.0, 1.0, math.pi / 2)
    out = F.subgoal_input((0.0, 1.0), robot)           # 1 m to the robot's left
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, [math.pi / 2, 1.0, math.pi / 2], atol=1e-6)  # default yaw: the bearing
    out = F.subgoal_input((0.0, 1.0), robot, subgoal_yaw=0.0)
    np.testing.assert_allclose(out, [math.pi / 2, 1.0, -math.pi / 2], atol=1e-6)
    out = F.subgoal_input((1.0, 31.0), robot, subgoal_yaw=math.pi / 2)  # straight ahead, far
    np.testing.assert_allclose(out, [0.0, 10.0, 0.0], atol=1e-6)
    # relative yaw wraps
    out = F.subgoal_input((1.0, 3.0), (1.0, 1.0, 3.0), subgoal_yaw=-3.0)
    assert out[2] == pytest.approx(2 * math.pi - 6.0, abs=1e-6)


def test_odom_input():
    np.testing.assert_array_equal(F.odom_input(0.3, -0.2), np.array([0.3, -0.2], np.float32))
    np.testing.assert_array_equal(F.odom_input(float("nan"), float("inf")), [0.0, 0.0])


# -- sample_plan: the C++ planning::samplePlan test cases, ported ----------------------

def l_path():
    return np.array([(i * 0.05, 0.0) for i in range(201)] + [(10.0, i * 0.05) for i in range(1, 121)])


def arc_between(path, a, b):
    s = 0.0
    for i in range(a + 1, b + 1):
        s += math.hypot(path[i][0] - path[i - 1][0], path[i][1] - path[i - 1][1])
    return s


def index_of(path, p):
    hits = np.nonzero((path[:, 0] == p[0]) & (path[:, 1] == p[1]))[0]
    return int(hits[0]) if len(hits) else None


@pytest.mark.parametrize("robot", [(0.3, 0.4), (4.02, -0.3), (9.6, 0.8), (10.3, 3.0), (10.0, 5.7)])
def test_sample_plan_invariants_along_an_l_path(robot):
    path = l_path()
    g, closest = F.sample_plan(path, robot, None)
    assert g.shape == (10, 2)
    best = np.hypot(path[:, 0] - robot[0], path[:, 1] - robot[1]).min()
    assert math.hypot(g[0][0] - robot[0], g[0][1] - robot[1]) == pytest.approx(best, abs=1e-12)
    assert index_of(path, g[0]) == closest
    prev, padded = closest, False
    for p in g[1:]:
        idx = index_of(path, p)
        assert idx is not None
        if idx == len(path) - 1 and (padded or arc_between(path, prev, idx) < 0.5):
            padded = True
            continue
        assert not padded, "a non-goal point after the padding"
        s = arc_between(path, prev, idx)
        assert 0.5 - 1e-9 <= s < 0.55 + 1e-9
        prev = idx
    if robot[1] > 5.0:
        assert padded


def test_sample_plan_hint_keeps_the_closest_point_on_a_u_turn():
    u = [(i * 0.05, 0.0) for i in range(101)] + [(5.0, i * 0.05) for i in range(1, 13)] + \
        [(i * 0.05, 0.6) for i in range(99, -1, -1)]
    robot = (1.0, 0.35)
    assert F.closest_path_index(u, robot, None) > 112
    assert F.closest_path_index(u, robot, 15) < 101
    assert F.sample_plan(u, robot, 15)[1] < 101


def test_sample_plan_edge_cases():
    g, c = F.sample_plan(np.zeros((0, 2)), (0, 0))
    assert g.shape == (0, 2) and c == 0
    g, c = F.sample_plan([(1.0, 2.0)], (0, 0), 0)
    assert np.all(g == [1.0, 2.0]) and g.shape == (10, 2)
    g, _ = F.sample_plan(l_path(), (0.0, 0.0), 10_000)   # a stale hint past the end searches everything
    assert tuple(g[0]) == (0.0, 0.0)


def test_sub_goal_two_metres_ahead_then_the_goal():
    path = l_path()
    j = index_of(path, F.sub_goal(path, 40, 2.0))
    assert arc_between(path, 40, j) == pytest.approx(2.0, abs=1e-9)
    m = index_of(path, F.sub_goal(path, 190, 2.0))
    assert arc_between(path, 190, m) == pytest.approx(2.0, abs=0.05 + 1e-9) and path[m][0] == 10.0
    assert tuple(F.sub_goal(path, len(path) - 20, 2.0)) == tuple(path[-1])
    x, y, yaw = F.subgoal_pose_from_path(path, 40, (2.0, -1.0))
    assert (x, y) == (4.0, 0.0) and yaw == pytest.approx(math.atan2(1.0, 2.0))


# -- H: people history -----------------------------------------------------------------

def feed(h, t0, t1, people_at, dt=0.1):
    n = int(round((t1 - t0) / dt))
    for i in range(n + 1):
        t = t0 + i * dt
        h.update(t, people_at(t))


def test_people_history_spacing_and_robot_frame():
    h = PeopleHistory()
    feed(h, 0.0, 3.0, lambda t: [(7, 1.0 + t, 2.0)])      # walking along +x at 1 m/s
    hist, mask = h.features((0.0, 0.0, 0.0), 3.0)
    assert hist.shape == (10, 10) and hist.dtype == np.float32 and mask.dtype == np.float32
    np.testing.assert_array_equal(mask, [1] + [0] * 9)
    want = [(4.0 - 0.4 * j, 2.0) for j in range(5)]         # t, t-0.4, ..., t-1.6
    np.testing.assert_allclose(hist[0].reshape(5, 2), want, atol=1e-5)
    assert np.all(hist[1:] == 0)
    # robot at (4, 0) facing +y: the person (4, 2) is 2 m ahead, history comes from the robot's right
    hist, _ = h.features((4.0, 0.0, math.pi / 2), 3.0)
    np.testing.assert_allclose(hist[0].reshape(5, 2), [(2.0, 0.4 * j) for j in range(5)], atol=1e-5)


def test_people_history_latest_sample_at_or_before_and_padding():
    h = PeopleHistory()
    # a tracker at 3 Hz
    for t in (0.0, 0.3, 0.6, 0.9, 1.2):
        h.update(t, [(1, t, 0.0)])
    hist, mask = h.features((0.0, 0.0, 0.0), 1.2)
    # times 1.2, 0.8, 0.4, 0.0, -0.4 -> samples 1.2, 0.6, 0.3, 0.0, then padded with the oldest (0.0)
    np.testing.assert_allclose(hist[0, 0::2], [1.2, 0.6, 0.3, 0.0, 0.0], atol=1e-6)
    # a person seen for 0.5 s only is padded with its first position
    h = PeopleHistory()
    feed(h, 0.0, 0.5, lambda t: [(2, 5.0, t)])
    hist, mask = h.features((0.0, 0.0, 0.0), 0.5)
    np.testing.assert_allclose(hist[0, 1::2], [0.5, 0.1, 0.0, 0.0, 0.0], atol=1e-6)
    assert mask[0] == 1


def test_people_history_late_person_dropped_person_sorting_and_cap():
    h = PeopleHistory()
    def people(t):
        out = [(i, 1.0 + i, 0.0) for i in range(12)]     # 12 people in a row, 1..12 m
        if t >= 1.0:
            out.append((50, 0.5, 0.5))                    # appears late, nearest
        if t < 2.0:
            out.append((60, 0.2, 0.0))                    # leaves
        return out
    feed(h, 0.0, 2.5, people)
    hist, mask = h.features((0.0, 0.0, 0.0), 2.5)
    assert mask.sum() == 10
    np.testing.assert_allclose(hist[0, :2], [0.5, 0.5])          # the late person, nearest first
    np.testing.assert_allclose(hist[0, 2:], [0.5, 0.5] * 4)      # seen 1.5 s: padded with its oldest position
    np.testing.assert_allclose(hist[1:, 0], [1, 2, 3, 4, 5, 6, 7, 8, 9])  # then by distance, 10 rows
    assert not np.any(np.isclose(hist[:, 0], 0.2))                # 60 is not in the latest message
    # people beyond 10 m are left out
    hist, mask = h.features((-5.0, 0.0, 0.0), 2.5)
    assert mask.sum() == 6                                        # x = 1..5 and the late one (5.52 m)
    hist, mask = h.features((-8.5, 0.0, 0.0), 2.5)
    assert mask.sum() == 2                                        # 9.01 m (id 50) and 9.5 m (id 0); 10.5 m is out
    np.testing.assert_allclose(hist[:2, :2], [[9.0, 0.5], [9.5, 0.0]])


def test_people_history_id_reuse_and_forgetting():
    h = PeopleHistory()
    feed(h, 0.0, 1.0, lambda t: [(3, 2.0, 0.0)])
    feed(h, 1.1, 3.5, lambda t: [])                          # gone for 2.5 s: forgotten
    feed(h, 3.6, 4.0, lambda t: [(3, -4.0, 1.0)])            # the id comes back as another person
    hist, mask = h.features((0.0, 0.0, 0.0), 4.0)
    assert mask[0] == 1
    np.testing.assert_allclose(hist[0].reshape(5, 2), [(-4.0, 1.0)] * 5)  # nothing of the old track
    # an id that jumps 6 m in 0.1 s is a new person too
    h = PeopleHistory()
    feed(h, 0.0, 1.0, lambda t: [(4, 1.0, 0.0)])
    h.update(1.1, [(4, 7.0, 0.0)])
    hist, _ = h.features((0.0, 0.0, 0.0), 1.1)
    np.testing.assert_allclose(hist[0].reshape(5, 2), [(7.0, 0.0)] * 5)
    # nobody at all when the latest message is too old
    hist, mask = h.features((0.0, 0.0, 0.0), 2.0)
    assert mask.sum() == 0 and np.all(hist == 0)


def test_people_history_deterministic_and_out_of_order():
    def run():
        h = PeopleHistory()
        feed(h, 0.0, 2.0, lambda t: [(i, math.cos(i + t), math.sin(i * t)) for i in range(6)])
        h.update(1.0, [(99, 0.1, 0.1)])   # older than the last one: ignored
        return h.features((0.2, -0.1, 0.3), 2.0), h.ignored
    (a, ma), ign = run()
    (b, mb), _ = run()
    assert np.array_equal(a, b) and np.array_equal(ma, mb) and ign == 1
    assert not np.any(np.isclose(a[:, 0], F.to_robot_frame([[0.1, 0.1]], (0.2, -0.1, 0.3))[0, 0]))


# -- L: future pose labels -----------------------------------------------------------

def test_future_labels_straight_line():
    v = 0.5
    poses = [(t, 3.0 + v * t, -1.0, 0.0) for t in np.arange(0, 10.01, 0.1)]
    lab = F.future_pose_labels(poses, 2.0)
    assert lab.shape == (5, 4) and lab.dtype == np.float32
    np.testing.assert_allclose(lab[:, 0], v * np.arange(1, 6), atol=1e-5)
    np.testing.assert_allclose(lab[:, 1:], [[0.0, 1.0, 0.0]] * 5, atol=1e-6)
    # the same motion facing +y in the map is still straight ahead in the robot frame
    poses = [(t, 0.0, v * t, math.pi / 2) for t in np.arange(0, 10.01, 0.1)]
    lab = F.future_pose_labels(poses, 2.0)
    np.testing.assert_allclose(lab[:, 0], v * np.arange(1, 6), atol=1e-5)
    np.testing.assert_allclose(lab[:, 1:], [[0.0, 1.0, 0.0]] * 5, atol=1e-6)


def test_future_labels_turn_interpolation_and_episode_end():
    w = 0.3
    poses = [(t, 0.0, 0.0, w * t) for t in np.arange(0, 8.01, 0.3)]   # turning in place, 0.3 s ticks
    lab = F.future_pose_labels(poses, 1.0)
    np.testing.assert_allclose(lab[:, 2], np.cos(w * np.arange(1, 6)), atol=1e-5)
    np.testing.assert_allclose(lab[:, 3], np.sin(w * np.arange(1, 6)), atol=1e-5)
    np.testing.assert_allclose(lab[:, :2], 0.0, atol=1e-6)
    assert F.future_pose_labels(poses, 3.5) is None                  # ends before t0 + 5 s
    lab = F.future_pose_labels(poses, 3.5, pad=True)                  # ... unless padded with the last pose
    last = 7.8 - 3.5
    np.testing.assert_allclose(lab[4], [0, 0, math.cos(w * last), math.sin(w * last)], atol=1e-5)
    np.testing.assert_allclose(lab[3], [0, 0, math.cos(w * 4.0), math.sin(w * 4.0)], atol=1e-5)  # 7.5 s: real
    assert F.future_pose_labels(poses, 20.0) is None
    gap = [(0.0, 0, 0, 0), (0.1, 0, 0, 0), (3.0, 1, 0, 0), (9.0, 2, 0, 0)]
    assert F.future_pose_labels(gap, 0.1) is None                     # no interpolation across 2.9 s


# -- the fast paths give bit-identical inputs to the plain definitions -----------------------
# The navigation node and the dataset builder share these functions, and the shipped policies
# were trained on the plain definitions' output: any drift would change what the robot sees.

def _plain_people_features(h, robot_pose_odom, stamp, spec=DEFAULT_SPEC):
    """The plain definition: filter each track, linear scan for each history time."""
    P, k = spec.max_people, spec.history_steps
    hist = np.zeros((P, 2 * k), dtype=np.float32)
    mask = np.zeros(P, dtype=np.float32)
    eps = PeopleHistory._EPS
    frame = None
    for f in h._frames:
        if f[0] <= stamp + eps:
            frame = f
        else:
            break
    if frame is None or stamp - frame[0] > spec.people_max_age:
        return hist, mask
    rows = []
    for pid in frame[1]:
        tr = [s for s in h._tracks.get(pid, []) if s[0] <= frame[0] + eps]
        if not tr or abs(tr[-1][0] - frame[0]) > eps:
            continue
        pts = []
        for j in range(k):
            t, best = stamp - j * spec.history_dt, tr[0]
            for sample in tr:
                if sample[0] <= t + eps:
                    best = sample
                else:
                    break
            pts.append(best[1:])
        local = F.to_robot_frame(pts, robot_pose_odom)
        d = math.hypot(local[0, 0], local[0, 1])
        if d <= spec.people_radius:
            rows.append((d, pid, local.reshape(-1)))
    rows.sort(key=lambda r: (r[0], r[1]))
    for i, (_, _, row) in enumerate(rows[:P]):
        hist[i], mask[i] = row, 1.0
    return hist, mask


def test_people_features_equal_the_plain_definition_bit_for_bit():
    rng = np.random.default_rng(7)
    for trial in range(20):
        h = PeopleHistory()
        n = int(rng.integers(0, 14))
        t = 0.0
        for step in range(int(rng.integers(5, 80))):
            t += float(rng.choice([0.05, 0.1, 0.1, 0.3]))
            people = [(i, float(rng.normal(0, 6)), float(rng.normal(0, 6))) for i in range(n)
                      if rng.random() > 0.15]
            h.update(t, people)
            if step % 3 == 0:
                pose = (float(rng.normal(0, 3)), float(rng.normal(0, 3)), float(rng.uniform(-4, 4)))
                for stamp in (t, t + 0.04, t + 0.2, t - 0.5):
                    fast, fmask = h.features(pose, stamp)
                    plain, pmask = _plain_people_features(h, pose, stamp)
                    assert np.array_equal(fast, plain) and np.array_equal(fmask, pmask), (trial, step, stamp)


def _plain_clean_ranges(ranges, range_min, range_max, clip):
    r = np.array(ranges, dtype=np.float32, copy=True).reshape(-1)
    out = np.where(np.isnan(r) | np.isposinf(r), np.float32(clip), r)
    out = np.where(np.isneginf(r), np.float32(0.0), out)
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(r)
        if range_min is not None and math.isfinite(range_min):
            out = np.where(finite & (r < range_min), np.float32(0.0), out)
        if range_max is not None and math.isfinite(range_max) and range_max > 0:
            out = np.where(finite & (r > range_max), np.float32(clip), out)
    return np.clip(out, 0.0, clip).astype(np.float32)


def test_clean_ranges_fast_path_equals_the_plain_definition():
    rng = np.random.default_rng(3)
    healthy = rng.uniform(0.06, 29.0, 1080).astype(np.float32)
    cases = [healthy, tuple(float(x) for x in healthy), healthy.astype(np.float64)]
    for bad in (np.nan, np.inf, -np.inf, 0.01, 0.0499, 31.0, 30.001, np.float32(0.05), np.float32(30.0)):
        r = healthy.copy()
        r[int(rng.integers(0, 1080))] = bad
        cases.append(r)
    for r in cases:
        for lo, hi in ((0.05, 30.0), (None, None), (0.0, float("inf")), (float("nan"), -1.0)):
            fast = F._clean_ranges(r, lo, hi, 10.0)
            plain = _plain_clean_ranges(r, lo, hi, 10.0)
            assert fast.dtype == np.float32 and np.array_equal(fast, plain), (lo, hi)
