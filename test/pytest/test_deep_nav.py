"""dln.learning.deep_nav: the deep controller's inputs and safety rules, without ROS."""
import math

import numpy as np
import pytest
import torch

from dln.learning import deep_nav as D
from dln.learning import features as F
from dln.learning import nets
from dln.learning import policy as P

SPEC = F.FeatureSpec()


def _export(tmp_path_factory, samples, method, bias=None, name=None):
    torch.manual_seed(3)
    model = P.build_eager(method, SPEC)
    if bias is not None:
        head = model.controller.head if method == "proposed" else model.head
        with torch.no_grad():
            head[-1].weight.zero_()
            head[-1].bias.copy_(torch.tensor(bias))
    out = str(tmp_path_factory.mktemp(name or method) / method)
    P.export(model, method, out, {k: v[:4] for k, v in samples.items()}, {"training": {"samples": 0}}, SPEC)
    return out


@pytest.fixture(scope="module")
def models(tmp_path_factory, samples):
    return {m: _export(tmp_path_factory, samples, m) for m in P.METHODS}


def _scan(stamp=10.0, value=4.0, n=1080):
    return D.Scan(np.full(n, value, dtype=np.float32), SPEC.angle_min, SPEC.angle_increment, 0.05, 25.0, stamp)


def _plan(robot=(0.0, 0.0, 0.0)):
    return np.array([[robot[0] + 0.5 * i, robot[1]] for i in range(10)])


def _decide(nav, now=10.0, scan=None, odom_stamp=10.0, plan_stamp=10.0, goal=(8.0, 0.0), robot=(0.0, 0.0, 0.0)):
    return nav.decide(now, scan or _scan(), (0.3, 0.0), odom_stamp, robot, robot, _plan(robot), plan_stamp, goal,
                      (2.0, 0.0, 0.0), plan_stamp)


def test_command_is_the_policy_on_the_shared_features(models, samples):
    nav = D.DeepNavigator("proposed", models["proposed"])
    robot_map, robot_odom = (3.0, -1.0, 0.7), (1.0, 2.0, -0.4)
    nav.update_people(9.6, [(7, 2.0, 3.0)])
    nav.update_people(10.0, [(7, 2.2, 3.1), (9, 0.5, 1.0)])
    scan = _scan(value=3.0)
    scan.ranges[100] = float("nan")
    plan = np.array([[3.0 + 0.5 * i, -1.0 + 0.2 * i] for i in range(10)])
    d = nav.decide(10.05, scan, (0.4, 0.1), 10.0, robot_map, robot_odom, plan, 10.0, (9.0, 2.0))
    people, mask = nav.people.features(robot_odom, 10.0)
    args = P.input_tensors("proposed", {
        "ranges": F.lidar_input(scan.ranges, scan.angle_min, scan.angle_increment, 0.05, 25.0)[None],
        "plan": F.plan_input(plan, robot_map)[None], "odom": F.odom_input(0.4, 0.1)[None],
        "people": people[None], "people_mask": mask[None]})
    assert mask.sum() == 2
    with torch.no_grad():
        cmd, local_plan, a, b = nav.module(*args)
    assert d.reason == "ok"
    assert d.v == pytest.approx(float(np.clip(cmd[0, 0], -0.6, 0.6)), abs=1e-6)
    assert d.w == pytest.approx(float(np.clip(cmd[0, 1], -1.2, 1.2)), abs=1e-6)
    np.testing.assert_allclose(d.local_plan, local_plan[0].numpy(), atol=1e-6)
    assert sum(d.attention.values()) == pytest.approx(2.0, abs=1e-5)  # a and b each sum to 1


@pytest.mark.parametrize("method", P.METHODS)
def test_every_method_answers(models, method):
    nav = D.DeepNavigator(method, models[method])
    d = _decide(nav)
    assert d.reason == "ok" and math.isfinite(d.v) and math.isfinite(d.w)
    assert (d.attention is not None) == (method == "proposed")


def test_stale_inputs_stop(models):
    nav = D.DeepNavigator("tc", models["tc"])
    assert _decide(nav, now=10.4).reason == "ok"
    for kwargs, what in (({"now": 10.6}, "scan"), ({"odom_stamp": 9.4}, "odometry"), ({"plan_stamp": 9.0}, "plan")):
        d = _decide(nav, **kwargs)
        assert (d.v, d.w) == (0.0, 0.0) and d.reason.startswith(f"stale {what}"), d.reason
    d = nav.decide(10.0, _scan(), (0.0, 0.0), None, (0, 0, 0), (0, 0, 0), _plan(), 10.0, None)
    assert d.reason == "no odometry"
    # people: once a tracker reported, its silence stops the robot too
    nav.update_people(9.0, [(1, 3.0, 0.0)])
    assert _decide(nav).reason == "stale people (1.00 s old)"
    nav.reset()
    assert _decide(nav).reason == "ok"


def test_goal_stops(models):
    nav = D.DeepNavigator("gc", models["gc"])
    d = _decide(nav, goal=(0.3, 0.2))
    assert (d.v, d.w, d.reason) == (0.0, 0.0, "goal")
    assert _decide(nav, goal=(0.5, 0.0)).reason == "ok"


def test_clamps_and_non_finite_output(tmp_path_factory, samples):
    fast = D.DeepNavigator("gc", _export(tmp_path_factory, samples, "gc", bias=[50.0, -50.0], name="fast"))
    d = _decide(fast)
    assert (d.v, d.w) == (0.6, -1.2)
    broken = D.DeepNavigator("proposed", _export(tmp_path_factory, samples, "proposed",
                                                 bias=[float("nan"), 0.0], name="nan"))
    d = _decide(broken)
    assert (d.v, d.w, d.reason) == (0.0, 0.0, "non-finite output")


def test_bad_ranges_stay_finite(models):
    nav = D.DeepNavigator("tc", models["tc"])
    scan = _scan()
    scan.ranges[:300] = float("inf")
    scan.ranges[300:600] = float("nan")
    scan.ranges[600:610] = -float("inf")
    d = _decide(nav, scan=scan)
    assert d.reason == "ok" and math.isfinite(d.v) and math.isfinite(d.w)
    # a real 512-beam, 180 degree sensor is resampled; the node warns about the uncovered beams
    hokuyo = D.Scan(np.full(512, 3.0, np.float32), -math.pi / 2, math.pi / 511, 0.02, 5.6, 10.0)
    assert _decide(nav, scan=hokuyo).reason == "ok" and nav.outside_beams == 360


def test_wrong_model_refused(models):
    with pytest.raises(P.ModelError, match="holds method 'gc', not 'tc'"):
        D.DeepNavigator("tc", models["gc"])
    with pytest.raises(P.ModelError, match="unknown method"):
        D.DeepNavigator("dwa", models["gc"])


def test_frozen_policy_matches_the_file(models, samples):
    for method in P.METHODS:
        plain, _ = P.load_policy(models[method])
        frozen, _ = P.load_policy(models[method], frozen=True)
        args = P.input_tensors(method, samples)
        with torch.no_grad():
            assert P.max_abs_diff(plain(*args), frozen(*args)) <= 1e-5
