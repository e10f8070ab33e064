"""scripts/bench engine: episodes per minute of the episode engines (dln/episodes), the same
episodes on each: today's pool of worker processes, a Dask LocalCluster and an external
`dask scheduler` with `dask worker`s (on 127.0.0.1), for 1 and 2 workers, as ratios of the
same run.

The episodes are the four foyer scenarios of test/rostest/scenarios, cut to --time-limit
simulated seconds and repeated up to --episodes, driven by the Nav. Stack in lockstep (so
every configuration does the same work). Per configuration: the wall time of the whole run
(stacks started, cluster connected) and the steady rate, episodes per minute after each
worker's first episode (which also pays for its stack's start). The configurations run in
--rounds rounds, interleaved, so that load from other jobs falls on all of them alike; the
load average (os.getloadavg) is printed before and after.
"""
import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from dln import REPO
from dln.episodes import engine as E
from dln.episodes.dask_engine import scheduler_argv, worker_argv
from dln.episodes.tasks import StackSpec

SCENARIOS = ["E1_train_00000", "E3_train_00000", "E5_test_00001", "contract"]
ENGINES = ("pool", "dask", "external")


def write_scenarios(folder, n, time_limit):
    """n scenario files (the four, in turn, cut to time_limit s); their tasks."""
    os.makedirs(folder, exist_ok=True)
    tasks = []
    for i in range(n):
        name = f"{SCENARIOS[i % len(SCENARIOS)]}_{i:03d}"
        with open(os.path.join(REPO, "test", "rostest", "scenarios", SCENARIOS[i % len(SCENARIOS)] + ".yaml")) as f:
            text = "".join(f"time_limit: {time_limit}\n" if line.startswith("time_limit:") else line for line in f)
        path = os.path.join(folder, name + ".yaml")
        with open(path, "w") as f:
            f.write(text)
        tasks.append({"name": name, "scenario": path, "method": "baseline"})
    return tasks


