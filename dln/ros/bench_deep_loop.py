"""scripts/bench loop: the deep policy in the running ROS loop.

Runs episodes of a scenario (default: the first E6 test scenario) through the whole stack in
lockstep (sim, map server, global planner, recorder, deep_nav_node with the shipped policy),
as scripts/navigate does, and measures at the episode recorder (a subscriber of every topic
anyway, in C++), so the bench adds no subscriber of its own to the loop it measures:
- scan_to_cmd_ms: per tick, wall time from the scan's arrival to the arrival of the
  cmd_vel that answers it (lockstep: the first command after the scan), i.e. the deep
  node's reaction time including message transport;
- deep_loop_rtf: simulated seconds per wall second of the lockstep loop, from the first
  scan's arrival to the last command's (median over episodes);
- deep_episode_rtf: the same over the whole episode as the worker runs it, with the goal
  hand-shake before the loop and the bag written and scored by the referee after it;
- CPU per tick of each process of the stack (user + system time from /proc, all threads,
  sampled inside the loop, divided by the ticks between the samples; "bench" is this
  process: the worker and the sampler).
Prints scan_to_cmd_p50_ms, scan_to_cmd_p99_ms, deep_loop_rtf and deep_episode_rtf.

--vs TREE compares this checkout with another one (e.g. `git worktree add /tmp/old REV`):
one worker per checkout, each on its own master with that checkout's Python side (worker,
recorder choice, deep node, models; the C++ nodes and kernels of this build), running the
episode alternately, A B B A A B ..., --pairs times. The machine's speed drifts by the
minute; pairing keeps the ratio meaningful. Prints both sides' figures and the median
real-time-factor ratio. Each side is a process running this file (the same measuring code
on both sides) with its checkout first on PYTHONPATH, so its `dln` package is the one
imported; TREE must have that layout (dln/ at its root; older checkouts, whose Python code
lived in scripts/lib and models/, are not supported).
"""
import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

from dln.ros.roslaunchless import REPO, StackError, python_env


def cpu_seconds(pid):
    """User + system CPU seconds of a process and all its threads (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def stack_pids(worker):
    """{name: pid} of the worker's nodes (not the master) and of this process."""
    procs = getattr(getattr(worker, "stack", None), "procs", [])
    pids = {name: proc.pid for name, proc, _ in procs if name != "master"}
    pids["bench"] = os.getpid()
    return pids


