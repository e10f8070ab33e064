"""scripts/navigate: runs one scenario through the whole ROS stack and reports the paper's metrics.

It starts a ROS master on a free 127.0.0.1 port and every node as a plain process (the
collection/evaluation worker of dln/ros/episode_worker.py, in-process): map server,
sim, global planner and the controller (deep_nav_node with the shipped policy, or
navstack_node), records the episode's bag, then scores it (dln/evaluation/referee.py) and draws
the trajectory. The scenario's map may be any map_server map (YAML + image): it is looked up
beside the scenario, then in --map-dir, $DLN_MAP_DIR and worlds/maps (dln/worlds/map_search.py).
When the global planner gives up on the goal, the episode stops at once and navigate exits
with the planner's reason. --method external runs your own controller command instead of the
project's controllers (dln/ros/external_controller.py, docs/external_controller.md); when it
fails (exits, or publishes no cmd_vel in time) navigate exits with one line naming it. Every process it started is reaped on success, failure and Ctrl-C.
The stack runs in a network namespace of its own with only loopback (roslaunchless.own_network;
$DLN_NETNS=0 turns that off; where the kernel refuses, one warning line names the ports open
beyond loopback). A scenario with more people or obstacles than the simulator can carry
(dln/worlds/generator/validation.py: MAX_PEOPLE, MAX_OBSTACLES) is refused in one line.
"""
import argparse
import math
import os
import sys
import time

from dln.episodes.options import OptionError, name_values
from dln.ros import external_controller as X
from dln.ros.roslaunchless import BIN, REPO, StackError, own_network

METHODS = ("proposed", "gc", "tc", "navstack", "expert", X.METHOD)
DEFAULT_SCENARIO = os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml")


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/navigate", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=None, help="scenario YAML (default: worlds/scenarios/foyer_default.yaml)")
    p.add_argument("--suite", default=None, help="run a test scenario of this suite (E4-E7) instead")
    p.add_argument("--index", type=int, default=0, help="which scenario of --suite's test split (default 0)")
    p.add_argument("--method", default="proposed", choices=METHODS,
                   help="controller: proposed (default), gc, tc (shipped policies), navstack (the Nav. Stack "
                        "baseline), expert (the privileged demonstrator) or external (--controller-cmd)")
    p.add_argument("--model-dir", default=None, help="policy folder (default models/METHOD)")
    p.add_argument("--policy-form", default="auto", choices=("auto", "stock", "accelerated"),
                   help="auto (default): the accelerated form where its kernels load, else the stock float32 file")
    p.add_argument("--map-dir", action="append", default=[], metavar="DIR",
                   help="folder of map_server maps (YAML + image) that the scenario may name, searched after the "
                   "scenario's own folder and before $DLN_MAP_DIR and worlds/maps (repeatable; DIR may be "
                   "':'-separated)")
    p.add_argument("--planner-param", action="append", default=[], metavar="NAME=VALUE",
                   help="a global_planner_node parameter (repeatable), e.g. obstacle_layer=false for the paper's "
                        "plan once on the static map (docs/planner.md)")
    p.add_argument("--out", default=None, help="output folder (default results/navigate/SCENARIO_METHOD)")
    p.add_argument("--realtime", action="store_true", help="free-running at wall-clock speed instead of lockstep")
    p.add_argument("--no-record", action="store_true", help="do not keep the bag (it is still scored)")
    p.add_argument("--no-pin", action="store_true", help="do not give the controller a CPU of its own "
                   "(default: the last CPU, with two or more)")
    p.add_argument("--gui", action="store_true", help="also start rviz (scripts/rviz/deep_local_nav.rviz); "
                   "best with --realtime")
    r = p.add_argument_group("real robot (--robot): map server, planner and controller only, wall time")
    r.add_argument("--robot", action="store_true", help="run against a robot's topics instead of the simulator")
    r.add_argument("--map", default=os.path.join(REPO, "worlds", "maps", "foyer.yaml"), help="map_server YAML")
    r.add_argument("--goal", nargs=2, type=float, metavar=("X", "Y"), help="goal in the map frame (else from rviz)")
    r.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                   help="topic remapping for every node started, e.g. scan:=/front/scan (repeatable)")
    r.add_argument("--people-poses", default=None, metavar="TOPIC",
                   help="start people_adapter_node on this geometry_msgs/PoseArray topic")
    r.add_argument("--own-master", action="store_true", help="start a private master on 127.0.0.1 "
                   "(bag replays, tests) instead of using ROS_MASTER_URI")
    r.add_argument("--duration", type=float, default=0.0, help="stop after this many wall seconds (0: Ctrl-C)")
    X.add_arguments(p)
    args = p.parse_args(argv)
    problem = X.arguments_problem(args, [args.method])
    if problem:
        p.error(problem)
    try:
        args.planner_params = name_values("--planner-param", args.planner_param)
    except OptionError as e:
        p.exit(2, f"navigate: error: {e}\n")
    return args


