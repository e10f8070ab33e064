"""scripts/bench loop: the deep policy in the running ROS loop.

Runs episodes of a scenario (default: the first E6 test scenario) through the whole stack in
lockstep (sim, map server, global planner, deep_nav_node with the shipped policy), as
scripts/navigate does, and measures from the worker's in-process subscriber:
- scan_to_cmd_ms: per tick, wall time from the scan's arrival to the arrival of the
  cmd_vel that answers it (lockstep: the first command after the scan), i.e. the deep
  node's reaction time including message transport;
- deep_loop_rtf: simulated seconds per wall second of each whole episode.
Prints scan_to_cmd_p50_ms, scan_to_cmd_p99_ms and deep_loop_rtf (median over episodes).
"""
import argparse
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from roslaunchless import REPO, StackError  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/bench loop")
    p.add_argument("--scenario", default=None, help="default: the first E6 test scenario")
    p.add_argument("--method", default="proposed", choices=["proposed", "gc", "tc"])
    p.add_argument("--model-dir", default=None)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--out", default=os.path.join(REPO, "build", "bench", "loop"))
    args = p.parse_args(argv)
    sys.path.insert(0, REPO)
    from worlds import generator
    scenario = args.scenario
    if scenario is None:
        name = generator.scenario_name("E6", "test", 0)
        scenario = os.path.join(args.out, name + ".yaml")
        os.makedirs(args.out, exist_ok=True)
        generator.write_scenario(generator.generate("E6", generator.suite_seeds("E6", "test")[0], name=name), scenario)
    from episode_worker import Worker
    lock = threading.Lock()
    arrivals = {"scan": [], "cmd": []}

    def stamp(kind):
        def cb(_raw):
            with lock:
                arrivals[kind].append(time.perf_counter())
        return cb
    worker = None
    try:
        worker = Worker(os.path.join(args.out, "logs"), scenario, "foyer", 2.0, args.method, args.model_dir)
        import rospy
        hints = dict(queue_size=100, tcp_nodelay=True)
        rospy.Subscriber("/scan", rospy.AnyMsg, stamp("scan"), **hints)   # raw: arrival times only
        rospy.Subscriber("/cmd_vel", rospy.AnyMsg, stamp("cmd"), **hints)
        latencies, rtfs, missed = [], [], 0
        for i in range(args.episodes):
            with lock:
                arrivals["scan"].clear()
                arrivals["cmd"].clear()
            t0 = time.perf_counter()
            res = worker.run({"name": f"bench{i}", "scenario": scenario, "method": args.method,
                              "bag": os.path.join(args.out, f"bench{i}.bag")}, episode_timeout=600)
            wall = time.perf_counter() - t0
            if not res.get("ok"):
                raise StackError(res.get("error", "episode failed"))
            rtfs.append(res["duration_s"] / wall)
            missed += int(res.get("missed_deadlines", 0))
            with lock:
                scans, cmds = np.array(arrivals["scan"]), np.array(arrivals["cmd"])
            idx = np.searchsorted(cmds, scans)  # first command after each scan
            ok = idx < len(cmds)
            latencies.extend(((cmds[idx[ok]] - scans[ok]) * 1e3).tolist())
            print(f"-- episode {i}: {res['outcome']}, {res['duration_s']:.1f} s simulated in {wall:.2f} s "
                  f"(rtf {rtfs[-1]:.1f}), missed deadlines {res.get('missed_deadlines', 0)}", flush=True)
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
