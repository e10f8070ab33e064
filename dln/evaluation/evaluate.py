"""scripts/evaluate: the paper's Table II on our world (section V), resumable.

Runs the test scenarios of E4 (100), E5 (100), E6 (50) and E7 (50) for navstack, gc, tc and
proposed through the whole ROS stack in lockstep, with parallel workers that each own a ROS
master and nodes (dln/ros/episode_worker.py), on the engine of dln/episodes (a local Dask
cluster by default, or one across hosts: docs/cluster.md); one stack per worker and
(method, map). With
--scenario-dir, every scenario of a folder instead, on any map_server map it names (found
beside the scenario, then in --map-dir, $DLN_MAP_DIR and worlds/maps: dln/worlds/map_search.py).
Every episode's bag is scored by the referee (dln/evaluation/referee.py) into OUT/episodes.csv
(resumable: finished (method, scenario) pairs are skipped; a torn last row, or a row whose
bag is missing or unreadable, is dropped and its episode runs again; duplicate rows collapse
to the newest valid one; the column `attempts` is 2 for a retried episode); its column
`failure` holds the global planner's reason when it gave up on the goal (the episode is then
ended at once and counts as not reached), and `clock` whether the simulator ran in lockstep
or free. --methods external runs your own controller command (--controller-cmd;
dln/ros/external_controller.py, docs/external_controller.md). At the end it writes
OUT/summary.csv (method, suite, episodes, running_time_min, distance_m, linear_vel_mps,
rg_pct, failures, c, pc, ps), OUT/table.md laid out like Table II, bar plots per metric
(OUT/bars.png), sample trajectories per suite (OUT/trajectories_SUITE.png) and the proposed
policy's attention over time for one episode (OUT/attention.png), and beside Table II the
social-navigation metrics per method and suite (referee.aggregate_extended: SPL, path
efficiency, stalled time, closest person, time to collision, jerk, intimate and personal
space, outcome classes) in OUT/summary_extended.csv and OUT/table_extended.md.

Lockstep episodes repeat bit for bit: with --rerun N the first N episodes of each method run
again afterwards (OUT/rerun/), each rerun's trace (referee column trace_sha:
dln/evaluation/determinism.py) is compared with its row's, every episode whose rerun
differs is named with its first differing tick, OUT/rerun/determinism.csv lists them all,
and the exit status is 3 when any differs.
"""
import argparse
import csv
import functools
import io
import os
import sys
import time

from dln import REPO
from dln.episodes import controller as external_controller
from dln.episodes import engine as E
from dln.episodes import options as O
from dln.episodes.tasks import StackSpec, error_line, read_index
from dln.evaluation import referee

SUITES = ["E4", "E5", "E6", "E7"]
METHODS = ["navstack", "expert", "gc", "tc", "proposed", external_controller.METHOD]
CLASSICAL = ("navstack", "expert")  # navstack_node's two modes; the others are learned policies
NO_MODEL = CLASSICAL + (external_controller.METHOD,)   # the user's own controller (--controller-cmd) has none
TITLES = {"navstack": "Nav. Stack", "expert": "Expert", "gc": "GC", "tc": "TC", "proposed": "Proposed",
          external_controller.METHOD: "External"}
FIELDS = (["method", "suite", "name", "scenario", "bag", "wall_s", "error", "failure", "attempts", "clock"]
          + referee.EPISODE_FIELDS)
SUMMARY = ["method", "suite", "episodes", "running_time_min", "distance_m", "linear_vel_mps", "rg_pct", "failures",
           "c", "pc", "ps"]
SUMMARY_EXTENDED = ["method", "suite"] + referee.EXTENDED_FIELDS


class InputError(Exception):
    """A scenario that cannot be run; str() is one line naming the file. main exits 2."""


def scenario_map(path, scn, map_dirs):
    """The map YAML of a scenario file (dln/worlds/map_search.py); InputError naming the
    file, the field map and the places searched when it is nowhere."""
    from dln.worlds import map_search
    try:
        map_yaml = map_search.resolve_map(scn.get("map", "foyer"), path, map_dirs)
    except map_search.MapNotFound as e:
        raise InputError(str(e)) from None
    problem = map_problem(map_yaml)
    if problem:
        raise InputError(f"{path}: map: {problem}")
    return map_yaml