def _map_problem(scn, scenario, map_dirs):
    """One line when the scenario's map is found but no episode can run on it (no free cell:
    the simulator would wait for it forever), else None; a map that is not found is named
    later, by scenario_check."""
    if not isinstance(scn, dict):
        return None
    from dln.worlds import map_search
    from dln.worlds.generator import ScenarioError, load_map
    try:
        load_map(map_search.resolve_map(scn.get("map", "foyer"), scenario, map_dirs))
    except (map_search.MapNotFound, ScenarioError) as e:
        return f"{scenario}: map: {e}" if isinstance(e, ScenarioError) else None
    return None


def isolate(args):
    """roslaunchless.own_network for the simulated stack: None when it has a namespace of its
    own (or $DLN_NETNS=0), else why not. rviz on a display reached over TCP (DISPLAY=host:N,
    as ssh -X sets) needs the machine's network, so --gui there keeps it."""
    display = os.environ.get("DISPLAY", "")
    if args.gui and display.split(":", 1)[0] not in ("", "unix"):
        return f"the stack shares this machine's network (--gui on DISPLAY={display})"
    return own_network()


def fail(msg):
    print(f"navigate: error: {msg}", file=sys.stderr, flush=True)
    return 1


def resolve_scenario(args):
    if args.suite:
        from dln.worlds import generator
        try:
            seeds = generator.suite_seeds(args.suite, "test")
        except (KeyError, ValueError) as e:
            raise ValueError(f"--suite {args.suite}: {e}")
        if not 0 <= args.index < len(seeds):
            raise ValueError(f"--index {args.index}: suite {args.suite} has {len(seeds)} test scenarios")
        name = generator.scenario_name(args.suite, "test", args.index)
        path = os.path.join(REPO, "worlds", "generated", f"{args.suite}_test", name + ".yaml")
        if not os.path.exists(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)
            generator.write_scenario(generator.generate(args.suite, seeds[args.index], name=name), path)
        return path
    return os.path.abspath(args.scenario or DEFAULT_SCENARIO)


