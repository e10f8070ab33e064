"""worlds/suites/suites.yaml: the suites of Table I, the recovery and validation suites, and the
seeds of every split."""
import functools
import os

import yaml

from dln import REPO
from dln.worlds.generator.constants import SPLITS, SUITES_FILE, SUITES_VERSION
from dln.worlds.generator.errors import ScenarioError


@functools.lru_cache(maxsize=None)
def _suites_file():
    with open(SUITES_FILE) as f:
        data = yaml.safe_load(f)
    _check_suites_file(data)
    return data


def _suites_where():
    rel = os.path.relpath(SUITES_FILE, REPO)
    return SUITES_FILE if rel.startswith("..") else rel


def _check_suites_file(data):
    """The seeds block and every suite's split counts (the building suites' too: their other
    fields are dln.worlds.buildings' to check); the splits of a suite must never share a seed.
    ScenarioError naming the file and field otherwise."""
    where = _suites_where()

    def bad(field, why):
        raise ScenarioError("%s: %s: %s" % (where, field, why))

    def count(v):
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    if not isinstance(data, dict) or not isinstance(data.get("suites"), dict):
        bad("suites", "missing or not a mapping")
    if data.get("version") != SUITES_VERSION:
        bad("version", "%r: this generator makes the scenarios of suites version %d (docs/scenarios.md)"
            % (data.get("version"), SUITES_VERSION))
    seeds = data.get("seeds")
    if not isinstance(seeds, dict):
        bad("seeds", "missing or not a mapping")
    for split in SPLITS:
        entry = seeds.get(split)
        first = entry.get("first_seed") if isinstance(entry, dict) else None
        if not count(first):
            bad("seeds.%s.first_seed" % split, "must be an integer >= 0")
    blocks = [("suites", data["suites"])]
    for block in ("recovery_suites", "validation_suites", "building_suites", "crowd_suites"):
        v = data.get(block)
        if v is not None and not isinstance(v, dict):
            bad(block, "must be a mapping")
        blocks.append((block, v or {}))
    seen = {}
    for block, entries in blocks:
        for name, v in entries.items():
            if name in seen:
                bad("%s.%s" % (block, name), "suite already defined in %s" % seen[name])
            seen[name] = block
            if not isinstance(v, dict):
                bad("%s.%s" % (block, name), "must be a mapping")
            ranges = []
            for split in SPLITS:
                n = v.get(split, 0)
                if not count(n):
                    bad("%s.%s.%s" % (block, name, split), "must be an integer >= 0")
                first = int(seeds[split]["first_seed"])
                for other, a, b in ranges:
                    if n and a < first + n and first < b:
                        bad("%s.%s.%s" % (block, name, split), "seeds %d-%d overlap the %s seeds %d-%d"
                            % (first, first + n - 1, other, a, b - 1))
                if n:
                    ranges.append((split, first, first + n))


def suites():
    """{name: {map, obstacles, static_people, moving_people, train, test}} in file order:
    the paper's Table I."""
    return {k: dict(v) for k, v in _suites_file()["suites"].items()}


def recovery_suites():
    """Training-only suites that are not in the paper (docs/scenarios.md): a base suite's
    layout with the robot starting close to an obstacle and facing it."""
    return {k: dict(v) for k, v in (_suites_file().get("recovery_suites") or {}).items()}


def validation_suites():
    """Suites that are not in the paper and have only a val split (docs/scenarios.md): V7,
    E7's counts on the office map, for tuning planners and controllers and for choosing
    learned policies; nothing is trained or reported on them."""
    return {k: dict(v) for k, v in (_suites_file().get("validation_suites") or {}).items()}


def crowd_suite_names():
    """The names of crowd_suites in suites.yaml (dln.worlds.crowds reads their entries)."""
    return list(_suites_file().get("crowd_suites") or {})


def suite_info(suite):
    """The suite's entry, with a count for every split (0 when the file gives none); a
    recovery suite gets its base suite's counts and map, plus its own split counts and
    ``start: near_obstacle``; a crowd suite's is dln.worlds.crowds.crowd_info's."""
    s = suites()
    v = validation_suites()
    if suite in s:
        info = s[suite]
    elif suite in v:
        info = v[suite]
    elif suite in crowd_suite_names():
        from dln.worlds.crowds import crowd_info
        info = crowd_info(suite)
    else:
        r = recovery_suites()
        if suite not in r:
            raise KeyError("unknown suite %r (known: %s)"
                           % (suite, ", ".join(list(s) + list(r) + list(v) + crowd_suite_names())))
        base = r[suite]["base"]
        if base not in s:
            raise KeyError("recovery suite %r: unknown base suite %r" % (suite, base))
        info = dict(s[base])
        info.update({split: 0 for split in SPLITS})     # the base suite's splits are not its own
        info.update(r[suite])
        info["start"] = "near_obstacle"
    for split in SPLITS:
        info.setdefault(split, 0)
    return info


def suite_seeds(suite, split):
    """The seeds of a split of a suite: first_seed + i, i < count (suites.yaml's seeds
    block: train 0.., test 100000.., val 200000..)."""
    if split not in SPLITS:
        raise KeyError("unknown split %r (%s)" % (split, ", ".join(SPLITS)))
    first = int(_suites_file()["seeds"][split]["first_seed"])
    return [first + i for i in range(int(suite_info(suite)[split]))]


def scenario_name(suite, split, index):
    """<suite>_<split>_<index:05d>, e.g. E4_val_00003 (seed 200003)."""
    return "%s_%s_%05d" % (suite, split, index)
