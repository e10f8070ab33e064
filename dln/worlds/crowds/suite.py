"""Recorded-crowd suites (crowd_suites in worlds/suites/suites.yaml): a window of an ETH/UCY
recording replayed in the plaza, the robot crossing it from one side to the other.

Scenario i of a split has seed first_seed + i (the seeds block, as every suite). Its random
stream (sha256("<suite>:<seed>"), or the base suite's name for a suite with `base`) picks the
window's start, a whole annotation frame with the window inside the split's period, then the
side the robot starts on (south or north, its goal on the other), start and goal in their
margins and the start yaw. A suite with `base` takes every field of its base but its own
`mode`, and draws from the base's stream: C2 scenario i is C1 scenario i with people that react.
"""
import functools
import math
import os

from dln import REPO
from dln.worlds.crowds.constants import MODES, STEP_DIGITS, WINDOWS
from dln.worlds.crowds.recording import RecordingError, read_recording
from dln.worlds.generator.constants import SPLITS
from dln.worlds.generator.errors import ScenarioError
from dln.worlds.generator.suites_yaml import _suites_file, _suites_where, scenario_name


def crowd_suites():
    """{name: entry} of crowd_suites in suites.yaml, in file order (as written: a suite with
    `base` holds only its own fields)."""
    return {k: dict(v) for k, v in (_suites_file().get("crowd_suites") or {}).items()}


def crowd_info(name):
    """The suite's entry with its base's fields filled in: map, recording (a path relative to
    the repository), offset [dx, dy] m, mode, time_limit s, periods {split: [t0, t1]} s and a
    count for every split; ScenarioError naming the field when one is bad, KeyError when the
    suite is not a crowd suite."""
    suites = crowd_suites()
    if name not in suites:
        raise KeyError("unknown crowd suite %r (known: %s)" % (name, ", ".join(suites)))
    where = "%s: crowd_suites.%s" % (_suites_where(), name)
    info = dict(suites[name])
    draw = name
    if "base" in info:
        base = info.pop("base")
        if base not in suites or "base" in suites[base]:
            raise ScenarioError("%s.base: %r is not a crowd suite without a base" % (where, base))
        own = info
        info = dict(suites[base])
        info.update({k: v for k, v in own.items() if k not in SPLITS})
        draw = base
    info["draw_as"] = draw

    def bad(field, why):
        raise ScenarioError("%s.%s: %s" % (where, field, why))

    for key in ("map", "recording"):
        if not isinstance(info.get(key), str) or not info[key]:
            bad(key, "must be a name or a path")
    if info.get("mode") not in MODES:
        bad("mode", "must be one of %s, got %r" % (", ".join(MODES), info.get("mode")))
    off = info.get("offset")
    if not (isinstance(off, list) and len(off) == 2 and all(_num(v) for v in off)):
        bad("offset", "must be [dx, dy] in metres")
    if not (_num(info.get("time_limit")) and info["time_limit"] > 0):
        bad("time_limit", "must be a number of seconds > 0")
    periods = info.get("periods")
    if not isinstance(periods, dict):
        bad("periods", "must map each split with scenarios to [t0, t1] s of the recording")
    for split in SPLITS:
        info.setdefault(split, 0)
        if not (isinstance(info[split], int) and not isinstance(info[split], bool) and info[split] >= 0):
            bad(split, "must be an integer >= 0")
        p = periods.get(split)
        if info[split] and not (isinstance(p, list) and len(p) == 2 and all(_num(v) for v in p)
                                and p[1] - p[0] >= info["time_limit"]):
            bad("periods.%s" % split, "must be [t0, t1] s with t1 - t0 >= time_limit")
    spans = sorted((tuple(periods[s]), s) for s in SPLITS if info[s])
    for (a, sa), (b, sb) in zip(spans, spans[1:]):
        if b[0] <= a[1]:
            bad("periods", "the %s period %g-%g s overlaps the %s period %g-%g s" % (sa, a[0], a[1], sb, b[0], b[1]))
    return info


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def crowd_seeds(name, split):
    """The seeds of a split: first_seed + i, i < count."""
    if split not in SPLITS:
        raise KeyError("unknown split %r (%s)" % (split, ", ".join(SPLITS)))
    first = int(_suites_file()["seeds"][split]["first_seed"])
    return [first + i for i in range(crowd_info(name)[split])]