def run_robot(args):
    """--robot: the navigation nodes against external topics in wall time, until Ctrl-C."""
    import socket
    import urllib.parse
    from dln.ros.roslaunchless import Stack
    if not os.path.exists(args.map):
        return fail(f"{args.map}: no such map file")
    remaps = {}
    for item in args.remap:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            return fail(f"--remap {item}: expected FROM:=TO")
        remaps[src] = dst
    deep = args.method in ("proposed", "gc", "tc")
    if args.method == "expert":
        return fail("--robot: the expert needs the simulator's ground truth; use proposed, gc, tc or navstack")
    if args.method == X.METHOD:
        return fail(f"--robot: --method {X.METHOD} is for the simulator; on a robot, start your controller "
                    "yourself beside --robot's map server and planner (docs/external_controller.md)")
    if deep:
        from dln.learning import policy as P
        try:
            _, card = P.load_policy(args.model_dir or os.path.join(REPO, "models", args.method), method=args.method,
                                    form=args.policy_form)
        except P.ModelError as e:
            return fail(str(e))
    out = os.path.abspath(args.out or os.path.join(REPO, "results", "robot"))
    stack = Stack(os.path.join(out, "logs"))
    try:
        if args.own_master:
            stack.start_master(use_sim_time=False)
        else:
            uri = os.environ.get("ROS_MASTER_URI", "")
            u = urllib.parse.urlparse(uri)
            try:
                socket.create_connection((u.hostname, u.port), timeout=2.0).close()
            except (OSError, TypeError, ValueError):
                return fail(f"no ROS master at ROS_MASTER_URI={uri!r} (start the robot's, or use --own-master)")
            stack.uri = uri
            stack.env["ROS_MASTER_URI"] = uri
        print(f"navigate: robot mode on {stack.uri}; map {args.map}; method {args.method}"
              + (f"; remaps {' '.join(args.remap)}" if args.remap else ""), flush=True)
        if deep:
            print(f"navigate: policy: {P.describe_loaded(card)}", flush=True)
            if card["loaded"].get("warning"):
                print(f"navigate: warning: {card['loaded']['warning']}", flush=True)
        stack.node("map_server", "map_server_node", {"map": args.map}, remaps)
        stack.node("global_planner", "global_planner_node", args.planner_params, remaps)
        if deep:
            params = {"method": args.method, "lockstep": "false"}
            if args.model_dir:
                params["model_dir"] = args.model_dir
            if args.policy_form != "auto":
                params["policy_form"] = args.policy_form
            stack.node("deep_nav", os.path.join(REPO, "nodes", "deep_nav_node"), params, remaps)
        else:
            stack.node("navstack", "navstack_node", {"mode": "baseline"}, remaps)
        if args.people_poses:
            stack.node("people_adapter", os.path.join(REPO, "nodes", "people_adapter_node"),
                       {"input_type": "pose_array"}, dict(remaps, people_poses=args.people_poses))
        if args.gui:
            stack.start("rviz", ["rviz", "-d", os.path.join(REPO, "scripts", "rviz", "deep_local_nav.rviz")])
        if args.goal:
            stack.start("goal", ["rostopic", "pub", "-1", "move_base_simple/goal", "geometry_msgs/PoseStamped",
                                 "{header: {frame_id: map}, pose: {position: {x: %g, y: %g}, orientation: {w: 1.0}}}"
                                 % tuple(args.goal)])
        print("navigate: running; Ctrl-C stops every node started here", flush=True)
        t0 = time.time()
        while args.duration <= 0 or time.time() - t0 < args.duration:
            for name, proc, _ in stack.procs:
                if name != "goal" and proc.poll() is not None:
                    raise StackError(f"{name} exited with status {proc.returncode}: {stack.last_line(name)}")
            time.sleep(0.2)
        print("navigate: stopped after --duration", flush=True)
        return 0
    except StackError as e:
        return fail(str(e))
    except KeyboardInterrupt:
        print("navigate: interrupted; stopping every node started here", flush=True)
        return 130
    finally:
        stack.close()