class LoopProbe:
    """scan and cmd_vel arrivals as the stack's own episode recorder saw them (its
    ~arrival_times service: the bench adds no subscriber to the loop it measures), and the CPU
    times of the stack's processes, sampled every SAMPLE_S by a thread of this process (so
    that CPU per tick covers the lockstep loop alone, not the goal, the bag and its scoring
    around it)."""

    SAMPLE_S = 0.1

    def __init__(self, recorder=None):
        import rospy
        if recorder is None:   # the name the worker gives its recorder
            from dln.ros.episode_worker import RECORDER as recorder
        from deep_local_nav.srv import ArrivalTimes
        try:
            rospy.wait_for_service(recorder + "/arrival_times", timeout=30.0)
        except rospy.ROSException:
            raise StackError(f"{recorder}/arrival_times did not appear: an episode_recorder_node older than "
                             "this bench?") from None
        self.arrival_times = rospy.ServiceProxy(recorder + "/arrival_times", ArrivalTimes, persistent=True)
        self.lock = threading.Lock()
        self.pids = {}
        self.samples = []   # (monotonic s, {process: CPU s})
        threading.Thread(target=self._sample, daemon=True).start()

    def _sample(self):
        while True:
            time.sleep(self.SAMPLE_S)
            with self.lock:
                if self.pids:
                    self.samples.append((time.monotonic(), {n: cpu_seconds(p) for n, p in self.pids.items()}))

    def _cpu_per_tick(self, scans, t_start, t_end):
        """{process: ms of CPU per tick} between the first and the last sample inside [t_start, t_end]."""
        inside = [(t, c) for t, c in self.samples if t_start <= t <= t_end]
        if len(inside) < 2:
            return {}
        (t0, c0), (t1, c1) = inside[0], inside[-1]
        ticks = int(np.count_nonzero((scans >= t0) & (scans < t1)))
        return {name: (c1[name] - c0[name]) * 1e3 / max(1, ticks) for name in c0
                if c0[name] is not None and c1.get(name) is not None}

    def episode(self, worker, scenario, method, bag, name):
        """Runs one episode; (scan_to_cmd latencies in ms, result), the result with loop_rtf,
        episode_rtf, loop_wall_s, episode_wall_s and cpu_ms_per_tick ({process: ms})."""
        self.arrival_times(True)   # forget what came before
        with self.lock:
            self.pids = stack_pids(worker)
            self.samples = []
        t0 = time.perf_counter()
        res = worker.run({"name": name, "scenario": scenario, "method": method, "bag": bag}, episode_timeout=600)
        wall = time.perf_counter() - t0
        if not res.get("ok"):
            raise StackError(res.get("error", "episode failed"))
        got = self.arrival_times(True)
        which, times = np.array(got.topic_index, dtype=np.int64), np.array(got.times)
        index = {topic: i for i, topic in enumerate(got.topics)}
        if "/scan" not in index or "/cmd_vel" not in index:
            raise StackError(f"the recorder times {got.topics}, not /scan and /cmd_vel")
        scans, cmds = times[which == index["/scan"]], times[which == index["/cmd_vel"]]
        if not (len(scans) and len(cmds)):
            raise StackError("no scan or no cmd_vel reached the recorder")
        with self.lock:
            res["cpu_ms_per_tick"] = self._cpu_per_tick(scans, scans[0], cmds[-1])
            self.pids = {}
        idx = np.searchsorted(cmds, scans)  # first command after each scan
        ok = idx < len(cmds)
        # the lockstep loop alone: first scan to the last command (without the goal, the bag
        # and its scoring before and after)
        res["loop_wall_s"], res["episode_wall_s"] = float(cmds[-1] - scans[0]), wall
        res["loop_rtf"], res["episode_rtf"] = res["duration_s"] / res["loop_wall_s"], res["duration_s"] / wall
        return (cmds[idx[ok]] - scans[ok]) * 1e3, res


def cpu_summary(per_episode):
    """'deep_nav 3.01 ms, sim 0.80, ... (total 6.10)' from a list of {process: ms per tick}."""
    names = sorted({n for ep in per_episode for n in ep}, key=lambda n: -np.median([ep.get(n, 0) for ep in per_episode]))
    med = {n: float(np.median([ep[n] for ep in per_episode if n in ep])) for n in names}
    parts = [f"{n} {med[n]:.2f}" + (" ms" if i == 0 else "") for i, n in enumerate(names)]
    return ", ".join(parts) + f" (total {sum(med.values()):.2f})"


def default_scenario(out):
    from dln.worlds import generator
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
    from dln.ros import roslaunchless
    from dln.ros.episode_worker import Worker
    extra = {}
    if not args.no_pin and "controller_cpus" in inspect.signature(Worker).parameters:
        extra["controller_cpus"] = roslaunchless.controller_cpus()
    if args.policy_form != "auto":
        extra["policy_form"] = args.policy_form
    return Worker(log_dir, args.scenario, "foyer", 2.0, args.method, args.model_dir, **extra)


def side(args):
    """One side of --vs: a worker that runs an episode per line on stdin, one JSON line out."""
    if REPO != os.path.abspath(args.side):   # compare() puts the side's checkout first on PYTHONPATH
        print(f"bench loop: error: side {args.side_name} imports dln from {REPO}, not from {args.side}",
              file=sys.stderr)
        return 2
    worker = make_worker(args, os.path.join(args.out, f"logs_{args.side_name}"))
    try:
        probe = LoopProbe()
        print(json.dumps({"ready": True}), flush=True)
        for i, _ in enumerate(sys.stdin):
            lat, res = probe.episode(worker, args.scenario, args.method,
                                     os.path.join(args.out, f"{args.side_name}.bag"), f"{args.side_name}{i}")
            print(json.dumps({"rtf": res["loop_rtf"], "episode_rtf": res["episode_rtf"], "lat": lat.tolist(),
                              "missed": int(res.get("missed_deadlines", 0)), "cpu": res["cpu_ms_per_tick"]}),
                  flush=True)
    finally:
        worker.close()
    return 0


