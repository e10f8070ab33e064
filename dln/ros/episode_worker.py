"""One worker of collection/evaluation: a ROS master and the whole stack, started once,
running episode after episode (docs/architecture.md, episodes without restarts).

Protocol: the parent writes one JSON task per line on stdin
  {"name": ..., "scenario": PATH, "method": "expert"|"baseline", "bag": PATH}
and reads one JSON result per line on stdout; a result's "failure" is the global planner's
reason when it gave up on the goal (the episode is then ended at once, its bag written and
scored as not reached), else "", and its "clock" is "lockstep" or "free" (the simulator's).
With --controller external (dln/ros/external_controller.py) a failed controller makes the
episode's outcome "controller failed" and its result "fatal": the worker exits after it,
its stack reaped, and the parent starts a fresh one. Logs go to stderr. The first line out is
{"ready": true, "pids": [...]} (the PIDs of the nodes, so the parent can reap them even
if this process is killed), with "warning": a line when the stack could have no network
namespace of its own (roslaunchless.own_network) and listens beyond loopback. A worker whose
parent dies (a killed Dask worker or pool) ends itself and its nodes (watch_parent).
"""
import argparse
import json
import os
import signal
import sys
import threading
import time

from dln.ros import external_controller as X
from dln.episodes.options import name_values
from dln.ros.roslaunchless import REPO, Stack, StackError, exposure_warning, own_network
from dln.worlds import map_search

DEEP_METHODS = ("proposed", "gc", "tc")
RECORDER = "/recorder"   # episode_recorder_node: its ~topics are every topic an episode bag holds


def log(*args):
    print("worker:", *args, file=sys.stderr, flush=True)