def main(argv=None):
    args = parse_args(argv)
    if args.robot:
        return run_robot(args)
    import subprocess
    import yaml
    from dln.worlds import map_search
    try:
        netns = isolate(args)   # first: before any socket or thread of this process
    except StackError as e:
        return fail(str(e))
    try:
        scenario = resolve_scenario(args)
    except ValueError as e:
        return fail(str(e))
    for d in map_search.split_dirs(args.map_dir):
        if not os.path.isdir(d):
            return fail(f"--map-dir {d}: no such folder")
    map_dirs = map_search.search_dirs(args.map_dir)
    from dln.worlds import generator
    try:  # before scenario_check and any process: one line and status 2 for a file that is not UTF-8
        text = generator.read_text(scenario)
    except generator.ScenarioError as e:
        fail(str(e))
        return 2
    except OSError:
        text = None  # scenario_check names the problem (no such file, ...)
    from dln.worlds.generator.validation import size_problem
    too_large = size_problem(_yaml_or_none(text), scenario)
    if too_large:
        return fail(too_large)
    map_trouble = _map_problem(_yaml_or_none(text), scenario, map_dirs)
    if map_trouble:
        return fail(map_trouble)
    check = subprocess.run([os.path.join(BIN, "scenario_check")] + [a for d in map_dirs for a in ("--map-dir", d)]
                           + ["--", scenario], capture_output=True, text=True, encoding="utf-8", errors="replace")
    if check.returncode != 0:
        return fail((check.stderr or check.stdout).strip())
    deep = args.method in ("proposed", "gc", "tc")
    if deep:  # fail fast, before any process starts
        from dln.learning import policy as P
        try:
            _, card = P.load_policy(args.model_dir or os.path.join(REPO, "models", args.method), method=args.method,
                                    form=args.policy_form)
        except P.ModelError as e:
            return fail(str(e))
    scn = yaml.safe_load(text)
    try:
        map_yaml = map_search.resolve_map(scn.get("map", "foyer"), scenario, map_dirs)
    except map_search.MapNotFound as e:
        return fail(str(e))
    name = os.path.splitext(os.path.basename(scenario))[0]
    out = os.path.abspath(args.out or os.path.join(REPO, "results", "navigate", f"{name}_{args.method}"))
    os.makedirs(out, exist_ok=True)
    bag = os.path.join(out, f"{name}_{args.method}.bag")
    from dln.ros.episode_worker import Worker
    started = time.time()
    worker = None
    try:  # the worker's Stack reaps every process it started at exit, on SIGINT and SIGTERM too
        controller = "navstack" if args.method in ("navstack", "expert") else args.method
        external = args.method == X.METHOD
        lockstep = not args.realtime and (args.controller_lockstep or not external)
        from dln.ros.roslaunchless import controller_cpus
        worker = Worker(os.path.join(out, "logs"), scenario, map_yaml, 2.0, controller,
                        args.model_dir, lockstep=lockstep,
                        controller_cpus=None if args.no_pin else controller_cpus(), policy_form=args.policy_form,
                        map_dirs=map_dirs, planner_params=args.planner_params, controller_cmd=args.controller_cmd,
                        controller_timeout=args.controller_timeout)
        print(f"navigate: ROS master on {worker.stack.uri}; scenario {scenario}; method {args.method}"
              + (f" ({card['parameters']} parameters, trained on {card.get('training', {}).get('samples', '?')} "
                 f"samples)" if deep else "") + (", lockstep" if lockstep else ", real time"), flush=True)
        if external:
            print(f"navigate: controller {args.controller_cmd!r} (log {os.path.join(out, 'logs', X.NAME + '.log')})",
                  flush=True)
            print(f"navigate: {X.clock_line(lockstep)}", flush=True)
        if deep:
            print(f"navigate: policy: {P.describe_loaded(card)}", flush=True)
            if card["loaded"].get("warning"):
                print(f"navigate: warning: {card['loaded']['warning']}", flush=True)
        exposed = worker.exposure(netns) if netns else None
        if exposed:
            print(f"navigate: warning: {exposed}", flush=True)
        if args.gui:
            worker.stack.start("rviz", ["rviz", "-d", os.path.join(REPO, "scripts", "rviz", "deep_local_nav.rviz")])
        progress = Progress()
        import rospy
        rospy.Subscriber("/sim/state", rospy.AnyMsg, progress.on_state, queue_size=1)
        task = {"name": name, "scenario": scenario, "method": "baseline" if args.method == "navstack" else args.method,
                "bag": bag}
        limit = float(scn.get("time_limit", 90.0))
        result = worker.run(task, episode_timeout=limit * (1.0 if lockstep else 1.5) + 120.0)
        if not result.get("ok"):
            return fail(result.get("error", "episode failed"))
        if result["outcome"] == X.OUTCOME:
            return controller_failed(result, args.no_record)
        if result.get("failure"):
            if args.no_record:
                os.remove(bag)
            return fail(f"the global planner failed: {result['failure']}; episode stopped after "
                        f"{result['duration_s']:.1f} s simulated" + ("" if args.no_record else f" (bag {bag})"))
    except StackError as e:
        return fail(str(e))
    except KeyboardInterrupt:
        print("navigate: interrupted; stopping every process", file=sys.stderr, flush=True)
        return 130
    finally:
        if worker is not None:
            worker.close()
    wall = time.time() - started
    print(f"navigate: episode {result['outcome']} after {result['duration_s']:.1f} s simulated "
          f"({result['ticks']} ticks) in {wall:.1f} s wall, missed deadlines {result.get('missed_deadlines', 0)}")
    print("navigate: metrics: " + ", ".join([
        f"reached {'yes' if result.get('reached') else 'no'}",
        f"failure (tipped) {'yes' if result.get('tipped') else 'no'}",
        f"running time {result['duration_s']:.1f} s",
        f"distance {result.get('distance_m', 0):.2f} m",
        f"linear vel {result.get('linear_vel_mps', 0):.3f} m/s",
        f"C {result.get('c_events', 0)}", f"PC {result.get('pc_events', 0)}", f"PS {result.get('ps_events', 0)}",
        f"closest person {result['min_person_m']:.2f} m" if result.get("min_person_m") not in (None, "") else
        "no person",
        f"path/plan {result['path_ratio']:.2f}" if result.get("path_ratio") not in (None, "") else "no plan"]))
    png = os.path.join(out, f"{name}_{args.method}.png")
    from dln.worlds import render
    render.render_episode(dict(scn, map=map_yaml), bag, png,
                          subtitle=f"{args.method}: {result['outcome']} in {result['duration_s']:.1f} s, "
                                   f"{result.get('distance_m', 0):.1f} m")
    print(f"navigate: trajectory {png}")
    if args.no_record:
        os.remove(bag)
        print("navigate: bag not kept (--no-record)")
    else:
        print(f"navigate: bag {bag} ({os.path.getsize(bag) / 1e6:.1f} MB)")
    return 0


