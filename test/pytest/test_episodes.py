"""The episode-running layer's pieces without ROS (dln/episodes, dln/checkout.py, the
orphan watchdog of dln/ros/episode_worker.py, scripts/collect's bookkeeping): options,
tasks and results, bags, versions, the client's watchdog, a scheduler that is not there."""
import argparse
import io
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from dln import checkout
from dln.episodes import dask_engine as D
from dln.episodes import options as O
from dln.episodes import tasks as T
from dln.episodes import versions as V
from dln.ros import collect as C


# ----------------------------------------------------------------------------- options

def test_name_values():
    assert O.name_values("--p", ["a=1", "b/c=x=y", "a=2"]) == {"a": "2", "b/c": "x=y"}
    assert O.as_argv("--p", {"a": "2", "b/c": "x=y"}) == ["--p", "a=2", "--p", "b/c=x=y"]
    for bad in ("a", "=1", "a=", "a= ", " a=1", "a b=1"):
        with pytest.raises(O.OptionError) as e:
            O.name_values("--planner-param", ["ok=1", bad])
        assert str(e.value) == f"--planner-param {bad!r}: expected NAME=VALUE"


def engine_args(*argv):
    p = argparse.ArgumentParser()
    O.add_engine_args(p)
    return p.parse_args(list(argv))


def test_engine_options():
    args = engine_args()
    assert (args.engine, args.workers, args.bags, args.scheduler, args.scheduler_file) == ("dask", 2, "shared", None,
                                                                                          None)
    assert O.engine_problem(args) is None and O.engine_text(args) == "2 workers"
    problems = {("--workers", "0"): "--workers 0: expected N >= 1",
                ("--scheduler", "tcp://h:1", "--scheduler-file", "f"): "--scheduler and --scheduler-file: give one "
                                                                       "of them",
                ("--scheduler", "h:8786"): "--scheduler 'h:8786': expected tcp://HOST:PORT",
                ("--engine", "pool", "--bags", "return"): "--engine pool runs on this machine: --scheduler, "
                                                          "--scheduler-file and --bags return need --engine dask"}
    for argv, line in problems.items():
        assert O.engine_problem(engine_args(*argv)) == line
    args = engine_args("--scheduler", "tcp://10.0.0.2:8786", "--bags", "return", "--workers", "3")
    assert O.engine_problem(args) is None and O.engine_text(args) == "the Dask cluster at tcp://10.0.0.2:8786"
    assert vars(engine_args(*O.engine_argv(args))) == vars(args)   # what the DAgger phases pass on


# ----------------------------------------------------------------------------- tasks, results, bags

def test_results():
    assert T.failed("no map") == {"ok": False, "error": "no map"}
    assert T.failed("gone", fatal=True, worker="0") == {"ok": False, "error": "gone", "fatal": True, "worker": "0"}
    assert T.error_line({"error": "first\nTraceback ..."}) == "first" and T.error_line({}) == "no error given"
    r = T.exception_result(ValueError("bad value\nmore"), "the Dask task")
    assert r == {"ok": False, "error": "the Dask task raised ValueError: bad value", "fatal": True}
    spec = T.StackSpec("gc_foyer", "a.yaml", 300.0, 330.0, ("--controller", "gc"))
    assert spec.worker_id(1) == "gc_foyer_1" and T.StackSpec("", "a", 1, 2).worker_id(0) == "0"
    assert spec.key() == T.StackSpec("gc_foyer", "b.yaml", 300.0, 330.0, ("--controller", "gc")).key()
    assert spec.key() != T.StackSpec("gc_foyer", "a.yaml", 300.0, 330.0, ("--controller", "tc")).key()


def test_paths_inside_the_checkout_travel_relative_to_it():
    assert T.portable("/r/worlds/maps/foyer.yaml", "/r") == "$DLN_ROOT/worlds/maps/foyer.yaml"
    assert T.portable("/r/maps:/other:/r", "/r") == "$DLN_ROOT/maps:/other:$DLN_ROOT"
    assert T.portable("/rx/a", "/r") == "/rx/a" and T.portable(3.0, "/r") == 3.0
    assert T.local("$DLN_ROOT/maps:/other", "/elsewhere/r") == "/elsewhere/r/maps:/other"
    assert T.local(T.portable("/r/models/gc", "/r"), "/r") == "/r/models/gc"