@functools.lru_cache(maxsize=None)
def map_problem(map_yaml):
    """Why no episode can run on a map (unreadable, no free cell), in one line, or None;
    once per map (the simulator would wait for it forever)."""
    from dln.worlds.generator import ScenarioError, load_map
    try:
        load_map(map_yaml)
    except ScenarioError as e:
        return str(e)
    return None


def read_scenario(path):
    """A scenario file's YAML; InputError (one line) when it is unreadable, not UTF-8 or
    not YAML."""
    import yaml
    from dln.worlds import generator
    try:
        return yaml.safe_load(generator.read_text(path))
    except generator.ScenarioError as e:
        raise InputError(str(e)) from None
    except (OSError, yaml.YAMLError) as e:
        raise InputError(f"{path}: cannot read: {str(e).splitlines()[0]}") from None


def scenario_tasks(args, out):
    """(suite, name, path, map YAML) of every scenario to run; InputError on a bad one."""
    from dln.worlds import generator
    tasks = []
    if args.scenario_dir:
        for f in sorted(f for f in os.listdir(args.scenario_dir) if f.endswith(".yaml")):
            path = os.path.join(os.path.abspath(args.scenario_dir), f)
            scn = read_scenario(path)
            if not isinstance(scn, dict):
                raise InputError(f"{path}: not a scenario (a YAML mapping)")
            if "image" in scn and "resolution" in scn and "goal" not in scn:
                continue  # a map beside the scenarios that name it
            tasks.append((scn.get("suite", "custom"), os.path.splitext(f)[0], path,
                          scenario_map(path, scn, args.map_dirs)))
            if args.limit and len(tasks) == args.limit:
                break
        return tasks
    for suite in args.suites.split(","):
        seeds = generator.suite_seeds(suite, args.split)
        if not seeds:
            raise InputError(f"suite {suite} has no {args.split} scenarios (--split)")
        if args.limit:
            seeds = seeds[:args.limit]
        for i, seed in enumerate(seeds):
            name = generator.scenario_name(suite, args.split, i)
            path = os.path.join(out, "scenarios", name + ".yaml")
            if not os.path.exists(path):
                os.makedirs(os.path.dirname(path), exist_ok=True)
                generator.write_scenario(generator.generate(suite, seed, name=name), path)
            tasks.append((suite, name, path, scenario_map(path, read_scenario(path), args.map_dirs)))
    return tasks


# ----------------------------------------------------------------------------- episodes.csv

def csv_records(text):
    """The CSV records of `text` as (number of the record's first line, fields); blank
    lines left out."""
    reader = csv.reader(io.StringIO(text, newline=""))
    records, line = [], 1
    for fields in reader:
        if fields:
            records.append((line, fields))
        line = reader.line_num + 1
    return records


def parse_index(text):
    """(rows, notes, clean) of episodes.csv's text. rows: dicts of FIELDS (a column the
    file's header lacks is empty). A last row cut short (no newline at the end, or other
    than the header's number of fields) is dropped, and so is any other row that does not
    have the header's number of fields; notes: one line for each. clean: nothing was
    dropped and the header is today's (else the file is to be rewritten)."""
    records = csv_records(text)
    notes = []
    if records and not text.endswith("\n"):  # a crash in the middle of the last write
        notes.append(f"evaluate: episodes.csv: dropped a torn last row (line {records[-1][0]}); "
                     "that episode runs again")
        records.pop()
    if not records:
        return [], notes, not text
    header, rows = records[0][1], []
    for n, (line, fields) in enumerate(records[1:], 2):
        if len(fields) == len(header):
            rows.append({**dict.fromkeys(FIELDS, ""), **dict(zip(header, fields))})
        else:
            what = "a torn last row" if n == len(records) else "a malformed row"
            notes.append(f"evaluate: episodes.csv: dropped {what} (line {line}); that episode runs again")
    return rows, notes, not notes and header == FIELDS


def read_index_text(path):
    """episodes.csv's text; "" when there is none yet. A byte that is not UTF-8 becomes
    U+FFFD, so that its row can still be parsed (and rewritten)."""
    try:
        with open(path, "rb") as f:
            return f.read().decode("utf-8", errors="replace")
    except FileNotFoundError:
        return ""