def controller_failed(result, no_record):
    """navigate's one line (and status 1) for an episode whose external controller failed;
    the bag, when the episode had ticked, is kept unless --no-record."""
    bag = result.get("bag")
    if bag and no_record and os.path.exists(bag):
        os.remove(bag)
    kept = bag and not no_record and os.path.exists(bag)
    ticked = f"; episode stopped after {result['duration_s']:.1f} s simulated" if result["ticks"] else ""
    return fail(f"{X.OUTCOME}: {result['failure']}{ticked}" + (f" (bag {bag})" if kept else ""))


def _yaml_or_none(text):
    """The YAML of a scenario's text, or None where it is missing or malformed (scenario_check
    then names the problem)."""
    import yaml
    try:
        return yaml.safe_load(text) if text is not None else None
    except yaml.YAMLError:
        return None


class Progress:
    """One line every 5 s of wall time while the episode runs."""

    def __init__(self):
        self.last = time.time()
        from deep_local_nav.msg import SimState
        self.SimState = SimState

    def on_state(self, raw):
        if time.time() - self.last < 5.0:  # raw (rospy.AnyMsg): decoded only when printed
            return
        self.last = time.time()
        s = self.SimState()
        s.deserialize(raw._buff)
        p = s.robot_pose.position
        print(f"navigate: t {s.tick * 0.1:5.1f} s, {math.hypot(s.goal.x - p.x, s.goal.y - p.y):5.2f} m to the goal, "
              f"v {s.robot_twist.linear.x:+.2f} m/s", flush=True)


if __name__ == "__main__":
    sys.exit(main())
