"""The deep navigation controller without ROS: raw inputs -> features -> policy -> a safe command.

``nodes/deep_nav_node`` translates messages into the plain values taken here; the inputs
are built by ``dln.learning.features`` exactly as the dataset builder builds them, and the
policy is a TorchScript file with its card (``dln.learning.policy``). Safety lives here, so it is
tested without ROS:

- commands are clamped to |v| <= max_v, |w| <= max_w (non-finite network output: stop);
- any input older than ``max_input_age`` (scan, odometry, G or sub-goal; people too when a
  tracker has reported before) gives (0, 0), with the reason;
- within ``goal_tolerance`` of the goal: (0, 0), reason ``goal``;
- lidar NaN (dropout) and +inf (no return) read as the clip range, -inf (too close) as 0,
  in ``features.lidar_input``;
- with the recovery enabled (off by default), pushed against an obstacle without moving
  (the policy commands speed, odometry reads none, for 2 s), the robot backs up and turns to the plan before the policy drives again
  (``dln.learning.recovery``; reasons ``recovery: ...``).
"""
import dataclasses
import math
import os
from typing import Optional, Sequence, Tuple

import numpy as np

from dln import REPO
from dln.robot import robot
from dln.learning import features as F
from dln.learning import policy as P
from dln.learning import recovery as R

ATTENTION_NAMES = ("a_g", "a_r", "a_h", "a_o", "b_l", "b_r", "b_g")   # proposed: a over 4 features, b over 3


@dataclasses.dataclass
class SafetyConfig:
    max_v: float = dataclasses.field(default_factory=lambda: robot().max_linear_speed)    # m/s
    max_w: float = dataclasses.field(default_factory=lambda: robot().max_angular_speed)   # rad/s
    max_input_age: float = 0.5    # s: older inputs stop the robot
    goal_tolerance: float = 0.4   # m: stop this close to the goal (reached: config/robot.yaml's goal_tolerance)
    recovery: R.RecoveryConfig = R.RecoveryConfig()   # backing out when pinned (dln/learning/recovery.py)


@dataclasses.dataclass
class Scan:
    ranges: Sequence[float]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float


@dataclasses.dataclass
class Decision:
    v: float
    w: float
    reason: str                               # "ok", "goal", "stale ...", "no ...", "non-finite output", "recovery: ..."
    local_plan: Optional[np.ndarray] = None   # [5, 4] robot frame at the tick (proposed only)
    attention: Optional[dict] = None          # a_g a_r a_h a_o b_l b_r b_g (proposed only)

    @property
    def moving(self) -> bool:
        return self.v != 0.0 or self.w != 0.0


def default_model_dir(method: str) -> str:
    return os.path.join(REPO, "models", method)