def write_index(path, rows):
    """Replaces episodes.csv by today's header and `rows`, atomically (a temporary file
    fsynced, then renamed over it), so that a crash leaves the old file or the new one."""
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class RowWriter:
    """Appends rows of FIELDS to an open episodes.csv, each whole: formatted first, written
    in one call, flushed and fsynced, so that a crash can tear only the last row."""

    def __init__(self, f):
        self.f = f

    def writerow(self, row):
        self.write(lambda w: w.writerow(row))

    def writeheader(self):
        self.write(lambda w: w.writeheader())

    def write(self, fill):
        buf = io.StringIO()
        fill(csv.DictWriter(buf, fieldnames=FIELDS, extrasaction="ignore"))
        self.f.write(buf.getvalue())
        self.f.flush()
        os.fsync(self.f.fileno())


def open_index(path, rows):
    """episodes.csv opened for appending rows of FIELDS, and its writer (a RowWriter). An
    index whose header is not today's (written before a column was added) is rewritten with
    today's header and `rows` first (that column empty)."""
    header = None
    if os.path.exists(path):
        with open(path, newline="") as f:
            header = next(csv.reader(f), None)
    if header is not None and header != FIELDS:
        write_index(path, rows)
        header = FIELDS
    index = open(path, "a", newline="")
    writer = RowWriter(index)
    if header is None:
        writer.writeheader()
    return index, writer


def bag_problem(path):
    """Why rosbag cannot read the bag at `path` ("missing", "unreadable: ..."), or None."""
    if not path or not os.path.isfile(path):
        return "missing"
    import rosbag
    try:
        with rosbag.Bag(path):  # reads the header and the index: fails on a bag cut short or never closed
            return None
    except Exception as e:  # noqa: BLE001 - rosbag raises many kinds (its own, struct, OSError)
        return "unreadable: " + (str(e).splitlines() or [type(e).__name__])[0]


def newest_rows(rows):
    """One row per (method, name): the last without an error, else the last; in file order."""
    best = {}
    for i, r in enumerate(rows):
        key = (r["method"], r["name"])
        if key not in best or not r["error"] or rows[best[key]]["error"]:
            best[key] = i
    return [rows[i] for i in sorted(best.values())]


def plan_resume(rows, methods, scenarios, check_bag=bag_problem):
    """(rows to keep, todo, notes) for a run of `methods` x `scenarios` (tuples of scenario_tasks)
    over the rows of its episodes.csv. Duplicate (method, name) rows collapse to the newest
    valid one (newest_rows). A pair of this run is done when its row has no error and a bag
    that check_bag finds no problem with; otherwise its row goes and it is in todo (method,
    scenario), to run again. Rows of other pairs are kept."""
    kept = newest_rows(rows)
    notes = []
    if len(kept) < len(rows):
        notes.append(f"evaluate: episodes.csv: dropped {len(rows) - len(kept)} duplicate rows "
                     "(the newest valid row of each method and scenario is kept)")
    wanted = {(m, s[1]) for m in methods for s in scenarios}
    keep, done = [], set()
    for r in kept:
        key = (r["method"], r["name"])
        if key in wanted:
            if r["error"]:  # it could not be run: it runs again
                continue
            why = check_bag(r["bag"])
            if why:
                notes.append(f"evaluate: episodes.csv: {r['method']} {r['name']}: bag {r['bag']} is {why}; "
                             "that episode runs again")
                continue
            done.add(key)
        keep.append(r)
    todo = [(m, s) for m in methods for s in scenarios if (m, s[1]) not in done]
    return keep, todo, notes


def resume(path, methods, scenarios, check_bag=bag_problem, log=print):
    """Reads episodes.csv at `path`, repairs it (plan_resume; the file is rewritten
    atomically when anything is dropped or its header is old) and returns (rows kept, todo);
    each repair is logged in one line."""
    rows, notes, clean = parse_index(read_index_text(path))
    keep, todo, more = plan_resume(rows, methods, scenarios, check_bag)
    for line in notes + more:
        log(line)
    if not clean or len(keep) < len(rows):
        write_index(path, keep)
    return keep, todo