def test_a_returned_bag_is_written_atomically(tmp_path):
    path = str(tmp_path / "bags" / "a.bag")
    assert T.store_bag(path, b"x" * 1000) is None
    assert open(path, "rb").read() == b"x" * 1000 and os.listdir(tmp_path / "bags") == ["a.bag"]
    (tmp_path / "bags" / "b.bag").mkdir()   # a bag that cannot be written: one line, nothing left behind
    line = T.store_bag(str(tmp_path / "bags" / "b.bag"), b"y")
    assert line.startswith(f"bag {tmp_path / 'bags' / 'b.bag'}: cannot write it here (") and "\n" not in line
    assert sorted(os.listdir(tmp_path / "bags")) == ["a.bag", "b.bag"]


# ----------------------------------------------------------------------------- versions

HERE = {"dask": "2022.12.1", "python": "3.11.2", "commit": "76b78da4dcd5a23e45c9b99851aa1fc92efb0f76"}


def test_a_mismatch_is_one_line_naming_the_host_and_what_differs():
    assert V.mismatch_line("tcp://10.0.0.2:40000", HERE, dict(HERE)) is None
    there = dict(HERE, python="3.11.4", commit="0" * 40 + "+abcdef123456")
    assert V.mismatch_line("tcp://10.0.0.2:40000", HERE, there) == (
        "worker tcp://10.0.0.2:40000: python 3.11.4 there, 3.11.2 here; commit 000000000000+abcdef123456 there, "
        "76b78da4dcd5 here (every host needs the same checkout: docs/cluster.md)")
    line = V.first_mismatch(HERE, {"tcp://b:1": dict(HERE, dask="2023.1.0"), "tcp://a:1": dict(HERE),
                                   "tcp://c:1": ModuleNotFoundError("No module named 'dln.episodes'")})
    assert line == ("worker tcp://b:1: dask 2023.1.0 there, 2022.12.1 here (every host needs the same checkout: "
                    "docs/cluster.md) (and 1 more workers)")
    assert V.first_mismatch(HERE, {"tcp://c:1": ModuleNotFoundError("No module named 'dln.episodes'")}) == (
        "worker tcp://c:1: cannot run the version check (ModuleNotFoundError: No module named 'dln.episodes'); "
        "start it under `source scripts/env` of the same checkout (docs/cluster.md)")
    assert V.first_mismatch(HERE, {"tcp://a:1": dict(HERE)}) is None
    assert set(V.local_versions()) == set(V.KEYS)


def test_the_commit_of_a_checkout_and_of_an_exported_tree(tmp_path):
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "a.txt").write_text("one\n")
    for argv in (["init", "-q"], ["add", "a.txt"], ["commit", "-qm", "a"]):
        subprocess.run([*git, "-C", str(repo), *argv], check=True)
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert checkout.commit(str(repo)) == head
    (repo / "a.txt").write_text("two\n")   # edited: the same HEAD, another tree
    edited = checkout.commit(str(repo))
    assert edited.startswith(head + "+") and len(edited) == 41 + 12
    exported = repo / "sub"   # no .git of its own: its COMMIT file, not the enclosing checkout's HEAD
    exported.mkdir()
    assert checkout.commit(str(exported)) == "unknown"
    (exported / "COMMIT").write_text(head + "\n")
    assert checkout.commit(str(exported)) == head


# ----------------------------------------------------------------------------- watchdogs

def test_the_clients_watchdog():
    d = D.Deadlines(10.0)
    d.start("a", 100.0)
    d.start("b", 105.0)
    assert d.expired(109.0) == [] and d.expired(110.5) == ["a"] and d.expired(116.0) == ["a", "b"]
    d.done("a")
    assert d.expired(116.0) == ["b"]


ORPHAN = r"""
import os, sys, time
from dln.ros.episode_worker import watch_parent
marker = sys.argv[1]
watch_parent(lambda: (open(marker, "w").write(str(os.getppid())), os._exit(0)), interval=0.1)
print("watching", flush=True)
time.sleep(60)
"""
PARENT = r"""
import subprocess, sys
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], sys.argv[2]], stdout=subprocess.PIPE, text=True,
                         start_new_session=True)
assert child.stdout.readline() == "watching\n"
print(child.pid, flush=True)
import time
time.sleep(60)
"""


