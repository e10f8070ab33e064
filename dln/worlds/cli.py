"""Command line of the scenario tools (run through scripts/scenarios).

    scenarios list
    scenarios generate --suite E4 --split test [--out DIR] [--limit N]   (split: train, test, val)
    scenarios generate --suite B --split val [--size 20x15]   (a building suite: maps beside the scenarios)
    scenarios generate --suite C1 --split val                 (a recorded-crowd suite: C1 replay, C2 react)
    scenarios render SCENARIO.yaml [--out FILE.png]

Exit status: 0, 1 for a bad scenario file or suite, 2 for bad usage or a building size or
seed in which nothing fits (one line on stderr; nothing is written).
"""
import argparse
import os
import re
import sys
import time

from dln.worlds import buildings
from dln.worlds import crowds
from dln.worlds import generator

PROG = "scenarios"


def _rel(path):
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return rel if not rel.startswith("..") else path


def cmd_list(args):
    s = generator.suites()
    print("%-5s %-6s %4s %4s %4s %6s %5s %4s  %s" % ("suite", "map", "G", "SP", "MP", "train",
                                                       "test", "val", "seeds"))

    def seed_ranges(name):
        seeds = []
        for split in generator.SPLITS:
            split_seeds = generator.suite_seeds(name, split)
            if split_seeds:
                seeds.append("%s %d-%d" % (split, split_seeds[0], split_seeds[-1]))
        return ", ".join(seeds)

    for name in s:
        v = generator.suite_info(name)
        print("%-5s %-6s %4d %4d %4d %6d %5d %4d  %s" % (
            name, v["map"], v["obstacles"], v["static_people"], v["moving_people"],
            v["train"], v["test"], v["val"], seed_ranges(name)))
    print("total: %d train, %d test, %d val scenarios" % tuple(
        sum(generator.suite_info(n)[split] for n in s) for split in ("train", "test", "val")))
    for name, v in generator.recovery_suites().items():
        train = generator.suite_seeds(name, "train")
        print("recovery suite %s (not in Table I, training only): %s layouts, start next to an obstacle; "
              "%d train scenarios, seeds %d-%d" % (name, v["base"], len(train), train[0], train[-1]))
    for name in generator.validation_suites():
        v = generator.suite_info(name)
        print("validation suite %s (not in Table I, tuning and choosing only): map %s, %d obstacles, "
              "%d standing, %d walking; %d val scenarios, seeds %s"
              % (name, v["map"], v["obstacles"], v["static_people"], v["moving_people"], v["val"],
                 seed_ranges(name).replace("val ", "")))
    for name in buildings.building_suites():
        print(_building_line(name))
    for name in crowds.crowd_suites():
        print(_crowd_line(name))
    return 0


def _crowd_line(name):
    """One line of `list` for a recorded-crowd suite."""
    v = crowds.crowd_info(name)
    splits = []
    for split in generator.SPLITS:
        seeds = crowds.crowd_seeds(name, split)
        if seeds:
            a, b = v["periods"][split]
            splits.append("%d %s (seeds %d-%d, windows in %g-%g s)" % (len(seeds), split, seeds[0], seeds[-1], a, b))
    base = "" if v["draw_as"] == name else ", the scenarios of %s" % v["draw_as"]
    return ("crowd suite %s (not in Table I, recorded pedestrians): map %s, %s, people %s, %g s windows%s; %s"
            % (name, v["map"], os.path.basename(v["recording"]), v["mode"], v["time_limit"], base, ", ".join(splits)))


