"""scripts/collect: expert demonstrations for training (paper IV, Data Collection).

Runs every training scenario of E1-E4 (42 + 17 + 23 + 1,364 = 1,446) through the real
ROS stack in lockstep: sim_node, map server, global planner and navstack_node (the
privileged expert or the Nav. Stack baseline), one bag per episode, with parallel
workers that each own a ROS master on a free 127.0.0.1 port and keep their nodes alive
across episodes, on the engine of dln/episodes (a local Dask cluster by default, or one
across hosts: docs/cluster.md).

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

from dln import REPO
from dln.episodes import engine as E
from dln.episodes import options as O
from dln.episodes.tasks import StackSpec, error_line, read_index

SUITES = ["E1", "E2", "E3", "E4"]
EXPERT_IN_E4 = 518  # 82 (E1-E3) + 518 = 600 expert episodes
FIELDS = ["name", "suite", "seed", "method", "attempt", "outcome", "duration_s", "ticks", "distance_m",
          "min_person_m", "contact_events", "pc_events", "ps_events", "missed_deadlines", "tipped", "bag", "bag_bytes",
          "wall_s", "error"]


def make_tasks(out_dir, suites, limit, force_method=None, offset=0):
    """The tasks of the suites' training scenarios (generated into OUT/scenarios on first use),
    each with its driver: force_method, else the paper's split (EXPERT_IN_E4)."""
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
    """The scenarios that need no more attempt: reached, or ended by the expert or a learner."""
    done = set()
    for r in rows:
        if r["outcome"] == "reached" or (r["method"] != "baseline" and r["outcome"] in ("tipped", "timeout", "aborted")):
            done.add(r["name"])
    return done


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/collect", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=os.path.join(REPO, "data", "demos"), help="output folder (default data/demos)")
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
    O.add_engine_args(p)
    return p.parse_args(argv)


def check_args(args):
    """The first problem with the arguments, in one line, or None; sets args.navstack_params,
    args.dagger_params (with --beta), args.model_dir and args.method_name (the index's method:
    dagger-POLICY for --method dagger)."""
    problem = O.options_problem(args, "--navstack-param", "--dagger-param")
    if problem:
        return problem
    if args.method != "dagger" and (args.models or args.beta is not None or args.dagger_param):
        return "--models, --beta and --dagger-param go with --method dagger"
    args.method_name, args.model_dir = args.method, None
    if args.method == "dagger":
        args.model_dir = os.path.join(os.path.abspath(args.models or os.path.join(REPO, "models")), args.policy)
        if not os.path.exists(os.path.join(args.model_dir, "card.json")):
            return f"--models: {args.model_dir}: no card.json (a policy folder of scripts/train's export)"
        args.method_name = f"dagger-{args.policy}"
        if args.beta is not None:
            args.dagger_params["beta"] = str(args.beta)
    return None


def worker_args(args):
    """The episode worker's options for the controller and its parameters."""
    argv = O.as_argv("--navstack-param", args.navstack_params)
    if args.method == "dagger":
        argv += ["--controller", "dagger", "--dagger-policy", args.policy, "--model-dir", args.model_dir,
                 *O.as_argv("--dagger-param", args.dagger_params)]
    return argv


def last_attempts(rows):
    """{scenario name: the number of its last recorded attempt}."""
    attempts = {}
    for r in rows:
        attempts[r["name"]] = max(attempts.get(r["name"], 0), int(r["attempt"] or 0))
    return attempts


def plan_queue(tasks, rows):
    """The tasks still to run: a scenario that is done (done_names) is skipped, and one whose
    baseline attempt already ended without reaching goes to the expert."""
    done = done_names(rows)
    queue = []
    for t in tasks:
        if t["name"] in done:
            continue
        prior = [r for r in rows if r["name"] == t["name"]]
        if any(r["method"] == "baseline" and r["outcome"] not in ("", "error") for r in prior):
            t = dict(t, method="expert")  # the baseline already failed here
        queue.append(t)
    return queue