def test_a_stack_whose_parent_dies_ends_itself(tmp_path):
    """The episode worker's orphan watchdog: a process watching its parent (in a session of its
    own, as the episode worker is: a kill of its parent's group misses it) acts within a
    second of the parent's SIGKILL."""
    marker = str(tmp_path / "orphaned")
    parent = subprocess.Popen([sys.executable, "-c", PARENT, ORPHAN, marker], stdout=subprocess.PIPE, text=True)
    child = None
    try:
        child = int(parent.stdout.readline())
        time.sleep(0.5)
        assert not os.path.exists(marker)   # a living parent: nothing happens
        parent.kill()
        parent.wait()
        deadline = time.time() + 5
        while os.path.exists(f"/proc/{child}") and time.time() < deadline:
            time.sleep(0.05)
        assert not os.path.exists(f"/proc/{child}") or open(f"/proc/{child}/stat").read().split()[2] == "Z"
        assert os.path.exists(marker) and open(marker).read() != str(parent.pid)
    finally:
        parent.kill()
        parent.wait()
        if child and os.path.exists(f"/proc/{child}"):
            os.kill(child, signal.SIGKILL)


# ----------------------------------------------------------------------------- connecting

def test_scheduler_files(tmp_path):
    good = tmp_path / "s.json"
    good.write_text('{"address": "tcp://127.0.0.1:8786", "type": "Scheduler"}')
    assert D.scheduler_address(str(good)) == "tcp://127.0.0.1:8786"
    cases = {"none.json": f"--scheduler-file {tmp_path / 'none.json'}: no such file (is the scheduler running?)",
             "bad.json": f"--scheduler-file {tmp_path / 'bad.json'}: not a scheduler file (Expecting value: line 1 "
                         "column 1 (char 0))",
             "list.json": f"--scheduler-file {tmp_path / 'list.json'}: no field address"}
    (tmp_path / "bad.json").write_text("<html>")
    (tmp_path / "list.json").write_text('{"addr": 1}')
    for name, line in cases.items():
        with pytest.raises(T.EngineError) as e:
            D.scheduler_address(str(tmp_path / name))
        assert str(e.value) == line


def test_an_unreachable_scheduler_is_one_line_within_seconds():
    with socket.socket() as s:   # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.time()
    with pytest.raises(T.EngineError) as e:
        D.connect(engine_args("--scheduler", f"tcp://127.0.0.1:{port}"))
    assert time.time() - t0 < D.CONNECT_TIMEOUT + 5
    assert str(e.value).startswith(f"no Dask scheduler answers at tcp://127.0.0.1:{port} within 5 s (")
    assert "\n" not in str(e.value)


# ----------------------------------------------------------------------------- scripts/collect's bookkeeping

def collect_args(*argv):
    args = C.parse_args(list(argv))
    return args, C.check_args(args)


def test_collect_arguments(tmp_path):
    args, problem = collect_args("--navstack-param", "expert/max_linear_speed")
    assert problem == "--navstack-param 'expert/max_linear_speed': expected NAME=VALUE"
    assert collect_args("--beta", "0.5")[1] == "--models, --beta and --dagger-param go with --method dagger"
    assert collect_args("--method", "dagger", "--models", str(tmp_path))[1] == \
        f"--models: {tmp_path / 'proposed'}: no card.json (a policy folder of scripts/train's export)"
    assert collect_args("--engine", "pool", "--scheduler", "tcp://h:1")[1].startswith("--engine pool runs on")
    args, problem = collect_args("--method", "dagger", "--policy", "gc", "--beta", "0.25", "--dagger-param",
                                 "segment=5", "--navstack-param", "expert/social_weight=9")
    assert problem is None and args.method_name == "dagger-gc"
    assert C.worker_args(args) == ["--navstack-param", "expert/social_weight=9", "--controller", "dagger",
                                   "--dagger-policy", "gc", "--model-dir", args.model_dir,
                                   "--dagger-param", "segment=5", "--dagger-param", "beta=0.25"]
    args, problem = collect_args()
    assert problem is None and C.worker_args(args) == [] and args.method_name == "split"


