"""One worker of collection/evaluation: a ROS master and the whole stack, started once,
running episode after episode (docs/architecture.md, episodes without restarts).

Protocol: the parent writes one JSON task per line on stdin
  {"name": ..., "scenario": PATH, "method": "expert"|"baseline", "bag": PATH}
and reads one JSON result per line on stdout. Logs go to stderr. The first line out is
{"ready": true, "pids": [...]} (the PIDs of the nodes, so the parent can reap them even
if this process is killed).
"""
import argparse
import json
import os
import sys
import time

from dln.ros.roslaunchless import REPO, Stack, StackError

DEEP_METHODS = ("proposed", "gc", "tc")
MAP_DIR = os.path.join(REPO, "worlds", "maps")
RECORDER = "/recorder"   # episode_recorder_node: its ~topics are every topic an episode bag holds


def log(*args):
    print("worker:", *args, file=sys.stderr, flush=True)


class EpisodeRunner:
    """Runs episodes on a graph that is already up (sim paused between episodes, planner,
    controller, episode_recorder_node): sends the goal, starts the episode with
    sim/load_scenario, waits for its end, has the recorder write the episode's bag, and
    returns the referee's metrics of that bag. Used by Worker (its own master and nodes) and
    by the rostest scenario checks (nodes from the .test file)."""

    def __init__(self, controller, alive=None, recorder=RECORDER):
        import rospy
        from geometry_msgs.msg import PoseStamped
        from deep_local_nav.msg import EpisodeEvent, PlannerStatus
        from deep_local_nav.srv import LoadScenario, RecordEpisode
        self.rospy = rospy
        self.PoseStamped = PoseStamped
        self.EpisodeEvent = EpisodeEvent
        self.alive = alive or (lambda: None)
        self.events = {}
        self.status = None
        rospy.Subscriber("/sim/episode", EpisodeEvent, self._on_event, queue_size=100)
        rospy.Subscriber("/global_plan/status", PlannerStatus, self._on_status, queue_size=100)
        self.goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        rospy.wait_for_service("/sim/load_scenario", timeout=30.0)
        self.load = rospy.ServiceProxy("/sim/load_scenario", LoadScenario, persistent=True)
        try:
            rospy.wait_for_service(recorder + "/record_episode", timeout=30.0)
        except rospy.ROSException:
            raise StackError(f"no episode recorder: {recorder}/record_episode did not appear within 30 s "
                             "(start episode_recorder_node as 'recorder')") from None
        self.record = rospy.ServiceProxy(recorder + "/record_episode", RecordEpisode, persistent=True)
        self._wait(lambda: self.goal_pub.get_num_connections() >= 2, 60.0,
                   f"the planner and {controller} to subscribe the goal")
        time.sleep(1.5)  # their other subscriptions connect asynchronously; a missed tick costs a deadline

    def _on_event(self, e):
        self.events[(e.episode, e.event)] = e

    def _on_status(self, s):
        self.status = s

    def _wait(self, predicate, timeout, what, poll=0.002):
        deadline = time.time() + timeout
        while not predicate():
            self.alive()
            if time.time() > deadline:
                raise StackError(f"timed out after {timeout:.0f} s waiting for {what}")
            time.sleep(poll)

    def run(self, scenario_path, goal_xy, episode_timeout, bag=None):
        """One episode of the scenario file; {"ok": False, "error"} when the sim refuses it.
        Without `bag`, the episode's bag is a temporary file, removed once scored."""
        import tempfile
        from deep_local_nav.msg import PlannerStatus
        goal = self.PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = goal_xy[0], goal_xy[1]
        goal.pose.orientation.w = 1.0
        self.status = None
        self.goal_pub.publish(goal)
        self._wait(lambda: self.status is not None and self.status.state == PlannerStatus.PLANNING
                   and abs(self.status.goal.x - goal.pose.position.x) < 1e-6
                   and abs(self.status.goal.y - goal.pose.position.y) < 1e-6, 10.0, "the planner to take the goal")
        wall0 = time.time()
        reply = self.load(scenario_path)
        if not reply.ok:
            return {"ok": False, "error": reply.message}
        ended = (reply.episode, self.EpisodeEvent.ENDED)
        started = (reply.episode, self.EpisodeEvent.STARTED)
        # a whole episode: polled every 20 ms (2 ms would cost the busy machine ~1% for nothing)
        self._wait(lambda: ended in self.events and started in self.events, episode_timeout, "the episode to end",
                   poll=0.02)
        end_event, start_event = self.events[ended], self.events[started]
        path = bag
        if path is None:
            fd, path = tempfile.mkstemp(prefix="dln_episode_", suffix=".bag")
            os.close(fd)
        try:
            # every tick's /sim/state within 5 s; then 20 ms for the command answering the last
            # tick, which is filed 1 us after it (within end + 50 ms)
            try:
                written = self.record(start_event.header.stamp, end_event.header.stamp, end_event.ticks + 1, 5.0,
                                      0.02, 0.05, path, "lz4")
            except self.rospy.ServiceException as e:   # the recorder died or hung up
                raise StackError(f"episode recorder: {e}") from None
            if not written.ok:
                raise StackError(written.message)
            metrics = self._metrics(path)
        finally:
            if bag is None and os.path.exists(path):
                os.remove(path)
        return {"ok": True, "outcome": end_event.outcome, "duration_s": round(end_event.duration, 2),
                "ticks": end_event.ticks, "bag": bag, "bag_bytes": written.bytes if bag else 0,
                "wall_s": round(time.time() - wall0, 2), **metrics}

    @staticmethod
    def _metrics(path):
        """The referee's metrics (dln/evaluation/referee.py) of the episode's bag, plus the
        simulator's contact count."""
        from dln.evaluation import referee
        decoded = referee.read_bag(path)
        states = [msg for topic, msg in decoded if topic == "/sim/state"]
        if not states:
            return {}
        m = referee.score_messages(decoded)
        m["contact_events"] = states[-1].contact_events
        return m