def episode_row(method, task, result, attempts):
    """The episodes.csv row of an episode's last attempt (result: the worker's answer)."""
    row = {"method": method, "suite": task["suite"], "name": task["name"], "scenario": task["scenario"],
           "bag": task["bag"], "wall_s": result.get("wall_s", ""), "error": result.get("error", ""),
           "failure": result.get("failure", ""), "attempts": attempts, "clock": result.get("clock", "")}
    if result.get("ok"):
        row.update({k: result.get(k, "") for k in referee.EPISODE_FIELDS})
    return row


def episode_handler(method, writer, done, log):
    """The engine's handle for one method: an episode that errs is retried once (logged in one
    line naming method, scenario and error), then recorded with its error; every recorded
    row says how many attempts it took. An episode whose external controller failed is
    recorded as it is (outcome "controller failed"), with one line. done() is called after
    each row."""
    retried = set()

    def handle(task, result):
        if not result.get("ok") and task["name"] not in retried:
            retried.add(task["name"])
            log(f"evaluate: retrying {method} {task['name']}: {error_line(result)}")
            return [task]
        if result.get("outcome") == external_controller.OUTCOME:   # the run goes on; the worker restarts
            log(f"evaluate: {method} {task['name']}: {external_controller.OUTCOME}: {result.get('failure', '')}")
        writer.writerow(episode_row(method, task, result, 2 if task["name"] in retried else 1))
        done()
        return None
    return handle


def stack_spec(method, map_name, map_yaml, first_scenario, args, prefix=""):
    """The stack that runs `method` on one map (map_yaml; prefix and map_name name its workers)."""
    extra = ["--controller", "navstack" if method in CLASSICAL else method, "--map", map_yaml]
    for d in args.map_dirs:
        extra += ["--map-dir", d]
    if args.models and method not in NO_MODEL:
        extra += ["--model-dir", os.path.join(os.path.abspath(args.models), method)]
    extra += O.as_argv("--planner-param", args.planner_params) + O.as_argv("--navstack-param", args.navstack_params)
    if method == external_controller.METHOD:
        extra += external_controller.worker_args(args)
    return StackSpec(f"{prefix}{method}_{map_name}", first_scenario, args.episode_timeout, args.episode_timeout + 30.0,
                     tuple(extra))


def run_group(method, map_name, map_yaml, tasks, args, writer, bar, engine, prefix=""):
    """Runs `tasks` (dicts) of one method on one map on the engine, each episode's row
    written as it ends (episode_handler)."""
    handle = episode_handler(method, writer, lambda: bar.update(1), lambda line: bar.write(line, file=sys.stderr))
    engine.run(stack_spec(method, map_name, map_yaml, tasks[0]["scenario"], args, prefix), tasks, handle)


def summarise(rows, methods, suites, aggregate):
    """One row per (suite, method) that has episodes without an error: aggregate(those rows)."""
    summary = []
    for suite in suites:
        for method in methods:
            rs = [r for r in rows if r["method"] == method and r["suite"] == suite and not r["error"]]
            if rs:
                summary.append(dict(method=method, suite=suite, **aggregate(rs)))
    return summary


