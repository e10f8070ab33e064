"""Episode worker processes (`python3 -m dln.ros.episode_worker`) and the loop that feeds
them on this machine: the engine `--engine pool` (dln/episodes/engine.py), and the process
that a Dask worker's plugin holds (dln/episodes/dask_engine.py).

A WorkerProc is one worker process: its own ROS master and nodes, tasks in as JSON lines on
stdin, results out on stdout. run_tasks hands tasks to idle workers, reads their results,
notices a worker that died or hung (silent past `hang_after` wall seconds), restarts it,
and kills every worker (and the nodes each started) when it returns, also on an exception
or Ctrl-C. A restarted worker's node logs (OUT/logs/workerID/NODE.log) do not overwrite the
failed stack's: those move into OUT/logs/workerID/attemptN/ first (keep_attempt_logs).
"""
import json
import os
import select
import signal
import subprocess
import sys
import time

from dln.checkout import python_env

WORKER_MODULE = "dln.ros.episode_worker"   # a program started here, not imported: the layer stays below it
READY_TIMEOUT = 90.0   # wall seconds a worker may take to start its stack


def keep_attempt_logs(log_dir):
    """Moves the node logs (*.log) of a stack that failed out of the way of its successor's:
    into log_dir/attemptN/, N the first number not taken (1 for the first failure). Returns
    that folder, or None when log_dir holds no log."""
    try:
        logs = sorted(f for f in os.listdir(log_dir) if f.endswith(".log")
                      and os.path.isfile(os.path.join(log_dir, f)))
    except FileNotFoundError:
        return None
    if not logs:
        return None
    n = 1
    while os.path.exists(os.path.join(log_dir, f"attempt{n}")):
        n += 1
    folder = os.path.join(log_dir, f"attempt{n}")
    os.makedirs(folder)
    for name in logs:
        os.replace(os.path.join(log_dir, name), os.path.join(folder, name))
    return folder


class WorkerProc:
    """One episode worker process and its stack; its log is OUT/logs/workerWID.log."""

    def __init__(self, wid, out_dir, first_scenario, episode_timeout, extra_args=()):
        self.wid = wid
        self.extra_args = list(extra_args)
        self.log_path = os.path.join(out_dir, "logs", f"worker{wid}.log")
        self.node_log_dir = os.path.join(out_dir, "logs", f"worker{wid}")   # its nodes' logs
        os.makedirs(os.path.dirname(self.log_path), exist_ok=True)
        self.log = open(self.log_path, "a")
        argv = [sys.executable, "-P", "-m", WORKER_MODULE, "--log-dir", self.node_log_dir,
                "--first-scenario", first_scenario, "--episode-timeout", str(episode_timeout), *self.extra_args]
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log,
                                     text=True, bufsize=1, start_new_session=True, env=python_env())
        self.pids = []
        self.task = None
        self.started = 0.0
        ready = self._readline(READY_TIMEOUT)
        if not ready or not ready.get("ready"):
            self.kill()
            raise RuntimeError(f"worker {wid} did not start: {(ready or {}).get('error', 'no answer')} "
                               f"(log: {self.log_path})")
        self.pids = ready["pids"]
        if ready.get("warning"):   # its stack listens beyond loopback (no network namespace)
            print(f"worker {wid}: warning: {ready['warning']}", file=sys.stderr, flush=True)

    def _readline(self, timeout):
        r, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not r:
            return None
        line = self.proc.stdout.readline()
        return json.loads(line) if line else None

    def send(self, task):
        self.task = task
        self.started = time.time()
        self.proc.stdin.write(json.dumps(task) + "\n")
        self.proc.stdin.flush()

    def result(self, readable, hang_after):
        """The running task's result if there is one by now (a fatal one for a worker that
        exited or has been silent for hang_after seconds), else None."""
        if self.proc.stdout in readable:
            line = self.proc.stdout.readline()
            return json.loads(line) if line else {"ok": False, "error": "worker exited", "fatal": True}
        hung = time.time() - self.started > hang_after
        if hung or self.proc.poll() is not None:
            return {"ok": False, "error": "worker hung" if hung else "worker exited", "fatal": True}
        return None

    def wait_result(self, hang_after, poll=1.0):
        """Blocks until the running task's result (result())."""
        while True:
            readable, _, _ = select.select([self.proc.stdout], [], [], poll)
            result = self.result(readable, hang_after)
            if result is not None:
                self.task = None
                return result

    def alive(self):
        return self.proc.poll() is None

    def kill(self):
        """Ends the worker and every node it started (also when it is hung)."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=8)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        for pid in [self.proc.pid] + self.pids:
            try:
                os.killpg(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        try:
            self.proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            pass
        self.log.close()

    def keep_logs(self):
        """After kill(): the failed stack's node logs into an attempt folder (keep_attempt_logs),
        noted in the worker's own log, which a restarted worker appends to."""
        folder = keep_attempt_logs(self.node_log_dir)
        if folder:
            with open(self.log_path, "a") as f:
                f.write(f"pool: the failed stack's node logs are in {folder}\n")
        return folder


def run_tasks(pending, start_worker, workers, hang_after, handle, should_stop=lambda: False):
    """Runs the tasks of `pending` (a list, front first) on up to `workers` workers.

    start_worker(slot, first_task) -> WorkerProc (slot 0..workers-1; a restarted worker gets
    its predecessor's slot). handle(task, result) is called for every result (which names
    its "worker" and that worker's "log") and returns the tasks to run next (put at the front
    of the queue: retries), or None. A fatal result restarts that worker. Returns when the
    queue is empty and every worker idle, or should_stop()."""
    procs = []
    try:
        for slot in range(min(workers, len(pending))):
            procs.append(start_worker(slot, pending[0]))
            procs[-1].slot = slot
        while (pending or any(w.task for w in procs)) and not should_stop():
            for w in procs:
                if w.task is None and pending:
                    w.send(pending.pop(0))
            busy = [w for w in procs if w.task]
            readable, _, _ = select.select([w.proc.stdout for w in busy], [], [], 1.0)
            for w in list(procs):
                if w.task is None:
                    continue
                result = w.result(readable, hang_after)
                if result is None:
                    continue
                task, w.task = w.task, None
                pending[:0] = handle(task, dict(result, worker=w.wid, log=w.log_path)) or []
                if result.get("fatal"):
                    w.kill()
                    w.keep_logs()   # before its successor's nodes open theirs
                    procs.remove(w)
                    procs.append(start_worker(w.slot, pending[0] if pending else task))
                    procs[-1].slot = w.slot
    finally:
        for w in procs:
            w.kill()
