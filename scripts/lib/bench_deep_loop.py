"""scripts/bench loop: the deep policy in the running ROS loop.

Runs episodes of a scenario (default: the first E6 test scenario) through the whole stack in
lockstep (sim, map server, global planner, recorder, deep_nav_node with the shipped policy),
as scripts/navigate does, and measures from raw subscribers in the worker's process:
- scan_to_cmd_ms: per tick, wall time from the scan's arrival to the arrival of the
  cmd_vel that answers it (lockstep: the first command after the scan), i.e. the deep
  node's reaction time including message transport;
- deep_loop_rtf: simulated seconds per wall second of each whole episode.
Prints scan_to_cmd_p50_ms, scan_to_cmd_p99_ms and deep_loop_rtf (median over episodes).

--vs TREE compares this checkout with another one (e.g. `git worktree add /tmp/old REV`):
one worker per checkout, each on its own master with that checkout's Python side (worker,
recorder choice, deep node, models; the C++ nodes and kernels of this build), running the
episode alternately, A B B A A B ..., --pairs times. The machine's speed drifts by the
minute; pairing keeps the ratio meaningful. Prints both sides' figures and the median
real-time-factor ratio.
"""
import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

if __name__ == "__main__" and "--side" in sys.argv:
    # a side of --vs: that checkout's scripts/lib first, so its worker (and REPO) is used
    sys.path.insert(0, os.path.join(os.path.abspath(sys.argv[sys.argv.index("--side") + 1]), "scripts", "lib"))
else:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from roslaunchless import REPO, StackError  # noqa: E402


class LoopProbe:
    """Arrival times of /scan and /cmd_vel at raw subscribers (no decoding)."""

    def __init__(self):
        import rospy
        self.lock = threading.Lock()
        self.arrivals = {"scan": [], "cmd": []}
        hints = dict(queue_size=100, tcp_nodelay=True)
        rospy.Subscriber("/scan", rospy.AnyMsg, self._stamp("scan"), **hints)
        rospy.Subscriber("/cmd_vel", rospy.AnyMsg, self._stamp("cmd"), **hints)

    def _stamp(self, kind):
        def cb(_raw):
            with self.lock:
                self.arrivals[kind].append(time.perf_counter())
        return cb

    def episode(self, worker, scenario, method, bag, name):
        """Runs one episode; (rtf, scan_to_cmd latencies in ms, result)."""
        with self.lock:
            self.arrivals["scan"].clear()
            self.arrivals["cmd"].clear()
        t0 = time.perf_counter()
        res = worker.run({"name": name, "scenario": scenario, "method": method, "bag": bag}, episode_timeout=600)
        wall = time.perf_counter() - t0
        if not res.get("ok"):
            raise StackError(res.get("error", "episode failed"))
        with self.lock:
            scans, cmds = np.array(self.arrivals["scan"]), np.array(self.arrivals["cmd"])
        idx = np.searchsorted(cmds, scans)  # first command after each scan
        ok = idx < len(cmds)
        return res["duration_s"] / wall, ((cmds[idx[ok]] - scans[ok]) * 1e3), res


def default_scenario(out):
    sys.path.insert(0, REPO)
    from worlds import generator
    name = generator.scenario_name("E6", "test", 0)
    scenario = os.path.join(out, name + ".yaml")
    os.makedirs(out, exist_ok=True)
    generator.write_scenario(generator.generate("E6", generator.suite_seeds("E6", "test")[0], name=name), scenario)
    return scenario


def make_worker(args, log_dir):
    """The episode worker, its deep node pinned to a core of its own as scripts/navigate pins
    it (roslaunchless.controller_cpus), unless --no-pin or the checkout's worker predates
    pinning (a --vs side from an older tree)."""
    import inspect
    import roslaunchless
    from episode_worker import Worker
    extra = {}
    if not args.no_pin and "controller_cpus" in inspect.signature(Worker).parameters:
        extra["controller_cpus"] = roslaunchless.controller_cpus()
    return Worker(log_dir, args.scenario, "foyer", 2.0, args.method, args.model_dir, **extra)


def side(args):
    """One side of --vs: a worker that runs an episode per line on stdin, one JSON line out."""
    worker = make_worker(args, os.path.join(args.out, f"logs_{args.side_name}"))
    try:
        probe = LoopProbe()
        print(json.dumps({"ready": True}), flush=True)
        for i, _ in enumerate(sys.stdin):
            rtf, lat, res = probe.episode(worker, args.scenario, args.method,
                                          os.path.join(args.out, f"{args.side_name}.bag"), f"{args.side_name}{i}")
            print(json.dumps({"rtf": rtf, "lat": lat.tolist(), "missed": int(res.get("missed_deadlines", 0))}),
                  flush=True)
    finally:
        worker.close()
    return 0


