"""The deep node's recovery when pinned (dln/learning/recovery.py), alone and inside
DeepNavigator with a real exported policy that always drives forward."""
import math

import numpy as np
import pytest
import torch

from dln.learning import dagger
from dln.learning import deep_nav as D
from dln.learning import features as F
from dln.learning import policy as P
from dln.learning import recovery as R

SPEC = F.FeatureSpec()
ON = R.RecoveryConfig(enabled=True)
FREE = (lambda: 1.0, lambda: math.inf)   # the plan 1 rad to the left, nothing behind


def run(rec, t0, t1, policy_v, measured_v, bearing=FREE[0], rear=FREE[1], dt=0.1):
    out = []
    for k in range(int(round((t1 - t0) / dt))):
        out.append(rec.step(t0 + k * dt, policy_v, measured_v, bearing, rear))
    return out


def test_pushing_without_moving_backs_up_then_turns_to_the_plan_then_hands_back():
    rec = R.Recovery(R.RecoveryConfig(enabled=True, turn_tolerance=0.3))
    assert run(rec, 0.0, 1.9, 0.4, 0.0) == [None] * 19          # under PINNED_TIME: the policy drives
    v, w, why = rec.step(2.0, 0.4, 0.0, *FREE)
    assert (v, w, why) == (-0.15, 0.0, "recovery: backing up") and rec.count == 1
    backing = run(rec, 2.1, 3.5, 0.0, -0.15)
    assert all(r[0] == -0.15 for r in backing)
    turning = rec.step(3.6, 0.0, 0.0, *FREE)
    assert turning == (0.0, 0.6, "recovery: turning to the plan")
    right = rec.step(3.7, 0.0, 0.0, lambda: -1.0, FREE[1])
    assert right[1] == -0.6
    assert rec.step(3.8, 0.0, 0.0, lambda: 0.1, FREE[1]) is None     # facing the plan: the policy again
    assert not rec.active


def test_no_recovery_while_the_robot_moves_slowly_or_the_policy_waits():
    rec = R.Recovery(ON)
    assert set(run(rec, 0.0, 10.0, 0.4, 0.06)) == {None}    # slow but moving
    assert set(run(rec, 10.0, 20.0, 0.09, 0.0)) == {None}   # commanding under 2 x PINNED_SPEED: waiting
    assert set(run(rec, 20.0, 30.0, 0.4, -0.0) [:19]) == {None}
    # pushing interrupted by one moving tick starts the watch again
    rec = R.Recovery(ON)
    seq = run(rec, 0.0, 1.5, 0.4, 0.0) + [rec.step(1.5, 0.4, 0.2, *FREE)] + run(rec, 1.6, 3.5, 0.4, 0.0)
    assert set(seq) == {None}
    assert R.Recovery(R.RecoveryConfig(enabled=False)).step(9.0, 0.4, 0.0, *FREE) is None


def test_a_blocked_rear_turns_instead_and_stops_backing_up():
    rec = R.Recovery(ON)
    run(rec, 0.0, 2.0, 0.4, 0.0)
    assert rec.step(2.0, 0.4, 0.0, FREE[0], lambda: 0.2) == (0.0, 0.6, "recovery: turning to the plan")
    rec = R.Recovery(ON)
    run(rec, 0.0, 2.0, 0.4, 0.0)
    assert rec.step(2.0, 0.4, 0.0, *FREE)[0] == -0.15
    assert rec.step(2.1, 0.0, -0.15, FREE[0], lambda: 0.25)[2] == "recovery: turning to the plan"
    # nowhere to back up and already facing the plan: one stopped tick, then the policy
    rec = R.Recovery(ON)
    run(rec, 0.0, 2.0, 0.4, 0.0)
    assert rec.step(2.0, 0.4, 0.0, lambda: 0.0, lambda: 0.1) == (0.0, 0.0, "recovery: no way out")
    assert not rec.active


def test_at_most_max_recoveries_per_goal():
    rec = R.Recovery(R.RecoveryConfig(enabled=True, max_recoveries=2))
    t, started, backing = 0.0, 0, False
    for _ in range(200):                     # pinned for 20 s: the policy pushes whenever it drives
        r = rec.step(t, 0.4, 0.0, lambda: 0.0, FREE[1])
        started += r is not None and r[2] == "recovery: backing up" and not backing
        backing = r is not None and r[2] == "recovery: backing up"
        t += 0.1
    assert rec.count == 2 and started == 2 and not rec.active
    assert R.Recovery(R.RecoveryConfig(enabled=True, max_recoveries=0)).step(5.0, 0.4, 0.0, *FREE) is None


def test_the_turn_is_bounded_in_time():
    rec = R.Recovery(ON)
    assert run(rec, 0.0, 2.1, 0.4, 0.0)[-1][2] == "recovery: backing up"
    steps = run(rec, 2.1, 12.0, 0.0, 0.0, bearing=lambda: 3.0)
    turning = [s for s in steps if s is not None and s[2].startswith("recovery: turning")]
    assert 45 <= len(turning) <= 51 and steps[-1] is None     # 5 s of turning at most


