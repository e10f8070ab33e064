"""Reading and checking worlds/suites/suites.yaml, and the scenario names: the part of the suite
file that dln.worlds.crowds shares with the generator (neither imports the other through it)."""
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


def scenario_name(suite, split, index):
    """<suite>_<split>_<index:05d>, e.g. E4_val_00003 (seed 200003)."""
    return "%s_%s_%05d" % (suite, split, index)