def index_row(name, method, outcome, attempt=1):
    return {**dict.fromkeys(C.FIELDS, ""), "name": name, "method": method, "outcome": outcome, "attempt": str(attempt)}


def test_collect_plans_what_is_left():
    tasks = [{"name": n, "method": m} for n, m in (("a", "expert"), ("b", "baseline"), ("c", "baseline"),
                                                  ("d", "baseline"), ("e", "expert"))]
    rows = [index_row("a", "expert", "timeout"),      # the expert ended it: done
            index_row("b", "baseline", "timeout"),    # the baseline failed: the expert's turn
            index_row("c", "baseline", "error"),      # an error: the baseline again
            index_row("d", "baseline", "reached"), index_row("b", "expert", "error", 2)]
    assert [(t["name"], t["method"]) for t in C.plan_queue(tasks, rows)] == [("b", "expert"), ("c", "baseline"),
                                                                            ("e", "expert")]
    assert C.last_attempts(rows) == {"a": 1, "b": 2, "c": 1, "d": 1}


class Bar:
    def __init__(self):
        self.n = 0

    def update(self, n):
        self.n += n

    def set_postfix(self, **_kw):
        pass


def test_collection_records_retries_and_hands_failed_baselines_to_the_expert(tmp_path):
    index, log, bar = io.StringIO(), [], Bar()
    c = C.Collection(index, {"s2": 1}, str(tmp_path), bar, log.append)
    s1 = c.with_bag({"name": "s1", "suite": "E4", "seed": 7, "method": "baseline", "scenario": "s1.yaml"})
    assert s1["bag"] == str(tmp_path / "s1_baseline.bag")
    (expert,) = c.handle(s1, {"ok": True, "outcome": "timeout", "bag_bytes": 10})
    assert expert["method"] == "expert" and expert["bag"] == str(tmp_path / "s1_expert.bag") and bar.n == 0
    assert c.handle(expert, {"ok": False, "error": "worker hung\nmore", "worker": "1", "log": "w1.log"}) == [expert]
    assert log == ["collect: s1: worker hung (worker 1; log w1.log)"]
    assert c.handle(expert, {"ok": True, "outcome": "reached", "bag_bytes": 5}) is None and bar.n == 1
    s2 = c.with_bag({"name": "s2", "suite": "E4", "seed": 8, "method": "expert", "scenario": "s2.yaml"})
    c.handle(s2, {"ok": False, "error": "worker exited"})
    assert c.handle(s2, {"ok": False, "error": "worker exited"}) is None and bar.n == 2   # recorded once retried
    import csv
    rows = list(csv.DictReader(io.StringIO("\r\n".join([",".join(C.FIELDS), index.getvalue()]))))
    assert [(r["name"], r["method"], r["attempt"], r["outcome"]) for r in rows] == [
        ("s1", "baseline", "1", "timeout"), ("s1", "expert", "2", "reached"), ("s2", "expert", "2", "error")]
    assert c.stats == {"reached": 1, "failed": 1, "errors": 3, "bytes": 15}


def test_an_old_collect_index_gets_todays_columns(tmp_path):
    path = tmp_path / "index.csv"
    path.write_text("name,suite,outcome\r\na,E1,reached\r\n")
    C.upgrade_index(str(path), T.read_index(str(path)))
    rows = T.read_index(str(path))
    assert list(rows[0]) == C.FIELDS and rows[0]["outcome"] == "reached" and rows[0]["bag"] == ""


@pytest.mark.filterwarnings("ignore:make_current is deprecated:DeprecationWarning")
def test_a_local_cluster_listens_on_loopback_only():
    """The default engine's scheduler, nannies and workers (no dashboard) bind 127.0.0.1."""
    from dln.ros import roslaunchless as R
    client, cluster = D.connect(engine_args("--workers", "1"))
    try:
        pids = [os.getpid()] + list(client.run(os.getpid).values())
        ports = {pid: R.listening(pid) for pid in pids}
    finally:
        client.close()
        cluster.close()
    assert len(pids) == 2 and all(ports.values()), ports
    assert all(addr.is_loopback for found in ports.values() for addr, _ in found), ports