def compare(args):
    trees = {"A": REPO, "B": os.path.abspath(args.vs)}
    if not os.path.isfile(os.path.join(trees["B"], "dln", "ros", "episode_worker.py")):
        print(f"bench loop: error: --vs {args.vs}: not a deep_local_nav checkout with the dln package "
              "(dln/ros/episode_worker.py; older layouts are not supported)", file=sys.stderr)
        return 2
    procs = {}
    try:
        for s, tree in trees.items():
            # -P: neither this file's folder nor the working directory goes first on sys.path,
            # so `dln` comes from the side's checkout, first on its PYTHONPATH
            cmd = [sys.executable, "-P", os.path.abspath(__file__), "--side", tree, "--side-name", s, "--scenario",
                   args.scenario, "--method", args.method, "--out", args.out] + (["--no-pin"] if args.no_pin else [])
            procs[s] = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                        env=python_env(tree=tree))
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
        print(f"{prefix}deep_episode_rtf: {float(np.median([r['episode_rtf'] for r in res[s]])):.1f}")
        print(f"-- {prefix or 'this '}CPU per tick (median over episodes): {cpu_summary([r.get('cpu', {}) for r in res[s]])}")
    ratios = [a["rtf"] / b["rtf"] for a, b in zip(res["A"], res["B"])]
    print(f"rtf_ratio_median: {float(np.median(ratios)):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})")
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/bench loop")
    p.add_argument("--scenario", default=None, help="default: the first E6 test scenario")
    p.add_argument("--method", default="proposed", choices=["proposed", "gc", "tc"])
    p.add_argument("--model-dir", default=None)
    p.add_argument("--policy-form", default="auto", choices=("auto", "stock", "accelerated"),
                   help="the deep node's ~policy_form (default auto: accelerated where its kernels load)")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--vs", default=None, metavar="TREE", help="another checkout to compare with, episode by "
                   "episode (one with the dln/ package layout; older checkouts are not supported)")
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
        latencies, rtfs, episode_rtfs, missed, cpus = [], [], [], 0, []
        for i in range(args.episodes):
            lat, res = probe.episode(worker, args.scenario, args.method, os.path.join(args.out, f"bench{i}.bag"),
                                     f"bench{i}")
            rtfs.append(res["loop_rtf"])
            episode_rtfs.append(res["episode_rtf"])
            latencies.extend(lat.tolist())
            missed += int(res.get("missed_deadlines", 0))
            cpus.append(res["cpu_ms_per_tick"])
            print(f"-- episode {i}: {res['outcome']}, {res['duration_s']:.1f} s simulated; loop {res['loop_wall_s']:.2f} s "
                  f"wall (rtf {res['loop_rtf']:.1f}), whole episode {res['episode_wall_s']:.2f} s "
                  f"(rtf {res['episode_rtf']:.1f}); "
                  f"missed deadlines {res.get('missed_deadlines', 0)}; CPU per tick: {cpu_summary([cpus[-1]])}",
                  flush=True)
    except StackError as e:
        print(f"bench loop: error: {e}", file=sys.stderr)
        return 1
    finally:
        if worker is not None:
            worker.close()
    lat = np.array(latencies)
    print(f"-- {len(lat)} ticks; scan -> cmd_vel mean {lat.mean():.2f} ms, max {lat.max():.2f} ms; "
          f"missed deadlines {missed}")
    print(f"-- CPU per tick (median over episodes): {cpu_summary(cpus)}")
    print(f"scan_to_cmd_p50_ms: {np.percentile(lat, 50):.2f}")
    print(f"scan_to_cmd_p99_ms: {np.percentile(lat, 99):.2f}")
    print(f"deep_loop_rtf: {float(np.median(rtfs)):.1f}")
    print(f"deep_episode_rtf: {float(np.median(episode_rtfs)):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