def write_csv(path, fields, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def write_summary(rows, out, methods, suites):
    summary = summarise(rows, methods, suites, referee.aggregate)
    write_csv(os.path.join(out, "summary.csv"), SUMMARY, summary)
    lines = ["| Env. | Method | Running time (min) | Distance (m) | Linear vel. (m/s) | RG (%) | F | C | PC | PS |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(f"| {s['suite']} ({s['episodes']}) | {TITLES.get(s['method'], s['method'])} | "
                     f"{s['running_time_min']:.2f} | {s['distance_m']:.1f} | {s['linear_vel_mps']:.3f} | "
                     f"{s['rg_pct']:.1f} | {s['failures']}/{s['episodes']} | {s['c']} | {s['pc']} | {s['ps']} |")
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    write_comparison(summary, out)
    return summary


def write_summary_extended(rows, out, methods, suites):
    """OUT/summary_extended.csv (SUMMARY_EXTENDED) and OUT/table_extended.md: the
    social-navigation metrics (referee.aggregate_extended, docs/metrics.md) of each method and
    suite, over the same episodes as Table II (rows without an error). Returns the rows."""
    summary = summarise(rows, methods, suites, referee.aggregate_extended)
    write_csv(os.path.join(out, "summary_extended.csv"), SUMMARY_EXTENDED, summary)

    def cell(value, fmt):
        return "—" if value in (None, "") else format(value, fmt)

    lines = ["| Env. | Method | SPL | Path eff. | Stalled (s) | Closest person (m), mean (min) "
             "| Min. TTC (s), median (n) | Jerk (m/s³) | Intimate (%) | Personal (%) "
             "| Reached / collision / timeout / tipped / aborted |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(
            f"| {s['suite']} ({s['episodes']}) | {TITLES.get(s['method'], s['method'])} | "
            f"{cell(s['spl_mean'], '.3f')} | {cell(s['path_efficiency_mean'], '.3f')} | {cell(s['stalled_s_mean'], '.1f')} | "
            f"{cell(s['min_person_m_mean'], '.2f')} ({cell(s['min_person_m_min'], '.2f')}) | "
            f"{cell(s['min_ttc_s_median'], '.2f')} ({s['ttc_episodes']}) | {cell(s['jerk_mean'], '.2f')} | "
            f"{cell(s['intimate_pct'], '.1f')} | {cell(s['personal_pct'], '.1f')} | "
            f"{s['n_reached']} / {s['n_collision']} / {s['n_timeout']} / {s['n_tipped']} / {s['n_aborted']} |")
    with open(os.path.join(out, "table_extended.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return summary


def write_comparison(summary, out):
    """comparison.md: each of our cells beside the paper's (Table II), "ours / paper". A suite
    run with fewer episodes than the paper's (--limit) is marked, since the sums (running
    time, distance, events) then cannot be compared."""
    from dln.evaluation import paper_table2
    lines = ["| Env. | Method | Running time (min) | Distance (m) | Linear vel. (m/s) | RG (%) | F | C | PC | PS |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        paper = paper_table2.paper_row(s["suite"], s["method"])
        if paper is None:
            continue
        n_paper = paper_table2.EPISODES[s["suite"]]
        env = s["suite"] if s["episodes"] == n_paper else f"{s['suite']} ({s['episodes']} of {n_paper})"
        lines.append(
            f"| {env} | {TITLES.get(s['method'], s['method'])} | {s['running_time_min']:.1f} / {paper['running_time_min']}"
            f" | {s['distance_m']:.0f} / {paper['distance_m']:.0f} | {s['linear_vel_mps']:.2f} / {paper['linear_vel_mps']}"
            f" | {s['rg_pct']:.0f} / {paper['rg_pct']} | {s['failures']} / {paper['failures']} | {s['c']} / {paper['c']}"
            f" | {s['pc']} / {paper['pc']} | {s['ps']} / {paper['ps']} |")
    with open(os.path.join(out, "comparison.md"), "w") as f:
        f.write("Ours / paper (Pokle et al. 2019, Table II).\n\n" + "\n".join(lines) + "\n")


def plots(rows, summary, out, suites, methods, map_dirs=()):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from dln.worlds import map_search, render
    metrics = [("rg_pct", "RG (%)"), ("running_time_min", "running time (min)"), ("distance_m", "distance (m)"),
               ("linear_vel_mps", "linear vel. (m/s)"), ("c", "C events"), ("pc", "PC events"), ("ps", "PS events")]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.2))
    width = 0.8 / max(1, len(methods))
    for ax, (key, label) in zip(axes, metrics):
        for j, method in enumerate(methods):
            vals = [next((s[key] for s in summary if s["suite"] == su and s["method"] == method), 0) for su in suites]
            ax.bar(np.arange(len(suites)) + j * width, vals, width, label=TITLES.get(method, method))
        ax.set_xticks(np.arange(len(suites)) + 0.4 - width / 2)
        ax.set_xticklabels(suites)
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "bars.png"), dpi=90)
    plt.close(fig)
    for suite in suites:  # the first scenario of the suite, one picture per method
        for method in methods:
            r = next((r for r in rows if r["suite"] == suite and r["method"] == method and r["bag"]
                      and os.path.exists(r["bag"]) and not r["error"]), None)
            if r is None:
                continue
            try:  # the map file itself: a user's map is not in worlds/maps
                scn = read_scenario(r["scenario"])
                scn = dict(scn, map=map_search.resolve_map(scn.get("map", "foyer"), r["scenario"], map_dirs))
            except (InputError, map_search.MapNotFound):
                continue
            render.render_episode(scn, r["bag"], os.path.join(out, f"trajectory_{suite}_{method}.png"),
                                  subtitle=f"{TITLES.get(method, method)}: {r['outcome']} in {float(r['duration_s']):.1f} s",
                                  dpi=70)
    sample = next((r for r in rows if r["method"] == "proposed" and r["bag"] and os.path.exists(r["bag"])
                   and r["outcome"] == "reached"), None)
    if sample is not None:
        import rosbag
        t, a = [], []
        with rosbag.Bag(sample["bag"]) as bag:
            for _, m, _ in bag.read_messages(topics=["/attention"]):
                t.append(m.header.stamp.to_sec())
                a.append((m.a_g, m.a_r, m.a_h, m.a_o, m.b_l, m.b_r, m.b_g))
        if t:
            t, a = np.array(t) - t[0], np.array(a)
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
            for k, n in enumerate(["a_g (plan)", "a_r (lidar)", "a_h (people)", "a_o (odom)"]):
                ax1.plot(t, a[:, k], label=n)
            for k, n in enumerate(["b_l (local plan)", "b_r (lidar)", "b_g (plan)"]):
                ax2.plot(t, a[:, 4 + k], label=n)
            ax1.set_ylabel("local planner a")
            ax2.set_ylabel("velocity controller b")
            ax2.set_xlabel("t (s)")
            ax1.legend(fontsize=7, ncol=4)
            ax2.legend(fontsize=7, ncol=3)
            ax1.set_title(f"attention over time: {sample['name']} (proposed)", fontsize=10)
            fig.tight_layout()
            fig.savefig(os.path.join(out, "attention.png"), dpi=90)
            plt.close(fig)


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/evaluate", description=__doc__.splitlines()[0])
    p.add_argument("--suites", default=",".join(SUITES))
    p.add_argument("--methods", default=",".join(m for m in METHODS if m not in ("expert", external_controller.METHOD)),
                   help="comma-separated, of " + ", ".join(METHODS) + " (default: the paper's four; expert: the "
                   "privileged demonstrator; external: your own controller, --controller-cmd)")
    p.add_argument("--split", default="test", choices=("test", "val"),
                   help="test: the paper's test scenarios (the reported results); val: the validation "
                        "scenarios (docs/scenarios.md), for tuning and choosing only")
    p.add_argument("--limit", type=int, default=0, help="only the first N scenarios of each suite")
    p.add_argument("--out", default=os.path.join(REPO, "results", "evaluation"))
    p.add_argument("--scenario-dir", default=None, help="run every scenario (*.yaml) of this folder instead of the "
                   "suites; map YAMLs in it are skipped")
    p.add_argument("--map-dir", action="append", default=[], metavar="DIR",
                   help="folder of map_server maps (YAML + image) that scenarios name, searched after the "
                   "scenario's own folder and before $DLN_MAP_DIR and worlds/maps (repeatable; DIR may be "
                   "':'-separated)")
    p.add_argument("--models", default=None, help="folder holding proposed/, gc/, tc/ policies (default: the "
                   "shipped models/), e.g. scripts/train's OUT/models")
    p.add_argument("--planner-param", action="append", default=[], metavar="NAME=VALUE",
                   help="a global_planner_node parameter for every method, e.g. obstacle_layer=false "
                        "(the paper's plan once on the static map); docs/planner.md")
    p.add_argument("--navstack-param", action="append", default=[], metavar="NAME=VALUE",
                   help="a navstack_node parameter for navstack and expert, e.g. expert/replan=false "
                        "(docs/navstack.md)")
    p.add_argument("--episode-timeout", type=float, default=300.0, help="wall seconds before a worker counts as hung")
    p.add_argument("--rerun", type=int, default=0, metavar="N",
                   help="afterwards run the first N episodes of each method again and report every one whose "
                        "trace differs (lockstep determinism; exit status 3 if any does)")
    external_controller.add_arguments(p)
    O.add_engine_args(p)
    return p.parse_args(argv)


