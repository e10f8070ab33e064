"""The deep node's recovery when the robot is pinned: move_base's recovery behaviour for a
learned controller.

A policy that drives the robot against an obstacle goes on commanding speed while the robot
does not move ("pinned"), often for the whole episode: pressed against it, the base cannot
turn either. The watch uses the rule of the DAgger takeover (dln/learning/dagger.py): the
policy has commanded at least 2 PINNED_SPEED for PINNED_TIME while the measured speed stayed
below PINNED_SPEED. Then the node, instead of the policy:

1. backs up at `backup_speed` for `backup_time` (stops early when the scan's rear-most
   beams see something within `rear_clearance`; the lidar does not see straight back);
2. turns in place towards the global plan, at `turn_speed`, until the plan's point
   `plan_lookahead` ahead lies within `turn_tolerance` of the heading (at most `turn_time`);

then hands back to the policy. After `max_recoveries` for one goal the policy is left alone:
where backing out does not free the robot, each new approach is one more collision.
ROS-free: times in seconds of the caller's clock.
"""
import dataclasses
import math
from typing import Callable, Optional, Tuple

PINNED_SPEED = 0.05   # m/s: measured below this while commanding 2x it counts as pushing
PINNED_TIME = 2.0     # s of pushing without moving


def pushing(commanded_v: float, measured_v: float, pinned_speed: float = PINNED_SPEED) -> bool:
    """The pinned rule's tick: commanding at least 2 pinned_speed, measured under it."""
    return commanded_v >= 2.0 * pinned_speed and abs(measured_v) < pinned_speed


class RecoveryConfigError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class RecoveryConfig:
    enabled: bool = False                # the node's ~recovery
    pinned_speed: float = PINNED_SPEED   # m/s
    pinned_time: float = PINNED_TIME     # s
    backup_speed: float = 0.15           # m/s backwards
    backup_time: float = 1.5             # s: 0.22 m at backup_speed
    rear_clearance: float = 0.3          # m: stop backing up when the rear-most beams see closer
    rear_angle: float = 2.0              # rad: beams with |bearing| >= this are the rear-most
    turn_speed: float = 0.6              # rad/s
    turn_tolerance: float = 0.5          # rad
    turn_time: float = 5.0               # s at most
    plan_lookahead: float = 1.0          # m along the plan from its point nearest the robot
    max_recoveries: int = 3              # per goal

    def __post_init__(self):
        for name in ("pinned_speed", "pinned_time", "backup_speed", "backup_time", "rear_clearance",
                     "rear_angle", "turn_speed", "turn_tolerance", "turn_time", "plan_lookahead"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0.0:
                raise RecoveryConfigError(f"recovery {name}: {v!r} must be a number > 0")
        if not isinstance(self.max_recoveries, int) or self.max_recoveries < 0:
            raise RecoveryConfigError(f"recovery max_recoveries: {self.max_recoveries!r} must be an integer >= 0")


def plan_bearing(plan_xy, robot_pose, lookahead: float) -> Optional[float]:
    """Bearing (rad, robot frame) of the plan's point `lookahead` m on from its point nearest
    the robot; None without a plan. plan_xy: sequence of (x, y) in the robot pose's frame."""
    if plan_xy is None or len(plan_xy) == 0:
        return None
    x, y, yaw = robot_pose
    near = min(range(len(plan_xy)), key=lambda k: (plan_xy[k][0] - x) ** 2 + (plan_xy[k][1] - y) ** 2)
    target = plan_xy[-1]
    for px, py in plan_xy[near:]:
        if math.hypot(px - x, py - y) >= lookahead:
            target = (px, py)
            break
    off = math.atan2(target[1] - y, target[0] - x) - yaw
    return math.atan2(math.sin(off), math.cos(off))


class Recovery:
    """The watch and the two phases; `step` once per control tick."""

    def __init__(self, config: RecoveryConfig = RecoveryConfig()):
        self.config = config
        self.count = 0          # recoveries started (a new goal makes a new Recovery)
        self.reset()

    def reset(self):
        self.phase = None       # None (the policy drives), "backup", "turn"
        self.since = None       # start of the phase
        self.pushing_since = None   # start of pushing without moving

    @property
    def active(self) -> bool:
        return self.phase is not None

    def step(self, now: float, policy_v: float, measured_v: float, bearing: Callable[[], Optional[float]],
             rear_min: Callable[[], float]) -> Optional[Tuple[float, float, str]]:
        """(v, w, reason) while recovering, else None (the policy's command goes out).
        policy_v: the policy's command this tick (m/s; ignored while recovering); measured_v:
        odometry's forward speed; bearing: returns plan_bearing(); rear_min: returns the
        smallest rear-most range (m, inf when none). The last two are called only when needed."""
        c = self.config
        if not c.enabled or (self.phase is None and self.count >= c.max_recoveries):
            return None
        if self.phase == "backup":
            if now - self.since < c.backup_time and rear_min() > c.rear_clearance:
                return -c.backup_speed, 0.0, "recovery: backing up"
            self.phase, self.since = "turn", now
        if self.phase == "turn":
            b = bearing()
            if b is not None and abs(b) > c.turn_tolerance and now - self.since < c.turn_time:
                return 0.0, math.copysign(c.turn_speed, b), "recovery: turning to the plan"
            self.reset()
            return None
        if not pushing(policy_v, measured_v, c.pinned_speed):
            self.pushing_since = None
            return None
        if self.pushing_since is None:
            self.pushing_since = now
        if now - self.pushing_since < c.pinned_time - 1e-9:
            return None
        self.count += 1
        self.phase, self.since, self.pushing_since = "backup", now, None
        # backs up, or (rear blocked) turns at once; (0, 0) for this tick if neither is needed
        return self.step(now, policy_v, measured_v, bearing, rear_min) or (0.0, 0.0, "recovery: no way out")