def upgrade_index(path, rows):
    """An index of an older version (other columns) is rewritten with today's: same rows,
    new columns empty; atomically (a temporary file renamed over it)."""
    if not rows or list(rows[0].keys()) == FIELDS:
        return
    with open(path + ".partial", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    os.replace(path + ".partial", path)


class Collection:
    """One run's bookkeeping: each result becomes a row of index.csv (its attempt numbered
    after the scenario's last), the counts, and what runs next. An error is retried once; a
    baseline episode that does not reach its goal is run again by the expert."""

    def __init__(self, index, attempts, bag_dir, bar, log):
        self.writer = csv.DictWriter(index, fieldnames=FIELDS, extrasaction="ignore")
        self.index, self.attempts, self.bag_dir, self.bar, self.log = index, attempts, bag_dir, bar, log
        self.stats = {"reached": 0, "failed": 0, "errors": 0, "bytes": 0}
        self.retried_after_error = set()

    def with_bag(self, task):
        return dict(task, bag=os.path.join(self.bag_dir, f"{task['name']}_{task['method']}.bag"))

    def record(self, task, result):
        """Appends the attempt's row (flushed) and returns it."""
        attempt = self.attempts.get(task["name"], 0) + 1
        self.attempts[task["name"]] = attempt
        row = {"name": task["name"], "suite": task["suite"], "seed": task["seed"], "method": task["method"],
               "attempt": attempt, **{k: v for k, v in result.items() if k in FIELDS and k not in ("name", "method")}}
        if not result.get("ok"):
            row["outcome"] = "error"
        self.writer.writerow(row)
        self.index.flush()
        return row

    def handle(self, task, result):
        """The engine's handle: records the result; the tasks to run next, or None."""
        retry = self._finished(task, result) if result.get("ok") else self._errored(task, result)
        self.bar.set_postfix(reached=self.stats["reached"], failed=self.stats["failed"], errors=self.stats["errors"])
        return retry

    def _finished(self, task, result):
        row = self.record(task, result)
        self.stats["bytes"] += int(result.get("bag_bytes", 0))
        if row["outcome"] == "reached":
            self.stats["reached"] += 1
        else:
            self.stats["failed"] += 1
            if task["method"] == "baseline":
                return [self.with_bag(dict(task, method="expert"))]  # the expert tries the scenario again
        self.bar.update(1)
        return None

    def _errored(self, task, result):
        self.log(f"collect: {task['name']}: {error_line(result)} (worker {result.get('worker')}; "
                 f"log {result.get('log')})")
        self.stats["errors"] += 1
        if task["name"] not in self.retried_after_error:
            self.retried_after_error.add(task["name"])
            return [task]  # retried once
        self.record(task, result)
        self.bar.update(1)
        return None


def stop_flag():
    """A dict whose "now" turns True on SIGINT or SIGTERM: the run stops between results and
    keeps every finished episode."""
    stop = {"now": False}

    def on_signal(_signum, _frame):
        stop["now"] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def report(index_path, tasks, bag_dir, wall):
    """The run's closing lines: successful episodes per method, then summary_lines."""
    rows = read_index(index_path)
    reached = [r for r in rows if r["outcome"] == "reached"]
    size = sum(int(r["bag_bytes"] or 0) for r in rows if r["bag_bytes"])
    by_method = {}
    for r in reached:
        by_method[r["method"]] = by_method.get(r["method"], 0) + 1
    print(f"collect: {len(reached)} successful episodes of {len(tasks)} scenarios "
          f"({', '.join(f'{m} {n}' for m, n in sorted(by_method.items())) or 'none'}); "
          f"this run: {wall:.0f} s wall; bags {size / 1e9:.2f} GB in {bag_dir}")
    for line in summary_lines(rows):
        print("collect: " + line)


def run_queue(args, out, queue, index_path, attempts, stop):
    """Runs the queue on the engine, each attempt a row of index.csv as it ends."""
    from dln.progress import bar as progress_bar
    # The worker gives up on an episode after episode_timeout itself; silence past that
    # plus a grace period means it is hung.
    spec = StackSpec("", queue[0]["scenario"], args.episode_timeout,
                     args.episode_timeout + min(30.0, args.episode_timeout), tuple(worker_args(args)))
    with E.open_engine(args, out) as engine:
        engine.connect()   # its problems before the index and the progress bar
        with open(index_path, "a", newline="") as index:
            bar = progress_bar(total=len(queue), unit="ep")
            collection = Collection(index, attempts, os.path.join(out, "bags"), bar,
                                    lambda line: bar.write(line, file=sys.stderr))
            if index.tell() == 0:   # a new index (or one left empty)
                collection.writer.writeheader()
            try:
                engine.run(spec, [collection.with_bag(t) for t in queue], collection.handle, lambda: stop["now"])
            finally:
                bar.close()


def main(argv=None):
    E.interruptible()
    args = parse_args(argv)
    problem = check_args(args)
    if problem:
        print(f"collect: error: {problem}", file=sys.stderr, flush=True)
        return 2
    out = os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "bags"), exist_ok=True)
    index_path = os.path.join(out, "index.csv")
    rows = read_index(index_path)
    tasks = make_tasks(out, [s.strip() for s in args.suites.split(",") if s.strip()], args.limit,
                       None if args.method == "split" else args.method_name, args.offset)
    queue = plan_queue(tasks, rows)
    print(f"collect: {len(tasks)} scenarios, {len(tasks) - len(queue)} already done, {len(queue)} to run "
          f"on {O.engine_text(args)} -> {out}", flush=True)
    upgrade_index(index_path, rows)
    stop = stop_flag()
    wall0 = time.time()
    if queue:
        try:
            run_queue(args, out, queue, index_path, last_attempts(rows), stop)
        except E.EngineError as e:
            print(f"collect: error: {e}", file=sys.stderr, flush=True)
            return 1
    report(index_path, tasks, os.path.join(out, "bags"), time.time() - wall0)
    return 130 if stop["now"] else 0


if __name__ == "__main__":
    sys.exit(main())