def _building_line(name):
    """One line of `list` for a building suite."""
    v = buildings.building_info(name)
    splits = []
    for split in generator.SPLITS:
        seeds = buildings.building_seeds(name, split)
        if seeds:
            splits.append("%d %s in %d buildings (seeds %d-%d, buildings %d-%d)" % (
                len(seeds), split, -(-len(seeds) // v["per_building"]), seeds[0], seeds[-1],
                buildings.building_seed(name, split, 0), buildings.building_seed(name, split, len(seeds) - 1)))
    return ("building suite %s (not in Table I, generated buildings): %g x %g m, %d scenarios a building, "
            "%d obstacles, %d standing, %d in doorways, %d in corridors, %d walking, %d pacing; %s"
            % (name, v["size"][0], v["size"][1], v["per_building"], v["obstacles"], v["static_people"],
               v["door_people"], v["corridor_people"], v["moving_people"], v["pacing_people"], ", ".join(splits)))


def _size(text):
    """--size WxH (metres, e.g. 20x15) as two floats; BuildingError naming the text otherwise."""
    m = re.fullmatch(r"\s*([^x\s]+)\s*[xX]\s*([^x\s]+?)\s*m?\s*", text)
    try:
        return float(m.group(1)), float(m.group(2))
    except (AttributeError, ValueError):
        raise buildings.BuildingError("building size %r: expected WIDTHxHEIGHT in metres, e.g. 20x15" % text) from None


def _generate_buildings(suite, args):
    """generate for a building suite: everything drawn in memory first, then written."""
    out = args.out or os.path.join(generator.GENERATED_DIR, "%s_%s" % (suite, args.split))
    size = _size(args.size) if args.size is not None else None
    limit = max(args.limit, 0) if args.limit is not None else None
    t0 = time.time()
    built, scns = buildings.generate_building_suite(suite, args.split, size=size, limit=limit)
    if not scns:
        print("%s %s: no scenarios (suites.yaml lists %d)"
              % (suite, args.split, buildings.building_info(suite)[args.split]))
        return 0
    buildings.write_building_suite(built, scns, out)
    b = next(iter(built.values()))
    print("%s %s: wrote %d scenarios in %d building%s of %g x %g m (seeds %d-%d, maps in %s) to %s in %.1f s"
          % (suite, args.split, len(scns), len(built), "" if len(built) == 1 else "s", b.size[0], b.size[1],
             scns[0]["seed"], scns[-1]["seed"],
             _rel(os.path.join(out, buildings.MAPS_SUBDIR)), _rel(out), time.time() - t0))
    return 0


def cmd_generate(args):
    if args.suite in buildings.building_suites():
        return _generate_buildings(args.suite, args)
    if args.size is not None:
        print("%s: error: --size: only building suites have a size (%s), not %r"
              % (PROG, ", ".join(buildings.building_suites()), args.suite), file=sys.stderr)
        return 2
    known = list(generator.suites()) + list(generator.recovery_suites()) + list(generator.validation_suites()) \
        + list(buildings.building_suites()) + list(crowds.crowd_suites())
    if args.suite == "all":     # Table I, and the validation suites for the val split
        names = list(generator.suites())
        if args.split == "val":
            names += list(generator.validation_suites())
    else:
        names = [args.suite]
    for suite in names:
        if suite not in known:
            print("%s: error: unknown suite %r (known: %s, all)"
                  % (PROG, suite, ", ".join(known)), file=sys.stderr)
            return 1
    for suite in names:
        out = args.out or os.path.join(generator.GENERATED_DIR, "%s_%s" % (suite, args.split))
        if args.out and len(names) > 1:
            out = os.path.join(args.out, "%s_%s" % (suite, args.split))
        seeds = generator.suite_seeds(suite, args.split)
        if args.limit is not None:
            seeds = seeds[:max(args.limit, 0)]
        if not seeds:
            print("%s %s: no scenarios (suites.yaml lists %d)"
                  % (suite, args.split, generator.suite_info(suite)[args.split]))
            continue
        t0 = time.time()
        scns = generator.generate_suite(suite, args.split, limit=len(seeds))
        generator.write_scenarios(scns, out)
        if suite in crowds.crowd_suites():
            windows = [crowds.window(suite, s["seed"]) for s in scns]
            print("%s %s: wrote %d scenarios (seeds %d-%d, map %s, %s people, windows in %g-%g s of %s) to %s in %.1f s"
                  % (suite, args.split, len(scns), seeds[0], seeds[-1], generator.suite_info(suite)["map"],
                     scns[0]["recorded_mode"], min(w[0] for w in windows), max(w[1] for w in windows),
                     os.path.basename(generator.suite_info(suite)["recording"]), _rel(out), time.time() - t0))
            continue
        print("%s %s: wrote %d scenarios (seeds %d-%d, map %s) to %s in %.1f s"
              % (suite, args.split, len(scns), seeds[0], seeds[-1],
                 generator.suite_info(suite)["map"], _rel(out), time.time() - t0))
    return 0


def cmd_render(args):
    from dln.worlds import map_search
    scn = generator.load_scenario(args.scenario)   # its map found, as the sim finds it
    scn = dict(scn, map=map_search.resolve_map(scn["map"], args.scenario, map_search.search_dirs()))
    from dln.worlds import render      # matplotlib only when rendering
    out = args.out or os.path.splitext(args.scenario)[0] + ".png"
    d = os.path.dirname(out)
    if d:
        os.makedirs(d, exist_ok=True)
    render.render_scenario(scn, out)
    print("rendered %s -> %s" % (_rel(args.scenario), _rel(out)))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog=PROG, description="Scenario suites of deep_local_nav "
                                 "(paper Table I, plus validation splits and suites): list, "
                                 "generate, render.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("list", help="print the suites with their counts and seeds")
    p.set_defaults(fn=cmd_list)
    p = sub.add_parser("generate", help="write one YAML per scenario of a suite's split")
    p.add_argument("--suite", required=True, help="E1..E7, R4, V7, B (generated buildings), C1, C2 (recorded "
                   "crowds), or all (E1..E7; with --split val also V7)")
    p.add_argument("--split", required=True, choices=generator.SPLITS,
                   help="train, test (Table I's counts) or val (tuning and choosing only)")
    p.add_argument("--out", help="output folder (default worlds/generated/<suite>_<split>/)")
    p.add_argument("--limit", type=int, help="only the first N scenarios")
    p.add_argument("--size", help="building suites: WIDTHxHEIGHT of every building in metres (default: "
                   "the suite's, e.g. 20x15)")
    p.set_defaults(fn=cmd_generate)
    p = sub.add_parser("render", help="draw a scenario file to a PNG")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", help="PNG to write (default: the scenario path with .png)")
    p.set_defaults(fn=cmd_render)
    args = ap.parse_args(argv)
    try:
        return args.fn(args)
    except buildings.BuildingError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 2
    except generator.ScenarioError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 1
    except OSError as e:
        print("%s: error: %s: %s" % (PROG, getattr(e, "filename", "") or "", e.strerror or e),
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