class DeepNavigator:
    """One policy (proposed, gc or tc) and the state it needs: the people history."""

    def __init__(self, method: str, model_dir: Optional[str] = None, safety: SafetyConfig = None,
                 threads: int = 1, form: str = "auto"):
        import torch
        if method not in P.METHODS:
            raise P.ModelError(f"unknown method {method!r} (expected one of {', '.join(P.METHODS)})")
        self.method = method
        self.model_dir = model_dir or default_model_dir(method)
        self.spec = F.FeatureSpec()
        self.safety = safety or SafetyConfig()
        torch.set_num_threads(max(1, threads))
        self._torch = torch
        self.module, self.card = P.load_policy(self.model_dir, self.spec, method=method, frozen=True, form=form)
        self.people = F.PeopleHistory(self.spec)
        self.people_seen = False
        self.recovery = R.Recovery(self.safety.recovery)
        self.outside_beams = None  # model beams outside the sensor's field of view (warn once)

    def reset(self):
        """A new episode or goal: forget the people and any recovery under way."""
        self.people.reset()
        self.recovery = R.Recovery(self.safety.recovery)
        self.people_seen = False

    def update_people(self, stamp: float, people_odom: Sequence[Tuple[int, float, float]]):
        """A tracker message: (id, x, y) per person in the odom frame."""
        self.people.update(stamp, people_odom)
        self.people_seen = True

    def _stale(self, now, stamps):
        for name, stamp in stamps:
            if stamp is None:
                return f"no {name}"
            age = now - stamp
            if age > self.safety.max_input_age:
                return f"stale {name} ({age:.2f} s old)"
        return None

    def decide(self, now: float, scan: Scan, odom_vw: Tuple[float, float], odom_stamp: float,
               robot_map: Tuple[float, float, float], robot_odom: Tuple[float, float, float],
               plan_map: Optional[np.ndarray], plan_stamp: Optional[float], goal_map: Optional[Tuple[float, float]],
               subgoal_map: Optional[Tuple[float, float, float]] = None, subgoal_stamp: Optional[float] = None
               ) -> Decision:
        """The command for the tick of `scan` (all poses as (x, y, yaw); `plan_map` G [10, 2]
        in map; `subgoal_map` (x, y, yaw) for gc)."""
        stamps = [("scan", scan.stamp), ("odometry", odom_stamp), ("plan", plan_stamp)]
        if self.method == "gc":
            stamps.append(("sub-goal", subgoal_stamp))
        if self.people_seen:
            stamps.append(("people", self.people.last_stamp))
        stale = self._stale(now, stamps)
        if stale:
            return Decision(0.0, 0.0, stale)
        if plan_map is None or len(plan_map) == 0:
            return Decision(0.0, 0.0, "no plan")
        if goal_map is not None and math.hypot(goal_map[0] - robot_map[0], goal_map[1] - robot_map[1]) \
                <= self.safety.goal_tolerance:
            return Decision(0.0, 0.0, "goal")
        def bearing():
            return R.plan_bearing(plan_map, robot_map, self.safety.recovery.plan_lookahead)

        def rear_min():
            return _rear_min(scan, self.safety.recovery.rear_angle)

        if self.recovery.active:
            rec = self.recovery.step(now, 0.0, odom_vw[0], bearing, rear_min)
            if rec is not None:
                return Decision(*rec)
        ranges, outside = F.lidar_input(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min,
                                        scan.range_max, self.spec, return_outside=True)
        self.outside_beams = outside
        arrays = {"ranges": ranges[None]}
        if self.method in ("proposed", "tc"):
            arrays["plan"] = F.plan_input(np.asarray(plan_map, dtype=np.float64), robot_map, self.spec)[None]
        if self.method == "gc":
            if subgoal_map is None:
                return Decision(0.0, 0.0, "no sub-goal")
            arrays["subgoal"] = F.subgoal_input(subgoal_map[:2], robot_map, subgoal_map[2])[None]
        if self.method == "proposed":
            arrays["odom"] = F.odom_input(*odom_vw)[None]
            people, mask = self.people.features(robot_odom, scan.stamp)
            arrays["people"], arrays["people_mask"] = people[None], mask[None]
        with self._torch.no_grad():
            out = self.module(*P.input_tensors(self.method, arrays))
        # plain Python floats from here on: numpy's per-call overhead on 2-element arrays
        # (isfinite, clip) cost more than the arithmetic
        v, w = out[0][0].tolist()
        if not (math.isfinite(v) and math.isfinite(w)):
            return Decision(0.0, 0.0, "non-finite output")
        max_v, max_w = self.safety.max_v, self.safety.max_w
        decision = Decision(min(max(v, -max_v), max_v), min(max(w, -max_w), max_w), "ok")
        if self.method == "proposed":
            decision.local_plan = out[1][0].numpy().astype(np.float64)
            a, b = out[2][0].tolist(), out[3][0].tolist()
            decision.attention = dict(zip(ATTENTION_NAMES, a + b))
        rec = self.recovery.step(now, decision.v, odom_vw[0], bearing, rear_min)
        if rec is not None:
            decision.v, decision.w, decision.reason = rec
        return decision


def _rear_min(scan: Scan, rear_angle: float) -> float:
    """The smallest range among the beams whose bearing is at least rear_angle off the
    heading (NaN ignored, -inf read as 0, nothing there: inf)."""
    n = len(scan.ranges)
    if n == 0:
        return math.inf
    bearings = scan.angle_min + scan.angle_increment * np.arange(n)
    r = np.asarray(scan.ranges, dtype=np.float64)[np.abs(bearings) >= rear_angle]
    r = np.concatenate([r[np.isfinite(r) & (r >= scan.range_min)], np.zeros(int(np.isneginf(r).sum()))])
    return float(r.min()) if len(r) else math.inf