def check_args(args):
    """The first problem with the arguments, in one line, or None; sets args.map_dirs,
    args.method_list, args.planner_params and args.navstack_params."""
    from dln.worlds import map_search
    for d in map_search.split_dirs(args.map_dir):
        if not os.path.isdir(d):
            return f"--map-dir {d}: no such folder"
    args.map_dirs = map_search.search_dirs(args.map_dir)
    args.method_list = [m for m in args.methods.split(",") if m]
    for m in args.method_list:
        if m not in METHODS:
            return f"--methods: unknown method {m!r} (expected {', '.join(METHODS)})"
    problem = external_controller.arguments_problem(args, args.method_list)
    if problem:
        return problem
    problem = O.options_problem(args, "--planner-param", "--navstack-param")
    if problem:
        return problem
    if args.rerun < 0:
        return f"--rerun {args.rerun}: expected N >= 0"
    if args.scenario_dir and not os.path.isdir(args.scenario_dir):
        return f"{args.scenario_dir}: no such folder"
    if args.models:
        from dln.learning import policy as P
        for m in args.method_list:
            if m not in NO_MODEL:
                try:
                    P.read_card(os.path.join(args.models, m))
                except P.ModelError as e:
                    return f"--models: {e}"
    return None


def task_groups(todo, out):
    """({(method, map YAML): [task dicts]}, {map YAML: the short name its workers are named by})."""
    groups, map_names = {}, {}
    for method, (suite, name, path, map_yaml) in todo:
        groups.setdefault((method, map_yaml), []).append(
            {"name": name, "suite": suite, "scenario": path, "method": "baseline" if method == "navstack" else method,
             "bag": os.path.join(out, "bags", f"{name}_{method}.bag")})
        if map_yaml not in map_names:  # the map's file name; two maps of one name are told apart
            stem = os.path.splitext(os.path.basename(map_yaml))[0]
            taken = set(map_names.values())
            map_names[map_yaml] = stem if stem not in taken else next(
                f"{stem}{i}" for i in range(2, len(taken) + 3) if f"{stem}{i}" not in taken)
    return groups, map_names


