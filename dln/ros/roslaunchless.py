"""Starts a ROS master and nodes as plain processes (no roslaunch) and reaps them.

Each Stack owns a master on a free 127.0.0.1 port and every process it started; close()
(also run at exit and on SIGINT/SIGTERM) ends them by PID, politely then firmly.
"""
import atexit
import os
import signal
import socket
import subprocess
import sys
import time

from dln import REPO

BUILD = os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build"))
BIN = os.path.join(BUILD, "bin")


def python_env(env=None, tree=REPO):
    """A copy of `env` (default: this process's environment) with the checkout `tree` first on
    PYTHONPATH, so that a Python process started with it imports that checkout's dln: the
    rospy nodes of nodes/ and `python3 -P -m dln...` children (-P: the working directory does
    not go first on sys.path)."""
    env = dict(os.environ if env is None else env)
    rest = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and os.path.abspath(p) != tree]
    env["PYTHONPATH"] = os.pathsep.join([tree] + rest)
    return env


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:   # a member we may not signal: it exists
        return True


class StackError(RuntimeError):
    pass


def controller_cpus():
    """The CPU set for the controller of a single lockstep stack (scripts/navigate, scripts/bench
    loop): the last CPU this process may use, or None with fewer than two. Why: on this 2-core
    machine a deep node that shares both cores with the simulator, planner and recorder is
    preempted mid-answer and its rospy threads hand the GIL across cores; on a core of its own
    (the other nodes keep both) its scan -> cmd_vel p99 fell from 5.0-6.0 to 4.0-4.5 ms in
    alternated runs (docs/benchmarks.md). Pools of parallel workers (evaluate, collect) leave
    placement to the scheduler."""
    allowed = sorted(os.sched_getaffinity(0))
    return {allowed[-1]} if len(allowed) >= 2 else None


class Stack:
    def __init__(self, log_dir, port=None):
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.log_dir = log_dir
        os.makedirs(log_dir, exist_ok=True)
        self.procs = []  # (name, Popen, log file)
        self.env = dict(python_env(), ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1",
                        ROSCONSOLE_STDOUT_LINE_BUFFERED="1", PYTHONUNBUFFERED="1")
        atexit.register(self.close)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame):
        self.close()
        sys.exit(128 + signum)

    def start(self, name, argv, cpus=None):
        """cpus: a set of CPU numbers the process (and every thread it starts) is pinned to."""
        log = open(os.path.join(self.log_dir, f"{name}.log"), "w")
        pin = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None
        proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=pin)
        self.procs.append((name, proc, log))
        return proc

    def start_master(self, use_sim_time=True):
        self.start("master", ["rosmaster", "--core", "-p", str(self.port), "-w", "3"])
        deadline = time.time() + 15
        while time.time() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    break
            except OSError:
                time.sleep(0.1)
        else:
            raise StackError(f"ROS master did not come up on port {self.port}")
        self.set_param("/use_sim_time", use_sim_time)

    def set_param(self, name, value):
        import xmlrpc.client
        master = xmlrpc.client.ServerProxy(self.uri)
        code, msg, _ = master.setParam("/roslaunchless", name, value)
        if code != 1:
            raise StackError(f"setParam {name}: {msg}")

    def node(self, name, executable, params=None, remaps=None, cpus=None):
        argv = [executable if os.path.isabs(executable) else os.path.join(BIN, executable), f"__name:={name}"]
        for key, value in (params or {}).items():
            argv.append(f"_{key}:={value}")
        for src, dst in (remaps or {}).items():
            argv.append(f"{src}:={dst}")
        return self.start(name, argv, cpus=cpus)

    def check_alive(self):
        for name, proc, _ in self.procs:
            if proc.poll() is not None:
                raise StackError(f"{name} exited with status {proc.returncode}: {self.last_line(name)}")

    def last_line(self, name):
        try:
            with open(os.path.join(self.log_dir, f"{name}.log")) as f:
                lines = [l.strip() for l in f if l.strip()]
            return lines[-1] if lines else "(no output)"
        except OSError:
            return "(no log)"

    def close(self):
        for name, proc, log in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.time() + 5
        for name, proc, log in reversed(self.procs):
            try:
                proc.wait(timeout=max(0.1, deadline - time.time()))
                # the rest of its process group too: `rosbag record` is a wrapper whose
                # recorder child finishes (and renames) the bag after the wrapper exits
                while _group_alive(proc.pid) and time.time() < deadline:
                    time.sleep(0.02)
                if _group_alive(proc.pid):
                    os.killpg(proc.pid, signal.SIGKILL)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
            except ProcessLookupError:
                pass
            log.close()
        self.procs = []