class Worker:
    def __init__(self, log_dir, first_scenario, first_map, lockstep_timeout, controller="navstack", model_dir=None,
                 lockstep=True, controller_cpus=None, navstack_params=None, policy_form="auto", planner_params=None):
        """controller: navstack (serves the tasks' expert / baseline methods) or a deep
        policy (proposed, gc, tc) run by deep_nav_node from model_dir (default models/METHOD).
        controller_cpus: pin the controller node to these CPUs (roslaunchless.controller_cpus).
        navstack_params: more private parameters of navstack_node ({"expert/social_weight": "9"}).
        policy_form: deep_nav_node's ~policy_form (auto, stock or accelerated).
        planner_params: more private parameters of global_planner_node ({"obstacle_layer": "false"})."""
        self.controller = controller
        self.stack = Stack(log_dir)
        self.stack.start_master(use_sim_time=False)
        os.environ["ROS_MASTER_URI"] = self.stack.uri
        import rospy
        # The worker's own waits are wall-clock deadlines: initialised before /use_sim_time is
        # set, its rospy keeps wall time and does not subscribe /clock, which would wake this
        # process (and cost a rospy delivery) on every tick. Every node starts after the param.
        rospy.init_node("episode_worker", anonymous=True, disable_signals=True)
        self.stack.set_param("/use_sim_time", True)
        self.map_name = first_map
        self.map_proc = self.stack.node("map_server", "map_server_node", {"map": os.path.join(MAP_DIR, first_map + ".yaml")})
        self.stack.node("sim", "sim_node", {
            "scenario": first_scenario, "map_dirs": MAP_DIR, "start_paused": "true", "on_episode_end": "pause",
            "min_state_subscribers": 1, "lockstep_timeout": lockstep_timeout, "lockstep": "true" if lockstep else "false"})
        self.stack.node("global_planner", "global_planner_node", dict(planner_params or {}))
        if controller == "navstack":
            self.stack.node("navstack", "navstack_node", {"mode": "expert", **(navstack_params or {})},
                            cpus=controller_cpus)
        elif controller in DEEP_METHODS:
            params = {"method": controller, "lockstep": "true" if lockstep else "false"}
            if model_dir:
                params["model_dir"] = model_dir
            if policy_form != "auto":
                params["policy_form"] = policy_form
            self.stack.node("deep_nav", os.path.join(REPO, "nodes", "deep_nav_node"), params, cpus=controller_cpus)
        else:
            raise StackError(f"unknown controller {controller!r} (navstack, {', '.join(DEEP_METHODS)})")
        self.stack.node(RECORDER.lstrip("/"), "episode_recorder_node")
        self.runner = EpisodeRunner(controller, alive=self.stack.check_alive)

    def pids(self):
        return [p.pid for _, p, _ in self.stack.procs]

    def run(self, task, episode_timeout):
        import yaml
        with open(task["scenario"]) as f:
            scenario = yaml.safe_load(f)
        if scenario.get("map", "foyer") != self.map_name:
            raise StackError(f"scenario map {scenario.get('map')} != worker map {self.map_name}")
        if self.controller == "navstack":
            self.runner.rospy.set_param("/navstack/mode", task["method"])
        result = self.runner.run(task["scenario"], scenario["goal"], episode_timeout, task["bag"])
        if result.get("ok"):
            result.update(name=task["name"], method=task["method"])
        return result

    def close(self):
        self.stack.close()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--log-dir", required=True)
    parser.add_argument("--first-scenario", required=True)
    parser.add_argument("--map", default="foyer")
    parser.add_argument("--episode-timeout", type=float, default=120.0)
    parser.add_argument("--lockstep-timeout", type=float, default=2.0)
    parser.add_argument("--controller", default="navstack", help="navstack, proposed, gc or tc")
    parser.add_argument("--model-dir", default=None)
    parser.add_argument("--navstack-param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--policy-form", default="auto", choices=("auto", "stock", "accelerated"))
    parser.add_argument("--planner-param", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    navstack_params = dict(item.split("=", 1) for item in args.navstack_param)
    planner_params = dict(item.split("=", 1) for item in args.planner_param)
    out = sys.stdout
    sys.stdout = sys.stderr  # keep the protocol channel clean of stray prints
    try:
        worker = Worker(args.log_dir, args.first_scenario, args.map, args.lockstep_timeout, args.controller,
                        args.model_dir, navstack_params=navstack_params, policy_form=args.policy_form,
                        planner_params=planner_params)
    except Exception as err:  # noqa: BLE001 - reported to the parent as one line
        out.write(json.dumps({"ready": False, "error": str(err)}) + "\n")
        out.flush()
        return 1
    out.write(json.dumps({"ready": True, "pids": worker.pids()}) + "\n")
    out.flush()
    # Test hook: DLN_WORKER_FAULT="crash:NAME" or "hang:NAME" makes this worker die or hang
    # on that episode, so tests can check that the parent recovers.
    fault = os.environ.get("DLN_WORKER_FAULT", "")
    try:
        for line in sys.stdin:
            task = json.loads(line)
            if fault == f"crash:{task.get('name')}":
                os._exit(3)
            if fault == f"hang:{task.get('name')}":
                time.sleep(1e6)
            try:
                result = worker.run(task, args.episode_timeout)
            except StackError as err:
                result = {"ok": False, "name": task.get("name"), "error": str(err), "fatal": True}
                out.write(json.dumps(result) + "\n")
                out.flush()
                return 1
            out.write(json.dumps(result) + "\n")
            out.flush()
    finally:
        worker.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
