"""scripts/collect: expert demonstrations for training (paper IV, Data Collection).

Runs every training scenario of E1-E4 (42 + 17 + 23 + 1,364 = 1,446) through the real
ROS stack in lockstep: sim_node, map server, global planner and navstack_node (the
privileged expert or the Nav. Stack baseline), one bag per episode, with parallel
workers that each own a ROS master on a free 127.0.0.1 port and keep their nodes alive
across episodes.

Who drives which scenario (the paper: 600 tele-operated runs in E1-E4 and 846 runs of
the Nav. Stack with social costs in E4; our expert stands in for the tele-operator):
E1-E3 (82) and the first 518 scenarios of E4 -> expert (600); the other 846 of E4 ->
baseline. A baseline episode that fails is run again by the expert (attempt 2), so
the set of successful episodes covers every scenario it can.

Closed-loop imitation (--method dagger, docs/learning.md#closed-loop-imitation-dagger): a
learned policy (--policy, from --models) drives every scenario while the privileged expert
answers each tick beside it and takes over at times (dagger_mux_node, --beta); every
episode's bag, reached or not, holds both answers on dagger/label.

Resumable: index.csv gets one row per finished attempt; a scenario with a successful
attempt, or with an expert or dagger attempt, is skipped on the next run. Bags are written to a
temporary name and renamed, so an interrupted run leaves no half bags.
"""
import argparse
import csv
import os
import signal
import sys
import time

from dln.ros.roslaunchless import REPO
from dln.ros.worker_pool import WorkerProc, read_index, run_tasks

SUITES = ["E1", "E2", "E3", "E4"]
EXPERT_IN_E4 = 518  # 82 (E1-E3) + 518 = 600 expert episodes
FIELDS = ["name", "suite", "seed", "method", "attempt", "outcome", "duration_s", "ticks", "distance_m",
          "min_person_m", "contact_events", "pc_events", "ps_events", "missed_deadlines", "tipped", "bag", "bag_bytes",
          "wall_s", "error"]


def make_tasks(out_dir, suites, limit, force_method=None, offset=0):
    from dln.worlds import generator
    scen_dir = os.path.join(out_dir, "scenarios")
    os.makedirs(scen_dir, exist_ok=True)
    tasks = []
    for suite in suites:
        seeds = list(enumerate(generator.suite_seeds(suite, "train")))
        seeds = seeds[offset:offset + limit] if limit else seeds[offset:]
        for i, seed in seeds:
            name = generator.scenario_name(suite, "train", i)
            path = os.path.join(scen_dir, name + ".yaml")
            if not os.path.exists(path):  # generating is deterministic; files are a cache
                generator.write_scenario(generator.generate(suite, seed, name=name), path)
            method = force_method or ("expert" if suite != "E4" or i < EXPERT_IN_E4 else "baseline")
            tasks.append({"name": name, "suite": suite, "seed": seed, "scenario": path, "method": method})
    return tasks


def summary_lines(rows):
    """Per method and suite: first attempts reached, tip-overs, contacts, PC and PS events per
    episode (the figures of README's collection table)."""
    lines = []
    first = {}
    for r in rows:  # the first finished attempt of each scenario per method
        if r["outcome"] in ("reached", "timeout", "tipped"):
            first.setdefault((r["method"], r["name"]), r)
    groups = {}
    for (method, _), r in first.items():
        groups.setdefault((method, r["suite"]), []).append(r)
        groups.setdefault((method, "all"), []).append(r)
    for (method, suite), rs in sorted(groups.items()):
        n = len(rs)
        ok = sum(r["outcome"] == "reached" for r in rs)

        def mean(col):
            vals = [float(r[col]) for r in rs if r.get(col) not in (None, "")]
            return sum(vals) / len(vals) if vals else float("nan")
        lines.append(f"{method:8s} {suite}: reached {ok}/{n} ({100.0 * ok / n:.1f}%), tipped "
                     f"{sum(r['tipped'] == 'True' for r in rs)}, contact events {sum(int(r['contact_events'] or 0) for r in rs)}, "
                     f"PC/episode {mean('pc_events'):.2f}, PS/episode {mean('ps_events'):.2f}")
    return lines