def watch_parent(on_orphan, interval=1.0):
    """Calls on_orphan() from a daemon thread once this process's parent is gone (the process
    is then re-parented, and its parent PID changes): a stack whose Dask worker or pool was
    killed must not live on. Start it after own_network (which needs a single thread)."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(interval)
        on_orphan()
    thread = threading.Thread(target=watch, name="orphan-watchdog", daemon=True)
    thread.start()
    return thread


def end_orphan(grace=15.0):
    """watch_parent's action: SIGTERM to this process, whose Stack reaps every node it started
    and exits (roslaunchless.Stack._on_signal); a main thread that does not get there within
    `grace` seconds is cut short."""
    log("the parent process is gone: ending the stack")
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(grace)
    os._exit(1)


class EpisodeRunner:
    """Runs episodes on a graph that is already up (sim paused between episodes, planner,
    controller, episode_recorder_node): sends the goal, starts the episode with
    sim/load_scenario, waits for its end, has the recorder write the episode's bag, and
    returns the referee's metrics of that bag. When the global planner reports FAILED for
    the goal (global_plan/status), the episode is ended at once with sim/end_episode
    (outcome "aborted", not reached) and the result's "failure" holds the planner's reason.
    Used by Worker (its own master and nodes) and by the rostest scenario checks (nodes from
    the .test file). `watch`: an external_controller.ExternalController, whose failure ends
    the episode the same way (outcome "controller failed")."""

    def __init__(self, controller, alive=None, recorder=RECORDER, goal_subscribers=2, watch=None):
        import rospy
        from geometry_msgs.msg import PoseStamped
        from deep_local_nav.msg import EpisodeEvent, PlannerStatus
        from deep_local_nav.srv import EndEpisode, LoadScenario, RecordEpisode
        self.rospy = rospy
        self.PoseStamped = PoseStamped
        self.EpisodeEvent = EpisodeEvent
        self.alive = alive or (lambda: None)
        self.watch = watch
        self.events = {}
        self.status = None
        self.failed = None   # the planner's FAILED status of the current goal
        rospy.Subscriber("/sim/episode", EpisodeEvent, self._on_event, queue_size=100)
        rospy.Subscriber("/global_plan/status", PlannerStatus, self._on_status, queue_size=100)
        self.goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        rospy.wait_for_service("/sim/load_scenario", timeout=30.0)
        self.load = rospy.ServiceProxy("/sim/load_scenario", LoadScenario, persistent=True)
        rospy.wait_for_service("/sim/end_episode", timeout=30.0)
        self.end = rospy.ServiceProxy("/sim/end_episode", EndEpisode, persistent=True)
        self.end(0, "")  # connects now (episode 0 never runs): the call that ends an episode is then quick
        try:
            rospy.wait_for_service(recorder + "/record_episode", timeout=30.0)
        except rospy.ROSException:
            raise StackError(f"no episode recorder: {recorder}/record_episode did not appear within 30 s "
                             "(start episode_recorder_node as 'recorder')") from None
        self.record = rospy.ServiceProxy(recorder + "/record_episode", RecordEpisode, persistent=True)
        self._wait(lambda: self.goal_pub.get_num_connections() >= goal_subscribers, 60.0,
                   f"the planner and {controller} to subscribe the goal")
        time.sleep(1.5)  # their other subscriptions connect asynchronously; a missed tick costs a deadline

    def _on_event(self, e):
        self.events[(e.episode, e.event)] = e

    def _on_status(self, s):
        self.status = s
        if s.state == s.FAILED and self.failed is None:
            self.failed = s

    def _wait(self, predicate, timeout, what, poll=0.002):
        deadline = time.time() + timeout
        while not predicate():
            self.alive()
            if time.time() > deadline:
                raise StackError(f"timed out after {timeout:.0f} s waiting for {what}")
            time.sleep(poll)

    def _stopping(self):
        """Why the running episode is to end now: the planner's FAILED reason, or the
        external controller's failure; None while neither."""
        if self.failed is not None:
            return " ".join(self.failed.reason.split()) or "the global planner failed (no reason given)"
        return self.watch.problem() if self.watch else None

    def run(self, scenario_path, goal_xy, episode_timeout, bag=None):
        """One episode of the scenario file; {"ok": False, "error"} when the sim refuses it.
        Without `bag`, the episode's bag is a temporary file, removed once scored."""
        import tempfile
        from deep_local_nav.msg import PlannerStatus
        if self.watch:   # a controller that cannot drive: the episode is not even loaded
            early = self.watch.before_episode()
            if early:
                return X.failed_result(early)
        goal = self.PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = goal_xy[0], goal_xy[1]
        goal.pose.orientation.w = 1.0
        self.status = None
        self.goal_pub.publish(goal)
        self._wait(lambda: self.status is not None and self.status.state == PlannerStatus.PLANNING
                   and abs(self.status.goal.x - goal.pose.position.x) < 1e-6
                   and abs(self.status.goal.y - goal.pose.position.y) < 1e-6, 10.0, "the planner to take the goal")
        self.failed = None  # from here on, a FAILED status is about this goal
        wall0 = time.time()
        reply = self.load(scenario_path)
        if not reply.ok:
            return {"ok": False, "error": reply.message}
        if self.watch:
            self.watch.arm()
        ended = (reply.episode, self.EpisodeEvent.ENDED)
        started = (reply.episode, self.EpisodeEvent.STARTED)
        # a whole episode: polled every 20 ms (2 ms would cost the busy machine ~1% for nothing)
        self._wait(lambda: (ended in self.events and started in self.events) or self._stopping() is not None,
                   episode_timeout, "the episode to end", poll=0.02)
        failure = ""
        controller_failed = False
        if ended not in self.events:  # the planner gave up on the goal, or the controller failed: end it now
            failure = self._stopping()
            controller_failed = self.failed is None
            try:
                # refused when the episode has just ended by itself, or (a lockstep sim still
                # waiting for a cmd_vel publisher) never started
                ending = self.end(reply.episode, failure)
            except self.rospy.ServiceException as e:
                raise StackError(f"sim/end_episode: {e}") from None
            if controller_failed and not ending.ok and started not in self.events:
                return X.failed_result(failure, time.time() - wall0)
            self._wait(lambda: ended in self.events and started in self.events, 10.0,
                       "the sim to end the episode", poll=0.02)
        end_event, start_event = self.events[ended], self.events[started]
        if end_event.outcome != "aborted":
            failure = ""  # it ended by itself (reached, tipped, timeout) before the end took effect
            controller_failed = False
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
        result = {"ok": True, "outcome": end_event.outcome, "duration_s": round(end_event.duration, 2),
                  "ticks": end_event.ticks, "bag": bag, "bag_bytes": written.bytes if bag else 0,
                  "wall_s": round(time.time() - wall0, 2), **metrics, "failure": failure}
        if controller_failed:   # scored as the aborted episode it was, named for why
            result["outcome"] = X.OUTCOME
        return result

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
                 lockstep=True, controller_cpus=None, navstack_params=None, policy_form="auto", planner_params=None,
                 map_dirs=(), dagger_policy="proposed", dagger_params=None, controller_cmd=None,
                 controller_timeout=X.DEFAULT_TIMEOUT):
        """first_map: the map the map server serves, a map YAML or a scenario's `map` value
        looked up as the sim does (dln/worlds/map_search.py: beside first_scenario, then
        map_dirs, $DLN_MAP_DIR, worlds/maps); None: first_scenario's own map. Every task's
        scenario must name the same map file.
        controller: navstack (serves the tasks' expert / baseline methods), a deep
        policy (proposed, gc, tc) run by deep_nav_node from model_dir (default models/METHOD),
        or dagger: the deep policy `dagger_policy` drives with the privileged expert answering
        every tick beside it and dagger_mux_node choosing whose answer is executed
        (dagger_params: its private parameters, e.g. {"beta": "0.5"}); the bag then holds
        dagger/label.
        controller_cpus: pin the controller node to these CPUs (roslaunchless.controller_cpus).
        navstack_params: more private parameters of navstack_node ({"expert/social_weight": "9"}).
        policy_form: deep_nav_node's ~policy_form (auto, stock or accelerated).
        planner_params: more private parameters of global_planner_node ({"obstacle_layer": "false"}).
        controller external: none of the project's controllers; the shell command
        controller_cmd runs instead (external_controller.ExternalController, failing an
        episode after controller_timeout wall seconds without cmd_vel); `lockstep` says
        whether it answers each tick (else the sim runs free at real-time pace)."""
        self.controller = controller
        self.lockstep = lockstep
        self.external = None
        self.map_dirs = map_search.search_dirs(map_dirs)
        self.map_yaml = os.path.realpath(self._scenario_map(first_scenario, None if first_map is None else
                                                            {"map": first_map}))
        self.stack = Stack(log_dir)
        self.stack.start_master(use_sim_time=False)
        os.environ["ROS_MASTER_URI"] = self.stack.uri
        import rospy
        # The worker's own waits are wall-clock deadlines: initialised before /use_sim_time is
        # set, its rospy keeps wall time and does not subscribe /clock, which would wake this
        # process (and cost a rospy delivery) on every tick. Every node starts after the param.
        rospy.init_node("episode_worker", anonymous=True, disable_signals=True)
        self.stack.set_param("/use_sim_time", True)
        self.map_proc = self.stack.node("map_server", "map_server_node", {"map": self.map_yaml})
        self.stack.node("sim", "sim_node", {
            "scenario": first_scenario, "map_dirs": ":".join(self.map_dirs), "start_paused": "true",
            "on_episode_end": "pause",
            "min_state_subscribers": 1, "lockstep_timeout": lockstep_timeout, "lockstep": "true" if lockstep else "false"})
        self.stack.node("global_planner", "global_planner_node", dict(planner_params or {}))
        goal_subscribers = 2   # planner, controller
        if controller == "navstack":
            self.stack.node("navstack", "navstack_node", {"mode": "expert", **(navstack_params or {})},
                            cpus=controller_cpus)
        elif controller in DEEP_METHODS:
            self._deep_node(controller, model_dir, lockstep, policy_form, controller_cpus)
        elif controller == "dagger":
            if dagger_policy not in DEEP_METHODS:
                raise StackError(f"unknown dagger policy {dagger_policy!r} ({', '.join(DEEP_METHODS)})")
            stamped = {"publish_stamped": "true"}
            # the learner's own recovery off: its pinned states are the expert's to label
            self._deep_node(dagger_policy, model_dir, lockstep, policy_form, controller_cpus,
                            {**stamped, "recovery": "false"},
                            {"cmd_vel": "learner/cmd_vel", "cmd_vel/stamped": "learner/cmd_vel/stamped"})
            self.stack.node("navstack", "navstack_node", {"mode": "expert", **stamped, **(navstack_params or {})},
                            remaps={"cmd_vel": "expert/cmd_vel", "cmd_vel/stamped": "expert/cmd_vel/stamped"})
            self.stack.node("dagger_mux", os.path.join(REPO, "nodes", "dagger_mux_node"), dict(dagger_params or {}))
            goal_subscribers = 4   # planner, learner, expert, mux
        elif controller == X.METHOD:
            if not controller_cmd:
                raise StackError(f"controller {X.METHOD} needs a command (--controller-cmd)")
            self.external = X.ExternalController(self.stack, controller_cmd, controller_timeout, controller_cpus)
            goal_subscribers = 1   # the planner: the user's controller need not read the goal
        else:
            raise StackError(f"unknown controller {controller!r} (navstack, {', '.join(DEEP_METHODS)}, dagger, "
                             f"{X.METHOD})")
        self.stack.node(RECORDER.lstrip("/"), "episode_recorder_node")
        # the external controller's exit is the episode's failure (the watch), not the stack's
        alive = (lambda: self.stack.check_alive(ignore=(X.NAME,))) if self.external else self.stack.check_alive
        self.runner = EpisodeRunner(controller, alive=alive, goal_subscribers=goal_subscribers, watch=self.external)

    def _deep_node(self, method, model_dir, lockstep, policy_form, cpus, extra=None, remaps=None):
        params = {"method": method, "lockstep": "true" if lockstep else "false", **(extra or {})}
        if model_dir:
            params["model_dir"] = model_dir
        if policy_form != "auto":
            params["policy_form"] = policy_form
        self.stack.node("deep_nav", os.path.join(REPO, "nodes", "deep_nav_node"), params, remaps=remaps, cpus=cpus)

    def pids(self):
        return [p.pid for _, p, _ in self.stack.procs]

    def exposure(self, why):
        """roslaunchless.exposure_warning for this stack, this process's rospy client included."""
        return exposure_warning(why, [("episode_worker", os.getpid())] + self.stack.named_pids())

    def _scenario_map(self, path, scenario=None):
        """The map YAML of a scenario file, found as the sim finds it; StackError if nowhere."""
        if scenario is None:
            import yaml
            with open(path) as f:
                scenario = yaml.safe_load(f)
        try:
            return map_search.resolve_map(scenario.get("map", "foyer"), path, self.map_dirs)
        except map_search.MapNotFound as e:
            raise StackError(str(e)) from None

    def run(self, task, episode_timeout):
        import yaml
        from dln.worlds.generator.validation import size_problem
        with open(task["scenario"]) as f:
            scenario = yaml.safe_load(f)
        too_large = size_problem(scenario, task["scenario"])
        if too_large:  # refused before the sim loads it: such an episode would run for hours
            return {"ok": False, "name": task["name"], "error": too_large}
        map_yaml = os.path.realpath(self._scenario_map(task["scenario"], scenario))
        if map_yaml != self.map_yaml:
            raise StackError(f"{task['scenario']}: map: {map_yaml} is not the worker's map {self.map_yaml}")
        if self.controller == "navstack":
            self.runner.rospy.set_param("/navstack/mode", task["method"])
        result = self.runner.run(task["scenario"], scenario["goal"], episode_timeout, task["bag"])
        if result.get("ok"):
            result.update(name=task["name"], method=task["method"], clock=X.clock_name(self.lockstep))
            if result["outcome"] == X.OUTCOME:   # this stack ends: the parent starts a fresh one
                result["fatal"] = True
        return result

    def close(self):
        self.stack.close()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--log-dir", required=True)
    parser.add_argument("--first-scenario", required=True)
    parser.add_argument("--map", default=None, help="map YAML or name (default: the first scenario's map)")
    parser.add_argument("--map-dir", action="append", default=[], help="map folder searched after the scenario's "
                        "own (repeatable, ':'-separated allowed), before $DLN_MAP_DIR and worlds/maps")
    parser.add_argument("--episode-timeout", type=float, default=120.0)
    parser.add_argument("--lockstep-timeout", type=float, default=2.0)
    parser.add_argument("--controller", default="navstack", help="navstack, proposed, gc, tc, dagger or external")
    parser.add_argument("--dagger-policy", default="proposed", help="with --controller dagger: the learner")
    parser.add_argument("--dagger-param", action="append", default=[], metavar="NAME=VALUE",
                        help="with --controller dagger: a dagger_mux_node parameter (beta, segment, ...)")
    parser.add_argument("--model-dir", default=None)
    parser.add_argument("--navstack-param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--policy-form", default="auto", choices=("auto", "stock", "accelerated"))
    parser.add_argument("--planner-param", action="append", default=[], metavar="NAME=VALUE")
    X.add_arguments(parser)
    args = parser.parse_args()
    out = sys.stdout
    sys.stdout = sys.stderr  # keep the protocol channel clean of stray prints
    try:
        navstack_params = name_values("--navstack-param", args.navstack_param)
        planner_params = name_values("--planner-param", args.planner_param)
        dagger_params = name_values("--dagger-param", args.dagger_param)
        why = own_network()   # first: before any socket or thread of this process
        watch_parent(end_orphan)
        worker = Worker(args.log_dir, args.first_scenario, args.map, args.lockstep_timeout, args.controller,
                        args.model_dir, navstack_params=navstack_params, policy_form=args.policy_form,
                        planner_params=planner_params, map_dirs=args.map_dir, dagger_policy=args.dagger_policy,
                        dagger_params=dagger_params, lockstep=args.controller != X.METHOD or args.controller_lockstep,
                        controller_cmd=args.controller_cmd, controller_timeout=args.controller_timeout)
    except Exception as err:  # noqa: BLE001 - reported to the parent as one line
        out.write(json.dumps({"ready": False, "error": str(err)}) + "\n")
        out.flush()
        return 1
    ready = {"ready": True, "pids": worker.pids()}
    warning = worker.exposure(why) if why else None
    if warning:
        log("warning:", warning)
        ready["warning"] = warning
    out.write(json.dumps(ready) + "\n")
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
            if result.get("fatal"):
                log(result.get("error") or result.get("failure"))
                return 1
    finally:
        worker.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