def seed_split(name, seed):
    """The split whose seeds hold `seed`; ScenarioError when none does."""
    for split in SPLITS:
        if seed in crowd_seeds(name, split):
            return split
    ranges = ["%s %d-%d" % (s, crowd_seeds(name, s)[0], crowd_seeds(name, s)[-1]) for s in SPLITS
              if crowd_seeds(name, s)]
    raise ScenarioError("%s seed %d: not a seed of any split (%s); the seed picks the split's window"
                        % (name, seed, ", ".join(ranges)))


def recording_of(info):
    """The suite's Recording (the path relative to the repository); ScenarioError if bad."""
    path = info["recording"]
    full = path if os.path.isabs(path) else os.path.join(REPO, path)
    try:
        return read_recording(full)
    except RecordingError as e:
        raise ScenarioError(str(e)) from None


def window(name, seed):
    """(t0, t1) s of the recording that scenario `seed` of the suite replays: its start is a
    whole annotation step after the recording's start, and the window lies in its split's
    period."""
    return _draw(name, seed)[0]


@functools.lru_cache(maxsize=256)
def _draw(name, seed):
    """((t0, t1), start [x, y, yaw], goal [x, y], people) of (suite, seed)."""
    import dln.worlds.crowds.placement as placement
    from dln.worlds.generator.rng import stable_rng
    info = crowd_info(name)
    seed = int(seed)
    split = seed_split(name, seed)
    rec = recording_of(info)
    rng = stable_rng(info["draw_as"], seed)
    lo, hi = (float(v) for v in info["periods"][split])
    T = float(info["time_limit"])
    k_lo = math.ceil((lo - rec.start) / rec.step - 1e-9)
    k_hi = math.floor((hi - T - rec.start) / rec.step + 1e-9)
    if k_hi < k_lo:
        raise ScenarioError("%s %s: no window of %g s in the period %g-%g s of %s"
                            % (name, split, T, lo, hi, info["recording"]))
    for _ in range(WINDOWS):
        k = int(rng.integers(k_lo, k_hi + 1))
        t0 = round(rec.start + k * rec.step, STEP_DIGITS)
        people = placement.window_people(rec, t0, t0 + T, info["offset"])
        placed = placement.start_and_goal(info["map"], people, rng)
        if placed is not None:
            return (t0, round(t0 + T, STEP_DIGITS)), placed[0], placed[1], people
    raise ScenarioError("%s seed %d: no start and goal clear of the people in %d windows" % (name, seed, WINDOWS))


def crowd_scenario(suite, seed, name=None):
    """The scenario of (suite, seed), named `name` if given: a dict in the scenario schema with
    `recorded_mode` and one `trajectory` person per pedestrian of the window."""
    info = crowd_info(suite)
    (_t0, _t1), start, goal, people = _draw(suite, int(seed))
    scn = {}
    if name:
        scn["name"] = name
    scn.update({"suite": suite, "map": info["map"], "seed": int(seed), "time_limit": float(info["time_limit"]),
                "start": list(start), "goal": list(goal), "recorded_mode": info["mode"], "obstacles": [],
                "people": [{"trajectory": [list(s) for s in p]} for p in people]})
    return scn


def generate_crowd_suite(name, split, limit=None):
    """The scenarios of a split (the first `limit`), named <suite>_<split>_<index:05d>."""
    seeds = crowd_seeds(name, split)[:limit]
    return [crowd_scenario(name, s, scenario_name(name, split, i)) for i, s in enumerate(seeds)]