def compare(args):
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    trees = {"A": here, "B": os.path.abspath(args.vs)}
    if not os.path.isfile(os.path.join(trees["B"], "scripts", "lib", "episode_worker.py")):
        print(f"bench loop: error: --vs {args.vs}: not a deep_local_nav checkout", file=sys.stderr)
        return 2
    procs = {}
    try:
        for s, tree in trees.items():
            cmd = [sys.executable, os.path.abspath(__file__), "--side", tree, "--side-name", s, "--scenario",
                   args.scenario, "--method", args.method, "--out", args.out] + (["--no-pin"] if args.no_pin else [])
            procs[s] = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        for s, pr in procs.items():
            line = pr.stdout.readline()
            if '"ready"' not in line:
                raise StackError(f"side {s} ({trees[s]}) did not start (logs in {args.out}/logs_{s})")
        res = {"A": [], "B": []}
        for i in range(args.pairs):
            for s in (("A", "B") if i % 2 == 0 else ("B", "A")):
                procs[s].stdin.write("go\n")
                procs[s].stdin.flush()
                line = procs[s].stdout.readline()
                if not line:
                    raise StackError(f"side {s} ({trees[s]}) ended (logs in {args.out}/logs_{s})")
                res[s].append(json.loads(line))
            a, b = res["A"][-1], res["B"][-1]
            print(f"-- pair {i}: this rtf {a['rtf']:.1f}, p99 {np.percentile(a['lat'], 99):.2f} ms | vs rtf "
                  f"{b['rtf']:.1f}, p99 {np.percentile(b['lat'], 99):.2f} ms | rtf ratio {a['rtf'] / b['rtf']:.3f}",
                  flush=True)
    except StackError as e:
        print(f"bench loop: error: {e}", file=sys.stderr)
        return 1
    finally:
        for pr in procs.values():
            if pr.stdin:
                pr.stdin.close()
        for pr in procs.values():
            try:
                pr.wait(timeout=60)
            except subprocess.TimeoutExpired:
                pr.kill()
    for s, prefix in (("A", ""), ("B", "vs_")):
        lat = np.concatenate([np.array(r["lat"]) for r in res[s]])
        print(f"{prefix}scan_to_cmd_p50_ms: {np.percentile(lat, 50):.2f}")
        print(f"{prefix}scan_to_cmd_p99_ms: {np.percentile(lat, 99):.2f}")
        print(f"{prefix}deep_loop_rtf: {float(np.median([r['rtf'] for r in res[s]])):.1f}")
    ratios = [a["rtf"] / b["rtf"] for a, b in zip(res["A"], res["B"])]
    print(f"rtf_ratio_median: {float(np.median(ratios)):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})")
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/bench loop")
    p.add_argument("--scenario", default=None, help="default: the first E6 test scenario")
    p.add_argument("--method", default="proposed", choices=["proposed", "gc", "tc"])
    p.add_argument("--model-dir", default=None)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--vs", default=None, metavar="TREE", help="another checkout to compare with, episode by episode")
    p.add_argument("--pairs", type=int, default=6, help="with --vs: episodes per side")
    p.add_argument("--out", default=os.path.join(REPO, "build", "bench", "loop"))
    p.add_argument("--no-pin", action="store_true", help="leave the deep node's CPU placement to the scheduler")
    p.add_argument("--side", default=None, help=argparse.SUPPRESS)
    p.add_argument("--side-name", default="A", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.scenario is None:
        args.scenario = default_scenario(args.out)
    if args.side:
        return side(args)
    if args.vs:
        return compare(args)
    worker = None
    try:
        worker = make_worker(args, os.path.join(args.out, "logs"))
        probe = LoopProbe()
        latencies, rtfs, missed = [], [], 0
        for i in range(args.episodes):
            rtf, lat, res = probe.episode(worker, args.scenario, args.method, os.path.join(args.out, f"bench{i}.bag"),
                                          f"bench{i}")
            rtfs.append(rtf)
            latencies.extend(lat.tolist())
            missed += int(res.get("missed_deadlines", 0))
            print(f"-- episode {i}: {res['outcome']}, {res['duration_s']:.1f} s simulated (rtf {rtf:.1f}), "
                  f"missed deadlines {res.get('missed_deadlines', 0)}", flush=True)
    except StackError as e:
        print(f"bench loop: error: {e}", file=sys.stderr)
        return 1
    finally:
        if worker is not None:
            worker.close()
    lat = np.array(latencies)
    print(f"-- {len(lat)} ticks; scan -> cmd_vel mean {lat.mean():.2f} ms, max {lat.max():.2f} ms; "
          f"missed deadlines {missed}")
    print(f"scan_to_cmd_p50_ms: {np.percentile(lat, 50):.2f}")
    print(f"scan_to_cmd_p99_ms: {np.percentile(lat, 99):.2f}")
    print(f"deep_loop_rtf: {float(np.median(rtfs)):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