def test_plan_bearing():
    plan = [(x * 0.5, 0.0) for x in range(10)]
    assert R.plan_bearing(plan, (0.0, 0.0, 0.0), 1.0) == pytest.approx(0.0)
    assert R.plan_bearing(plan, (1.0, -1.0, 0.0), 1.0) == pytest.approx(math.atan2(1.0, 0.0))   # nearest (1, 0)
    assert abs(R.plan_bearing(plan, (2.0, 0.0, math.pi), 1.0)) == pytest.approx(math.pi)
    assert R.plan_bearing([], (0.0, 0.0, 0.0), 1.0) is None


@pytest.mark.parametrize("field,value", [("backup_time", 0.0), ("turn_speed", float("nan")), ("pinned_time", -1.0),
                                         ("max_recoveries", -1), ("max_recoveries", 1.5)])
def test_bad_config_names_the_field(field, value):
    with pytest.raises(R.RecoveryConfigError, match=field):
        R.RecoveryConfig(**{field: value})


def test_the_dagger_takeover_and_the_recovery_watch_use_one_pinned_rule():
    assert dagger.TakeoverConfig().stall_speed == R.PINNED_SPEED
    assert dagger.TakeoverConfig().stall_time == R.PINNED_TIME


@pytest.fixture(scope="module")
def forward_policy(tmp_path_factory, samples):
    """A real exported TC policy whose output is always the same forward command."""
    torch.manual_seed(3)
    model = P.build_eager("tc", SPEC)
    with torch.no_grad():
        model.head[-1].weight.zero_()
        model.head[-1].bias.copy_(torch.tensor([0.4, 0.0]))
    out = str(tmp_path_factory.mktemp("forward") / "tc")
    P.export(model, "tc", out, {k: v[:4] for k, v in samples.items()}, {"training": {"samples": 0}}, SPEC)
    return out


def _tick(nav, t, odom_v, rear=4.0, plan_behind=True):
    ranges = np.full(SPEC.beams, 4.0, dtype=np.float32)
    bearings = SPEC.angle_min + SPEC.angle_increment * np.arange(SPEC.beams)
    ranges[np.abs(bearings) >= 2.0] = rear
    ranges[np.abs(bearings) < 0.3] = 0.15                      # the obstacle it is pressed against
    scan = D.Scan(ranges, SPEC.angle_min, SPEC.angle_increment, 0.05, 25.0, t)
    plan = np.array([[0.0, 0.5 * i] for i in range(10)]) if plan_behind else np.array([[0.5 * i, 0.0] for i in range(10)])
    return nav.decide(t, scan, (odom_v, 0.0), t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), plan, t, (0.0, 8.0))


def test_deep_navigator_backs_out_of_a_pinned_state(forward_policy):
    nav = D.DeepNavigator("tc", forward_policy, D.SafetyConfig(recovery=ON))
    ds = [_tick(nav, 10.0 + 0.1 * k, 0.0) for k in range(60)]
    reasons = [d.reason for d in ds]
    assert reasons[:20] == ["ok"] * 20 and ds[0].v > 2 * R.PINNED_SPEED and ds[0].w == pytest.approx(0.0, abs=0.05)
    assert reasons[20:35] == ["recovery: backing up"] * 15 and ds[20].v == -0.15
    # the plan leaves to the left (+y): turns left until it faces it, at most 5 s
    assert reasons[35] == "recovery: turning to the plan" and ds[35].w > 0.0
    nav.reset()                                                # a new goal ends a recovery
    assert _tick(nav, 20.0, 0.0).reason == "ok" and nav.recovery.count == 0
    off = D.DeepNavigator("tc", forward_policy)                # the default: off
    assert {_tick(off, 10.0 + 0.1 * k, 0.0).reason for k in range(40)} == {"ok"}
    # a wall behind: no backing up, it turns at once
    nav = D.DeepNavigator("tc", forward_policy, D.SafetyConfig(recovery=ON))
    ds = [_tick(nav, 10.0 + 0.1 * k, 0.0, rear=0.2) for k in range(22)]
    assert ds[20].reason == "recovery: turning to the plan" and ds[20].v == 0.0


def test_rear_min_reads_minus_inf_as_touching_and_ignores_nan():
    n = SPEC.beams
    bearings = SPEC.angle_min + SPEC.angle_increment * np.arange(n)
    ranges = np.full(n, 4.0)
    rear = np.flatnonzero(np.abs(bearings) >= 2.0)
    ranges[rear[0]], ranges[rear[1]] = np.nan, 1.5
    scan = D.Scan(ranges, SPEC.angle_min, SPEC.angle_increment, 0.05, 25.0, 0.0)
    assert D._rear_min(scan, 2.0) == 1.5
    ranges[rear[2]] = -np.inf
    assert D._rear_min(scan, 2.0) == 0.0
