"""The worker pool without ROS: a worker restarted after a failure keeps the failed stack's
node logs beside the new stack's (dln/episodes/pool.py: keep_attempt_logs, run_tasks)."""
import os
import subprocess
import sys

from dln.episodes import pool as W

# A stand-in for dln.ros.episode_worker: writes a node log (as its nodes would), answers
# every task, and exits on the task "crash" once (the marker file says it happened).
FAKE_WORKER = r"""
import json, os, sys
log_dir, marker = sys.argv[1], sys.argv[2]
node_log = open(os.path.join(log_dir, "sim.log"), "w")
node_log.write("started\n")
node_log.flush()
for line in sys.stdin:
    task = json.loads(line)
    node_log.write(task["name"] + "\n")
    node_log.flush()
    if task["name"] == "crash" and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(3)
    print(json.dumps({"ok": True, "name": task["name"]}), flush=True)
"""


class FakeWorker(W.WorkerProc):
    """A WorkerProc (its send, result, kill and keep_logs) around FAKE_WORKER."""

    def __init__(self, wid, out_dir, marker):
        self.wid = wid
        self.log_path = os.path.join(out_dir, "logs", f"worker{wid}.log")
        self.node_log_dir = os.path.join(out_dir, "logs", f"worker{wid}")
        os.makedirs(self.node_log_dir, exist_ok=True)
        self.log = open(self.log_path, "a")
        self.proc = subprocess.Popen([sys.executable, "-c", FAKE_WORKER, self.node_log_dir, marker],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, text=True,
                                     bufsize=1, start_new_session=True)
        self.pids, self.task, self.started = [], None, 0.0


def test_keep_attempt_logs_numbers_the_failed_stacks(tmp_path):
    d = tmp_path / "worker0"
    assert W.keep_attempt_logs(str(d)) is None          # no folder yet
    d.mkdir()
    assert W.keep_attempt_logs(str(d)) is None          # nothing to keep: no folder made
    assert os.listdir(d) == []
    for name in ("master.log", "sim.log"):
        (d / name).write_text(f"first {name}\n")
    (d / "notes.txt").write_text("not a log")
    assert W.keep_attempt_logs(str(d)) == str(d / "attempt1")
    assert sorted(os.listdir(d / "attempt1")) == ["master.log", "sim.log"]
    assert (d / "attempt1" / "sim.log").read_text() == "first sim.log\n"
    assert sorted(os.listdir(d)) == ["attempt1", "notes.txt"]
    (d / "sim.log").write_text("second\n")
    assert W.keep_attempt_logs(str(d)) == str(d / "attempt2")
    assert (d / "attempt2" / "sim.log").read_text() == "second\n"
    assert (d / "attempt1" / "sim.log").read_text() == "first sim.log\n"


def test_a_restarted_worker_keeps_the_failed_attempts_node_logs(tmp_path):
    """The worker dies on a task; run_tasks restarts it and the task is retried: the first
    stack's log (with the task it died on) is in attempt1/, the second's beside it."""
    out, marker = str(tmp_path / "out"), str(tmp_path / "crashed")
    results = []

    def handle(task, result):
        results.append((task["name"], result.get("ok"), result["worker"]))
        return [task] if not result.get("ok") else None

    W.run_tasks([{"name": "a"}, {"name": "crash"}, {"name": "b"}],
                lambda slot, first: FakeWorker(slot, out, marker), 1, 30.0, handle)
    assert results == [("a", True, 0), ("crash", False, 0), ("crash", True, 0), ("b", True, 0)]
    logs = os.path.join(out, "logs", "worker0")
    assert sorted(os.listdir(logs)) == ["attempt1", "sim.log"]
    with open(os.path.join(logs, "attempt1", "sim.log")) as f:
        assert f.read() == "started\na\ncrash\n"
    with open(os.path.join(logs, "sim.log")) as f:
        assert f.read() == "started\ncrash\nb\n"
    with open(os.path.join(out, "logs", "worker0.log")) as f:
        assert f"the failed stack's node logs are in {os.path.join(logs, 'attempt1')}" in f.read()
