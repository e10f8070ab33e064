"""The external method: a user's own controller, one shell command, run against a worker's stack.

`scripts/navigate --method external --controller-cmd CMD` and `scripts/evaluate --methods
external --controller-cmd CMD` start CMD (with /bin/bash -c, in a process group of its own,
in the stack's environment: ROS_MASTER_URI of that stack's master, /use_sim_time set) in
place of the project's controller nodes, beside the simulator, the map server, the global
planner and the episode recorder. The topic contract it works to is in
docs/external_controller.md.

The simulator's clock: a controller that answers each tick with one cmd_vel (the project's
lockstep protocol, docs/architecture.md) says so with --controller-lockstep; any other
(timer-driven, e.g. move_base) gets a free-running simulator on /clock at real-time pace
(sim_node ~lockstep:=false). Each episode's result names it: "clock": "lockstep" or "free".

A controller that exits, that advertises no cmd_vel within --controller-timeout wall
seconds, or that publishes no cmd_vel within that time of an episode's start fails that
episode: outcome "controller failed", the result's "failure" one line that names the command
and what it did ("'CMD' exited with status 127: ...").
The worker then ends (its result is "fatal"), so its stack, the controller's process group
included, is reaped, and scripts/evaluate goes on with a fresh worker.
"""
import time

from dln.episodes.controller import (DEFAULT_TIMEOUT, METHOD, OUTCOME, add_arguments,  # noqa: F401 (re-exported)
                                     arguments_problem, worker_args)

NAME = "controller"          # its process name in the stack, and its log: LOG_DIR/controller.log
SHELL = "/bin/bash"


def clock_name(lockstep):
    """The value of an episode's `clock` field."""
    return "lockstep" if lockstep else "free"


def clock_line(lockstep):
    """navigate's line on the simulator's clock with an external controller."""
    if lockstep:
        return "clock lockstep: each tick waits for the controller's cmd_vel (--controller-lockstep)"
    return ("clock free: the simulator runs at real-time pace on /clock and does not wait for the controller "
            "(--controller-lockstep if it answers each tick)")


class ExternalController:
    """The user's controller command in a worker's stack: starts it (reaped by Stack.close
    with the stack's other processes, by process group), and watches it for the episode
    runner: the process alive, cmd_vel advertised within `timeout` wall seconds of its
    start, and each episode's first cmd_vel within `timeout` of the episode's start."""

    def __init__(self, stack, command, timeout=DEFAULT_TIMEOUT, cpus=None):
        self.stack = stack
        self.command = command
        self.timeout = float(timeout)
        self.proc = stack.start(NAME, [SHELL, "-c", command], cpus=cpus)
        self.started = time.time()
        self.advertised = False
        self.failure = None      # once set, it stays: the worker ends after the episode
        self.deadline = None     # wall time by which the armed episode's first cmd_vel is due
        self.seen = False
        self.sub = None

    def _fail(self, why):
        self.failure = f"{self.command!r} {why}"
        return self.failure

    def exited(self):
        """One line when the command has exited (its status and the last line of its log),
        else None."""
        if self.proc.poll() is None:
            return None
        return self._fail(f"exited with status {self.proc.returncode}: {self.stack.last_line(NAME)}")

    def wait_advertised(self):
        """Waits until some node advertises /cmd_vel (the master's list of published topics),
        so that a free-running episode does not start while the controller is still coming
        up; the failure line when it exits first or `timeout` passes, else None."""
        import rospy
        while not self.advertised:
            if self.exited():
                return self.failure
            try:
                self.advertised = any(name == "/cmd_vel" for name, _ in rospy.get_published_topics())
            except Exception:   # noqa: BLE001 - the master is busy: asked again below
                pass
            if not self.advertised:
                if time.time() - self.started > self.timeout:
                    return self._fail(f"advertised no cmd_vel within {self.timeout:g} s of its start")
                time.sleep(0.1)
        return None

    def before_episode(self):
        """Before an episode is loaded: the failure line if the controller cannot drive it
        (failed earlier, exited, or never advertised cmd_vel), else None."""
        return self.failure or self.wait_advertised()

    def arm(self):
        """At an episode's start: its first cmd_vel is due within `timeout` wall seconds. A
        subscription of /cmd_vel (raw, never decoded) lasts until that first message."""
        import rospy
        self.seen = False
        self.deadline = time.time() + self.timeout
        if self.sub is None:
            self.sub = rospy.Subscriber("/cmd_vel", rospy.AnyMsg, self._on_command, queue_size=1)

    def _on_command(self, _raw):
        self.seen = True

    def problem(self):
        """Polled while an episode runs: the failure line when the controller has exited or
        its first cmd_vel is overdue, else None."""
        if self.failure or self.exited():
            return self.failure
        if self.seen and self.sub is not None:   # one message is all this watch needs
            self.sub.unregister()
            self.sub = None
        if not self.seen and self.deadline is not None and time.time() > self.deadline:
            return self._fail(f"published no cmd_vel within {self.timeout:g} s of the episode's start")
        return None


def failed_result(failure, wall_s=0.0):
    """The worker's result for an episode that never ticked (the controller failed before or
    as it was loaded): outcome OUTCOME, not reached, no bag."""
    return {"ok": True, "outcome": OUTCOME, "reached": False, "tipped": False, "duration_s": 0.0, "ticks": 0,
            "bag": None, "bag_bytes": 0, "wall_s": round(wall_s, 2), "failure": failure}
