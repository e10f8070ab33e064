"""ros_loop_rtf: sim_node in lockstep with trivial_controller_node, on a real ROS master.

Measures simulated seconds per wall second from /clock over a fixed wall window, after a
warm-up, and prints "ros_loop_rtf: Y" (median of the repeats).
"""
import argparse
import os
import re
import statistics
import sys
import time

from dln.ros.roslaunchless import REPO, Stack


RTF_LINE = re.compile(r"real-time factor ([0-9.]+)")


def measure(scenario, seconds, log_dir):
    """Runs the loop for `seconds` wall seconds; sim_node reports its own real-time factor
    (after a warm-up) when it shuts down."""
    stack = Stack(log_dir)
    try:
        stack.start_master(use_sim_time=True)
        stack.node("map_server", "map_server_node", {"map": os.path.join(REPO, "worlds/maps/foyer.yaml")})
        stack.node("sim", "sim_node", {"scenario": scenario, "map_dirs": os.path.join(REPO, "worlds/maps")})
        stack.node("controller", "trivial_controller_node", {"v": 0.3})
        end = time.time() + seconds
        while time.time() < end:
            stack.check_alive()
            time.sleep(0.1)
    finally:
        stack.close()
    with open(os.path.join(log_dir, "sim.log")) as f:
        found = RTF_LINE.findall(f.read())
    if not found:
        raise SystemExit(f"bench: sim_node reported no real-time factor; see {log_dir}/sim.log")
    return float(found[-1])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenario")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--log-dir", default=os.path.join(REPO, "build", "bench", "logs"))
    args = parser.parse_args()
    rtfs = []
    for i in range(args.repeats):
        rtf = measure(os.path.abspath(args.scenario), args.seconds, args.log_dir)
        rtfs.append(rtf)
        print(f"repeat {i + 1}: lockstep sim + controller over ROS: rtf {rtf:.0f}", flush=True)
    print(f"ros_loop_rtf: {statistics.median(rtfs):.0f}")


if __name__ == "__main__":
    main()