@contextlib.contextmanager
def external_cluster(folder, workers):
    """A `dask scheduler` and `workers` `dask worker`s (one thread each) on 127.0.0.1, each in a
    process group of its own; yields the scheduler file; every process reaped on the way out."""
    procs, sched_file = [], os.path.join(folder, "scheduler.json")
    os.makedirs(folder, exist_ok=True)

    def start(name, argv):
        log = open(os.path.join(folder, f"{name}.log"), "w")
        procs.append(subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
    try:
        start("scheduler", scheduler_argv(sched_file))
        for k in range(workers):
            start(f"worker{k}", worker_argv(sched_file, f"w{k}", os.path.join(folder, f"w{k}")))
        wait_for_workers(sched_file, workers, procs)
        yield sched_file
    finally:
        for p in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def wait_for_workers(sched_file, n, procs, timeout=120.0):
    deadline = time.time() + timeout
    while not os.path.exists(sched_file):
        if time.time() > deadline or any(p.poll() is not None for p in procs):
            raise E.EngineError(f"the benchmark's dask scheduler did not start (logs beside {sched_file})")
        time.sleep(0.2)
    time.sleep(0.2)
    from distributed import Client
    with Client(scheduler_file=sched_file, timeout=30, set_as_default=False) as client:
        client.wait_for_workers(n, timeout=timeout)


def engine_args(engine, workers, sched_file=None):
    return argparse.Namespace(engine="pool" if engine == "pool" else "dask", workers=workers, bags="shared",
                              scheduler=None, scheduler_file=sched_file)


def measure(engine, workers, tasks, out, time_limit):
    """One configuration: (wall s, steady episodes per minute, errors)."""
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(os.path.join(out, "bags"))
    spec = StackSpec(f"bench_{engine}", tasks[0]["scenario"], time_limit * 4 + 60, time_limit * 4 + 90,
                     ("--controller", "navstack", "--map", os.path.join(REPO, "worlds", "maps", "foyer.yaml")))
    ends, errors = [], []

    def handle(task, result):
        ends.append(time.time())
        if not result.get("ok"):
            errors.append(result.get("error"))
    runs = [dict(t, bag=os.path.join(out, "bags", t["name"] + ".bag")) for t in tasks]
    with contextlib.ExitStack() as stack:
        sched_file = stack.enter_context(external_cluster(os.path.join(out, "cluster"), workers)) \
            if engine == "external" else None
        t0 = time.time()
        with E.open_engine(engine_args(engine, workers, sched_file), out) as eng:
            eng.run(spec, runs, handle)
        wall = time.time() - t0
    steady = (len(ends) - workers) / (ends[-1] - ends[workers - 1]) * 60.0 if len(ends) > workers else float("nan")
    return wall, steady, errors


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/bench engine", description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=8, help="episodes per configuration (default 8)")
    p.add_argument("--time-limit", type=float, default=30.0, help="simulated seconds per episode at most (default 30)")
    p.add_argument("--workers", default="1,2", help="worker counts (default 1,2)")
    p.add_argument("--engines", default=",".join(ENGINES), help="of " + ", ".join(ENGINES))
    p.add_argument("--rounds", type=int, default=1, help="rounds of every configuration, interleaved (default 1)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the figures here")
    args = p.parse_args(argv)
    args.worker_list = [int(w) for w in args.workers.split(",")]
    args.engine_list = args.engines.split(",")
    bad = [e for e in args.engine_list if e not in ENGINES]
    if bad or min(args.worker_list) < 1 or args.episodes <= max(args.worker_list) or args.rounds < 1:
        p.exit(2, f"scripts/bench engine: error: --engines of {', '.join(ENGINES)}, --workers >= 1, "
                  "--episodes more than the most workers, --rounds >= 1\n")
    return args


def ratios(best):
    """The figures compared: each Dask engine against the pool, 2 workers against 1."""
    lines = []
    for (engine, w), rate in sorted(best.items()):
        if engine != "pool" and ("pool", w) in best:
            lines.append((f"engine_{engine}_vs_pool_w{w}", rate / best[("pool", w)]))
    for engine in ENGINES:
        if (engine, 1) in best and (engine, 2) in best:
            lines.append((f"engine_{engine}_2_vs_1_workers", best[(engine, 2)] / best[(engine, 1)]))
    return lines


def main(argv=None):
    args = parse_args(argv)
    tmp = tempfile.mkdtemp(prefix="dln_bench_engine_")
    try:
        tasks = write_scenarios(os.path.join(tmp, "scenarios"), args.episodes, args.time_limit)
        print(f"== engines: {args.episodes} episodes a configuration ({len(SCENARIOS)} foyer scenarios, at most "
              f"{args.time_limit:g} s simulated, Nav. Stack, lockstep); load average before "
              f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
        print(f"{'engine':9s} {'workers':>7s} {'wall_s':>7s} {'steady_ep_per_min':>17s} {'errors':>6s}", flush=True)
        best, figures = {}, []
        for r in range(args.rounds):
            for w in args.worker_list:
                for engine in args.engine_list:
                    wall, steady, errors = measure(engine, w, tasks, os.path.join(tmp, "out"), args.time_limit)
                    print(f"{engine:9s} {w:7d} {wall:7.1f} {steady:17.1f} {len(errors):6d}", flush=True)
                    for error in sorted(set(errors)):
                        print(f"  error: {(str(error).splitlines() or [''])[0]}", flush=True)
                    figures.append({"round": r, "engine": engine, "workers": w, "wall_s": round(wall, 2),
                                    "steady_ep_per_min": round(steady, 2), "errors": len(errors)})
                    best[(engine, w)] = max(best.get((engine, w), 0.0), steady)
        print(f"load average after {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        for name, value in ratios(best):
            print(f"{name} {value:.3f}")
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"figures": figures, "ratios": dict(ratios(best))}, f, indent=1)
        return 0
    except E.EngineError as e:
        print(f"scripts/bench engine: error: {e}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