def run_todo(todo, args, out, index_path, rows, engine):
    """Runs the episodes of todo on the engine, appending their rows to episodes.csv; False
    when interrupted."""
    from dln.progress import bar as progress_bar
    index, writer = open_index(index_path, rows)
    try:
        if todo:
            engine.connect()   # its problems before the progress bar
    except KeyboardInterrupt:
        index.close()
        return False
    bar = progress_bar(total=len(todo), unit="ep")
    try:
        groups, map_names = task_groups(todo, out)
        for (method, map_yaml), tasks in groups.items():
            bar.set_description(f"{method} ({map_names[map_yaml]})")
            run_group(method, map_names[map_yaml], map_yaml, tasks, args, writer, bar, engine)
    except KeyboardInterrupt:
        return False
    finally:
        bar.close()
        index.close()
    return True


class ResultList:
    """A writer of episode rows into a list (the rerun's rows go nowhere else)."""

    def __init__(self):
        self.rows = []

    def writerow(self, row):
        self.rows.append(row)


def rerun_rows(rows, methods, scenarios, n):
    """The first n rows of each method in scenario order, of this run's scenarios, that were
    scored (a trace to compare with)."""
    by_key = {(r["method"], r["name"]): r for r in rows if not r.get("error") and r.get("trace_sha")}
    picked = []
    for m in methods:
        picked += [by_key[(m, s[1])] for s in scenarios if (m, s[1]) in by_key][:n]
    return picked


def compare_reruns(originals, reruns):
    """[(method, name, trace_sha, rerun trace_sha, where)] per rerun; where is '' when the
    traces agree, else the first difference (or the rerun's error)."""
    from dln.evaluation import determinism as D
    first = {(r["method"], r["name"]): r for r in originals}
    out = []
    for r in reruns:
        o = first[(r["method"], r["name"])]
        where = ""
        if r.get("error"):
            where = "rerun failed: " + str(r["error"]).splitlines()[0]
        elif r.get("trace_sha") != o["trace_sha"]:
            try:
                where = D.first_difference(D.bag_trace(o["bag"]), D.bag_trace(r["bag"])) or "the digests differ"
            except Exception as e:  # a bag that cannot be read still leaves the digests apart
                where = f"the digests differ ({type(e).__name__} reading a bag)"
        out.append((r["method"], r["name"], o["trace_sha"], r.get("trace_sha", ""), where))
    return out