def done_names(rows):
    done = set()
    for r in rows:
        if r["outcome"] == "reached" or (r["method"] != "baseline" and r["outcome"] in ("tipped", "timeout", "aborted")):
            done.add(r["name"])
    return done


def main():
    p = argparse.ArgumentParser(prog="scripts/collect", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=os.path.join(REPO, "data", "demos"), help="output folder (default data/demos)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--suites", default=",".join(SUITES))
    p.add_argument("--limit", type=int, default=0, help="only the first N scenarios of each suite")
    p.add_argument("--offset", type=int, default=0, help="skip the first N scenarios of each suite")
    p.add_argument("--method", default="split", choices=["split", "expert", "baseline", "dagger"],
                   help="split: the paper's mix (default); expert / baseline: one controller for every scenario; "
                        "dagger: --policy drives, the expert labels every tick and takes over at times")
    p.add_argument("--policy", default="proposed", choices=["proposed", "gc", "tc"], help="dagger: the learner")
    p.add_argument("--models", default=None, help="dagger: folder holding proposed/, gc/, tc/ (default models/)")
    p.add_argument("--beta", type=float, default=None, help="dagger: mean fraction of time the expert drives by "
                   "mixing (dagger_mux_node's ~beta)")
    p.add_argument("--dagger-param", action="append", default=[], metavar="NAME=VALUE",
                   help="dagger: a dagger_mux_node parameter, e.g. seed=3 or segment=10 (repeatable)")
    p.add_argument("--episode-timeout", type=float, default=120.0, help="wall seconds before a worker counts as hung")
    p.add_argument("--navstack-param", action="append", default=[], metavar="NAME=VALUE",
                   help="a private parameter of navstack_node, e.g. expert/social_weight=9 (repeatable)")
    args = p.parse_args()
    for flag, items in (("--navstack-param", args.navstack_param), ("--dagger-param", args.dagger_param)):
        for item in items:
            name, sep, value = item.partition("=")
            if not sep or not name.strip() or not value.strip():
                p.error(f"{flag} {item!r}: expected NAME=VALUE")
    if args.method != "dagger" and (args.models or args.beta is not None or args.dagger_param):
        p.error("--models, --beta and --dagger-param go with --method dagger")
    worker_args = [a for item in args.navstack_param for a in ("--navstack-param", item)]
    method_name = args.method
    if args.method == "dagger":
        model_dir = os.path.join(os.path.abspath(args.models or os.path.join(REPO, "models")), args.policy)
        if not os.path.exists(os.path.join(model_dir, "card.json")):
            p.error(f"--models: {model_dir}: no card.json (a policy folder of scripts/train's export)")
        method_name = f"dagger-{args.policy}"
        dagger_params = list(args.dagger_param) + ([f"beta={args.beta}"] if args.beta is not None else [])
        worker_args += ["--controller", "dagger", "--dagger-policy", args.policy, "--model-dir", model_dir,
                        *[a for item in dagger_params for a in ("--dagger-param", item)]]
    from tqdm import tqdm
    from dln.progress import bar as progress_bar

    out = os.path.abspath(args.out)
    bag_dir = os.path.join(out, "bags")
    os.makedirs(bag_dir, exist_ok=True)
    index_path = os.path.join(out, "index.csv")
    rows = read_index(index_path)
    tasks = make_tasks(out, [s.strip() for s in args.suites.split(",") if s.strip()], args.limit,
                       None if args.method == "split" else method_name, args.offset)
    done = done_names(rows)
    attempts = {}
    for r in rows:
        attempts[r["name"]] = max(attempts.get(r["name"], 0), int(r["attempt"] or 0))
    queue = []
    for t in tasks:
        if t["name"] in done:
            continue
        prior = [r for r in rows if r["name"] == t["name"]]
        if any(r["method"] == "baseline" and r["outcome"] not in ("", "error") for r in prior):
            t = dict(t, method="expert")  # the baseline already failed here
        queue.append(t)
    print(f"collect: {len(tasks)} scenarios, {len(tasks) - len(queue)} already done, {len(queue)} to run "
          f"with {args.workers} workers -> {out}", flush=True)
    if rows and list(rows[0].keys()) != FIELDS:  # an index of an older version: same rows, new columns
        with open(index_path + ".partial", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        os.replace(index_path + ".partial", index_path)
    new_file = not os.path.exists(index_path)
    index = open(index_path, "a", newline="")
    writer = csv.DictWriter(index, fieldnames=FIELDS, extrasaction="ignore")
    if new_file:
        writer.writeheader()
    wall0 = time.time()
    stats = {"reached": 0, "failed": 0, "errors": 0, "bytes": 0}
    retried_after_error = set()
    stop = {"now": False}

    def on_signal(signum, _frame):
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    def with_bag(task):
        return dict(task, bag=os.path.join(bag_dir, f"{task['name']}_{task['method']}.bag"))

    def record(task, result):
        attempt = attempts.get(task["name"], 0) + 1
        attempts[task["name"]] = attempt
        row = {"name": task["name"], "suite": task["suite"], "seed": task["seed"], "method": task["method"],
               "attempt": attempt, **{k: v for k, v in result.items() if k in FIELDS and k not in ("name", "method")}}
        if not result.get("ok"):
            row["outcome"] = "error"
        writer.writerow(row)
        index.flush()
        return row

    def handle(task, result, worker):
        retry = None
        if result.get("ok"):
            row = record(task, result)
            stats["bytes"] += int(result.get("bag_bytes", 0))
            if row["outcome"] == "reached":
                stats["reached"] += 1
                bar.update(1)
            elif task["method"] == "baseline":
                stats["failed"] += 1
                retry = [with_bag(dict(task, method="expert"))]  # the expert tries the scenario again
            else:
                stats["failed"] += 1
                bar.update(1)
        else:
            tqdm.write(f"collect: {task['name']}: {result.get('error')} (worker {worker.wid}; log {worker.log_path})",
                       file=sys.stderr)
            stats["errors"] += 1
            if task["name"] not in retried_after_error:
                retried_after_error.add(task["name"])
                retry = [task]  # retried once
            else:
                record(task, result)
                bar.update(1)
        bar.set_postfix(reached=stats["reached"], failed=stats["failed"], errors=stats["errors"])
        return retry

    try:
        if not queue:
            return 0
        bar = progress_bar(total=len(queue), unit="ep")
        # The worker gives up on an episode after episode_timeout itself; silence past that
        # plus a grace period means it is hung.
        run_tasks([with_bag(t) for t in queue],
                  lambda slot, first: WorkerProc(slot, out, first["scenario"], args.episode_timeout, worker_args),
                  args.workers, args.episode_timeout + min(30.0, args.episode_timeout), handle,
                  should_stop=lambda: stop["now"])
        bar.close()
    finally:
        index.close()
    rows = read_index(index_path)
    reached = [r for r in rows if r["outcome"] == "reached"]
    size = sum(int(r["bag_bytes"] or 0) for r in rows if r["bag_bytes"])
    by_method = {}
    for r in reached:
        by_method[r["method"]] = by_method.get(r["method"], 0) + 1
    print(f"collect: {len(reached)} successful episodes of {len(tasks)} scenarios "
          f"({', '.join(f'{m} {n}' for m, n in sorted(by_method.items())) or 'none'}); "
          f"this run: {time.time() - wall0:.0f} s wall; bags {size / 1e9:.2f} GB in {bag_dir}")
    for line in summary_lines(rows):
        print("collect: " + line)
    return 130 if stop["now"] else 0


if __name__ == "__main__":
    sys.exit(main())
