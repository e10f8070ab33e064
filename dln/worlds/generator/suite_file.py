"""worlds/suites/suites.yaml: the suites of Table I, the recovery and validation suites, and the
seeds of every split."""
from dln.worlds.generator.constants import SPLITS
from dln.worlds.generator.suites_yaml import _check_suites_file, _suites_file, _suites_where, scenario_name  # noqa: F401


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


