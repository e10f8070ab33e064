"""Who drives a closed-loop imitation (DAgger) episode, tick by tick (no ROS here; the node is
nodes/dagger_mux_node).

The learner drives, and the privileged expert, computing its own answer to every tick, takes
over for `segment` seconds of simulated time:
- at random ("mixing"): a takeover starts at each learner tick with a fixed hazard chosen so
  that the expert drives a fraction `beta` of the time on average (Ross et al.'s beta_i);
- when the learner is stuck ("stalled"): it has commanded less than `stall_speed` for
  `stall_time` seconds while the expert would have moved (HG-DAgger's takeover when the
  novice gets into trouble, with a rule instead of a human);
- when the robot is pinned ("pinned"): the learner has commanded at least 2 `stall_speed` for
  `stall_time` seconds while the robot's measured speed stayed below `stall_speed`, i.e. it
  pushes against an obstacle it touched. Plain cloning has no example of this state (the
  expert never touches anything), and a learner that keeps pushing is not slow by its
  commands, so the stall rule alone would never hand it over.

Why segments and not tick-wise mixing: the local planner's label is the robot's motion over
the next 5 s. Inside an expert segment that started from a state the learner drove into, the
next 5 s are the expert's own motion from a learner state, which is the label DAgger needs for
the planner; tick-wise mixing would give motion that is neither policy's. So a segment lasts
longer than the label horizon (default 10 s: its first 5 s give planner labels), and every
tick, whoever drives, gets the expert's command as the controller label.
"""
import dataclasses
import math
import random
import zlib

from dln.learning import recovery

LEARNER, EXPERT = 0, 1


class DaggerConfigError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class TakeoverConfig:
    beta: float = 0.5            # mean fraction of time the expert drives by mixing, [0, 1]
    segment: float = 10.0        # s of simulated time an expert takeover lasts
    stall_time: float = recovery.PINNED_TIME     # s the learner may command < stall_speed while the expert would move
    stall_speed: float = recovery.PINNED_SPEED   # m/s
    tick: float = 0.1            # s between control ticks (the hazard's step)
    seed: int = 0                # with the episode's goal, seeds the mixing draws

    def __post_init__(self):
        if not (0.0 <= self.beta <= 1.0) or not math.isfinite(self.beta):
            raise DaggerConfigError(f"beta: {self.beta!r} is not in [0, 1]")
        for name in ("segment", "stall_time", "stall_speed", "tick"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0.0:
                raise DaggerConfigError(f"{name}: {v!r} must be > 0")

    def hazard(self):
        """Probability per learner tick that a mixing takeover starts: mean learner stretch
        G = segment (1 - beta) / beta gives beta = segment / (segment + G)."""
        if self.beta >= 1.0:
            return 1.0
        if self.beta <= 0.0:
            return 0.0
        gap = self.segment * (1.0 - self.beta) / self.beta
        return min(1.0, self.tick / gap)


class Takeover:
    """Decides, per tick, whose command is executed. Deterministic for a config and goal."""

    def __init__(self, config=TakeoverConfig()):
        self.config = config
        self.reset(None)

    def reset(self, goal_xy):
        """A new episode toward goal_xy (None: none yet). The draws are seeded by the config's
        seed and the goal, so a scenario replays the same takeovers."""
        key = f"{self.config.seed}:" + ("-" if goal_xy is None else f"{goal_xy[0]:.3f},{goal_xy[1]:.3f}")
        self.rng = random.Random(zlib.crc32(key.encode()))
        self.until = -math.inf        # the current takeover's end (s)
        self.reason = ""
        self.slow_since = None        # first tick of the learner's current slow stretch
        self.pinned_since = None      # first tick of pushing without moving
        self.counts = {LEARNER: 0, EXPERT: 0}

    def decide(self, t, learner, expert, speed=None):
        """(driver, reason) for the tick at time t (s); learner and expert are (v, w); speed is
        the robot's measured forward speed (m/s), None when unknown (then no pinned rule)."""
        c = self.config
        if t < self.until - 1e-9:
            return self._count(EXPERT, self.reason)
        slow = abs(learner[0]) < c.stall_speed and abs(expert[0]) >= 2.0 * c.stall_speed
        self.slow_since = self._since(self.slow_since, slow, t)
        pinned = speed is not None and recovery.pushing(abs(learner[0]), speed, c.stall_speed)
        self.pinned_since = self._since(self.pinned_since, pinned, t)
        for since, reason in ((self.slow_since, "stalled"), (self.pinned_since, "pinned")):
            if since is not None and t - since >= c.stall_time - 1e-9:
                return self._start(t, reason)
        if self.rng.random() < c.hazard():
            return self._start(t, "mixing")
        return self._count(LEARNER, "")

    @staticmethod
    def _since(since, now, t):
        """The start of a stretch of ticks where `now` holds (None once it does not)."""
        if not now:
            return None
        return t if since is None else since

    def _start(self, t, reason):
        self.until = t + self.config.segment
        self.reason = reason
        self.slow_since = self.pinned_since = None
        return self._count(EXPERT, reason)

    def _count(self, driver, reason):
        self.counts[driver] += 1
        return driver, reason

    def expert_fraction(self):
        n = self.counts[LEARNER] + self.counts[EXPERT]
        return self.counts[EXPERT] / n if n else 0.0
