"""scripts/navigate: runs one scenario through the ROS stack headless and reports it.

Until the global planner and the learned controllers land (issues 3-6), the only
controller is `wander`, the simulator's trivial reactive controller: it shows the world,
the lockstep loop and the recording working end to end, not navigation.
"""
import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from roslaunchless import BIN, REPO, Stack, StackError  # noqa: E402

TOPICS = ["/clock", "/scan", "/odom", "/tf", "/tf_static", "/tracked_persons", "/sim/state", "/cmd_vel", "/map"]


def parse_args():
    p = argparse.ArgumentParser(prog="scripts/navigate", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml"),
                   help="scenario YAML (default: worlds/scenarios/foyer_default.yaml)")
    p.add_argument("--method", default="wander", choices=["wander"],
                   help="controller (only 'wander' exists until the planner and models land)")
    p.add_argument("--out", default=None, help="output folder (default: results/navigate/<scenario name>)")
    p.add_argument("--realtime", action="store_true", help="free-running at wall-clock speed instead of lockstep")
    p.add_argument("--no-record", action="store_true", help="do not write a bag")
    return p.parse_args()


def summarize(bag_path):
    import rosbag
    ticks = 0
    distance = 0.0
    last = None
    min_person = math.inf
    state = None
    with rosbag.Bag(bag_path) as bag:
        for _, msg, _ in bag.read_messages(topics=["/sim/state"]):
            ticks += 1
            p = msg.robot_pose.position
            if last is not None:
                distance += math.hypot(p.x - last[0], p.y - last[1])
            last = (p.x, p.y)
            for person in msg.persons:
                min_person = min(min_person, math.hypot(person.pose.position.x - p.x, person.pose.position.y - p.y))
            state = msg
    return ticks, distance, min_person, state


def main():
    args = parse_args()
    scenario = os.path.abspath(args.scenario)
    check = os.path.join(BIN, "scenario_check")
    import subprocess
    result = subprocess.run([check, "--map-dir", os.path.join(REPO, "worlds", "maps"), scenario],
                            capture_output=True, text=True)
    if result.returncode != 0:
        print(f"navigate: {(result.stderr or result.stdout).strip()}", file=sys.stderr)
        return 1
    name = os.path.splitext(os.path.basename(scenario))[0]
    out = os.path.abspath(args.out or os.path.join(REPO, "results", "navigate", name))
    os.makedirs(out, exist_ok=True)
    bag_path = os.path.join(out, f"{name}.bag")
    stack = Stack(os.path.join(out, "logs"))
    started = time.time()
    try:
        stack.start_master(use_sim_time=True)
        print(f"navigate: ROS master on {stack.uri}; scenario {scenario}; method {args.method}")
        stack.node("map_server", "map_server_node", {"map": os.path.join(REPO, "worlds", "maps", "foyer.yaml")})
        if not args.no_record:
            if os.path.exists(bag_path):
                os.remove(bag_path)
            stack.start("rosbag", ["rosbag", "record", "-O", bag_path, "--lz4", *TOPICS])
        # In lockstep the sim waits until the recorder is connected, so the bag holds every tick.
        sim = stack.node("sim", "sim_node", {"scenario": scenario, "map_dirs": os.path.join(REPO, "worlds", "maps"),
                                             "on_episode_end": "exit",
                                             "min_state_subscribers": 0 if args.no_record else 1,
                                             "lockstep": "false" if args.realtime else "true"})
        stack.node("controller", "trivial_controller_node", {"v": 0.4})
        last_report = time.time()
        while sim.poll() is None:
            for pname, proc, _ in stack.procs:
                if pname not in ("sim", "rosbag") and proc.poll() is not None:
                    raise StackError(f"{pname} exited with status {proc.returncode}: {stack.last_line(pname)}")
            if time.time() - last_report > 5:
                print(f"navigate: running ({time.time() - started:.0f} s wall)", flush=True)
                last_report = time.time()
            time.sleep(0.1)
        if sim.returncode != 0:
            raise StackError(f"sim_node failed: {stack.last_line('sim')}")
        print(f"navigate: {stack.last_line('sim')}")
    except StackError as err:
        print(f"navigate: {err}", file=sys.stderr)
        return 1
    finally:
        stack.close()
    wall = time.time() - started
    if args.no_record:
        print(f"navigate: done in {wall:.1f} s wall (no bag)")
        return 0
    ticks, distance, min_person, state = summarize(bag_path)
    if state is None:
        print(f"navigate: the bag {bag_path} holds no sim/state messages", file=sys.stderr)
        return 1
    goal_dist = math.hypot(state.goal.x - state.robot_pose.position.x, state.goal.y - state.robot_pose.position.y)
    print(f"navigate: {ticks} ticks recorded ({state.tick * 0.1:.1f} s simulated) in {wall:.1f} s wall")
    print(f"navigate: distance travelled {distance:.2f} m, final distance to goal {goal_dist:.2f} m, "
          f"contact events {state.contact_events}, tipped {'yes' if state.tipped else 'no'}, "
          f"closest person {min_person:.2f} m, missed deadlines {state.missed_deadlines}")
    print(f"navigate: bag {bag_path} ({os.path.getsize(bag_path) / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