def check_reruns(rows, args, methods, scenarios, out, engine):
    """--rerun: runs the picked episodes again into OUT/rerun and reports; True when every
    rerun repeated its episode."""
    picked = rerun_rows(rows, methods, scenarios, args.rerun)
    if not picked:
        return True
    rerun_dir = os.path.join(out, "rerun")
    os.makedirs(os.path.join(rerun_dir, "bags"), exist_ok=True)
    by_name = {s[1]: s for s in scenarios}
    todo = [(r["method"], by_name[r["name"]]) for r in picked]
    from dln.progress import bar as progress_bar
    results = ResultList()
    bar = progress_bar(total=len(todo), unit="ep")
    try:
        groups, map_names = task_groups(todo, rerun_dir)
        for (method, map_yaml), tasks in groups.items():
            bar.set_description(f"rerun {method} ({map_names[map_yaml]})")
            run_group(method, map_names[map_yaml], map_yaml, tasks, args, results, bar, engine, prefix="rerun_")
    finally:
        bar.close()
    report = compare_reruns(picked, results.rows)
    with open(os.path.join(rerun_dir, "determinism.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "name", "trace_sha", "rerun_trace_sha", "difference"])
        w.writerows(report)
    differ = [r for r in report if r[4]]
    for method, name, _a, _b, where in differ:
        err(f"evaluate: rerun of {method} {name} differs: {where}")
    print(f"evaluate: determinism: {len(report) - len(differ)} of {len(report)} reruns identical "
          f"({rerun_dir}/determinism.csv)", flush=True)
    return not differ


def err(line):
    print(line, file=sys.stderr, flush=True)


def main(argv=None):
    E.interruptible()
    args = parse_args(argv)
    problem = check_args(args)
    if problem:
        err(f"evaluate: error: {problem}")
        return 2
    methods = args.method_list
    out = os.path.abspath(args.out)
    try:
        scenarios = scenario_tasks(args, out)
    except InputError as e:
        err(f"evaluate: error: {e}")
        return 2
    os.makedirs(os.path.join(out, "bags"), exist_ok=True)
    index_path = os.path.join(out, "episodes.csv")
    rows, todo = resume(index_path, methods, scenarios, log=err)
    print(f"evaluate: {len(scenarios)} scenarios x {len(methods)} methods, {len(scenarios) * len(methods) - len(todo)} "
          f"already done, {len(todo)} to run on {O.engine_text(args)} -> {out}", flush=True)
    try:
        with E.open_engine(args, out, err) as engine:
            return run_and_report(args, methods, scenarios, out, todo, rows, engine)
    except E.EngineError as e:
        err(f"evaluate: error: {e}")
        return 1


def run_and_report(args, methods, scenarios, out, todo, rows, engine):
    """Runs todo, then writes and prints the tables (and --rerun's check); the exit status."""
    index_path = os.path.join(out, "episodes.csv")
    t0 = time.time()
    if not run_todo(todo, args, out, index_path, rows, engine):
        err("evaluate: interrupted; finished episodes are kept (rerun to resume)")
        return 130
    wall = time.time() - t0
    rows = read_index(index_path)
    suites = sorted({r["suite"] for r in rows}, key=lambda s: (len(s), s))
    summary = write_summary(rows, out, [m for m in METHODS if m in methods], suites)
    write_summary_extended(rows, out, [m for m in METHODS if m in methods], suites)
    plots(rows, summary, out, suites, [m for m in METHODS if m in methods], args.map_dirs)
    print(f"evaluate: {len(todo)} episodes in {wall / 60:.1f} min wall; {out}/table.md:", flush=True)
    print(open(os.path.join(out, "table.md")).read(), end="")
    print(f"evaluate: ours beside the paper's Table II: {out}/comparison.md", flush=True)
    print(f"evaluate: social-navigation metrics (SPL, stalled time, TTC, jerk, proxemics): {out}/table_extended.md",
          flush=True)
    if args.rerun and not check_reruns(rows, args, methods, scenarios, out, engine):
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
