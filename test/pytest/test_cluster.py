"""Dask as the engine of scripts/evaluate with the real stack (docs/cluster.md): a local
cluster whose bags come back as bytes (one that cannot be written runs again), two `dask
worker` hosts on 127.0.0.1 of which one is SIGKILLed midway (every episode recorded once,
the referee's metrics those of the local run: lockstep repeats, the killed worker's stack
ends itself), a worker of another checkout and an unreachable scheduler (one line each),
and a Ctrl-C of the client (finished episodes kept, a rerun completes the rest). Every
process started here is reaped, also on failure; none may be left behind."""
import csv
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from dln import checkout
from dln.episodes import dask_engine as D
from dln.evaluation import referee

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "build", "bin")
SCENARIOS = ["E1_train_00000", "E3_train_00000", "E5_test_00001", "contract"]   # all on the foyer
EVALUATE = [sys.executable, "-P", "-m", "dln.evaluation.evaluate", "--methods", "navstack"]

pytestmark = [pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "navstack_node")), reason="stack not built"),
              pytest.mark.filterwarnings("ignore:make_current is deprecated:DeprecationWarning")]


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory):
    """The four scenarios, 30 s of simulated time at most (2-3 s of wall time each)."""
    folder = tmp_path_factory.mktemp("scenarios")
    for name in SCENARIOS:
        with open(os.path.join(REPO, "test", "rostest", "scenarios", name + ".yaml")) as f:
            text = "".join("time_limit: 30.0\n" if line.startswith("time_limit:") else line for line in f)
        (folder / f"{name}.yaml").write_text(text)
    return str(folder)


# ----------------------------------------------------------------------------- processes

def tagged(tag):
    """PIDs of the processes whose environment holds DLN_RUN_TAG=tag (all a run started)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                if f"DLN_RUN_TAG={tag}".encode() in f.read().split(b"\0") and not zombie(int(pid)):
                    found.append(int(pid))
        except OSError:
            pass
    return found


def zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def alive(pid):
    return os.path.exists(f"/proc/{pid}") and not zombie(pid)


def descendants(pid):
    """Every process below `pid`, from /proc's parent links."""
    parents = {}
    for p in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{p}/stat") as f:
                parents[int(p)] = int(f.read().rsplit(")", 1)[1].split()[1])
        except OSError:
            pass
    below, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - below
        below |= frontier
    return below


def gone_within(pids, seconds):
    """The PIDs of `pids` still alive after waiting up to `seconds`."""
    deadline = time.time() + seconds
    while any(alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.2)
    return [p for p in pids if alive(p)]


def reap(tag, procs=()):
    """SIGKILLs whatever of a run is left: the process groups of procs, then tagged ones."""
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        p.wait()
    for pid in tagged(tag):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def group_members(pgid):
    """'PID STATE COMMAND' of every process of the group that is not a zombie."""
    found = []
    for p in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{p}/cmdline", "rb") as f:
                command = f.read().replace(b"\0", b" ").decode(errors="replace")[:100]
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(f"{p} {fields[0]} {command}")
    return found


class Cluster:
    """`dask scheduler` and `dask worker`s on 127.0.0.1, each in a process group of its own,
    like hosts of docs/cluster.md; stop() ends them politely, then by SIGKILL."""

    def __init__(self, tmp, tag):
        self.tmp, self.tag, self.procs = tmp, tag, []
        self.file = str(tmp / "scheduler.json")

    def start(self, name, argv, env=None):
        log = open(self.tmp / f"{name}.log", "w")
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                env=dict(env or os.environ, DLN_RUN_TAG=self.tag))
        self.procs.append(proc)
        return proc

    def scheduler(self):
        self.start("scheduler", D.scheduler_argv(self.file))
        deadline = time.time() + 60
        while not os.path.exists(self.file):
            assert time.time() < deadline and self.procs[0].poll() is None, (self.tmp / "scheduler.log").read_text()
            time.sleep(0.2)
        import json
        time.sleep(0.2)   # written whole
        with open(self.file) as f:
            return json.load(f)["address"]

    def worker(self, name, env=None):
        folder = self.tmp / f"local_{name}"
        folder.mkdir()
        return self.start(name, D.worker_argv(self.file, name, str(folder)), env)

    def wait_for(self, n):
        from distributed import Client
        with Client(scheduler_file=self.file, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=90)

    def stop(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                pass
        deadline = time.time() + 15   # a nanny's multiprocessing resource tracker ends just after it
        while any(group_members(p.pid) for p in self.procs) and time.time() < deadline:
            time.sleep(0.2)
        left = [m for p in self.procs for m in group_members(p.pid)]
        reap(self.tag, self.procs)
        return left


def evaluate(scen, out, tag, *extra, popen=False):
    argv = [*EVALUATE, "--scenario-dir", scen, "--out", str(out), *extra]
    env = dict(os.environ, DLN_RUN_TAG=tag)
    if popen:   # a session of its own: a Ctrl-C of its group reaches it and its local cluster only
        return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                start_new_session=True)
    return subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)


def rows(out):
    path = os.path.join(out, "episodes.csv")
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def wait_rows(out, proc, n, timeout=120):
    deadline = time.time() + timeout
    while len(rows(out)) < n:
        assert proc.poll() is None and time.time() < deadline, proc.communicate()[1][-3000:] if proc.poll() else ""
        time.sleep(0.1)


def metrics(rs):
    """{scenario: the referee's columns} (lockstep: the same for the same scenario and stack)."""
    return {r["name"]: {k: r[k] for k in referee.EPISODE_FIELDS} for r in rs}


def assert_once_each(rs):
    assert sorted(r["name"] for r in rs) == sorted(SCENARIOS), [r["name"] for r in rs]
    assert all(r["error"] == "" and os.path.isfile(r["bag"]) for r in rs), rs


# ----------------------------------------------------------------------------- the runs

@pytest.fixture(scope="module")
def local_run(scenarios, tmp_path_factory):
    """A LocalCluster run, bags returned as bytes; the first scenario's bag cannot be written
    (a folder is in its way) on the first run, so it is retried, recorded with its error,
    and run again by the rerun. (out, first run, rerun)."""
    out = tmp_path_factory.mktemp("local") / "out"
    blocked = out / "bags" / f"{SCENARIOS[0]}_navstack.bag"
    blocked.mkdir(parents=True)
    tag = f"{out}-local"
    try:
        first = evaluate(scenarios, out, tag, "--workers", "2", "--bags", "return")
        blocked.rmdir()
        again = evaluate(scenarios, out, tag, "--workers", "2", "--bags", "return")
        assert gone_within(tagged(tag), 10) == []
    finally:
        reap(tag)
    return out, first, again


def test_a_local_cluster_returns_bags_and_one_that_cannot_be_written_runs_again(local_run):
    out, first, again = local_run
    assert first.returncode == 0, first.stderr[-3000:]
    bag = out / "bags" / f"{SCENARIOS[0]}_navstack.bag"
    retry = [l for l in first.stderr.splitlines() if l.startswith("evaluate: retrying navstack ")]
    assert retry == [f"evaluate: retrying navstack {SCENARIOS[0]}: bag {bag}: cannot write it here (Is a directory)"]
    assert "Traceback" not in first.stderr
    assert again.returncode == 0, again.stderr[-3000:]
    assert "3 already done, 1 to run" in again.stdout
    assert_once_each(rows(out))
    assert sorted(os.listdir(out / "bags")) == sorted(f"{n}_navstack.bag" for n in SCENARIOS)   # no temporary left


def test_two_hosts_one_killed_midway(scenarios, local_run, tmp_path):
    out, tag = tmp_path / "out", f"{tmp_path}-cluster"
    cluster = Cluster(tmp_path, tag)
    run = None
    try:
        cluster.scheduler()
        cluster.worker("a")
        victim = cluster.worker("b")
        cluster.wait_for(2)
        run = evaluate(scenarios, out, tag, "--scheduler-file", cluster.file, popen=True)
        wait_rows(out, run, 1)
        stack = descendants(victim.pid)   # its worker process, episode worker and nodes
        assert len(stack) >= 7, stack
        os.killpg(victim.pid, signal.SIGKILL)   # the host's dask worker and its nanny, not its stack (own session)
        assert gone_within(stack, 20) == []     # the orphaned stack ended itself
        stdout, stderr = run.communicate(timeout=180)
        assert run.returncode == 0, stderr[-3000:]
        assert "Traceback" not in stderr
        rs = rows(out)
        assert_once_each(rs)
        assert metrics(rs) == metrics(rows(local_run[0]))
        assert sorted(os.listdir(out / "bags")) == sorted(f"{n}_navstack.bag" for n in SCENARIOS)
    finally:
        left = cluster.stop()
        if run is not None and run.poll() is None:
            reap(tag, [run])
    assert left == [] and gone_within(tagged(tag), 10) == []


def test_a_worker_of_another_checkout_is_one_line(scenarios, tmp_path):
    """A host whose tree is an export at another commit (COMMIT file, no .git): the run stops
    before any episode with one line naming that worker and both commits."""
    tree = tmp_path / "tree"
    shutil.copytree(os.path.join(REPO, "dln"), tree / "dln", ignore=shutil.ignore_patterns("__pycache__"))
    (tree / "COMMIT").write_text("0" * 40 + "\n")
    gen = os.path.join(os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build")), "gen", "python")
    env = dict(os.environ, PYTHONPATH=f"{tree}:{gen}", DLN_ROOT=str(tree))
    out, tag = tmp_path / "out", f"{tmp_path}-mismatch"
    cluster = Cluster(tmp_path, tag)
    try:
        address = cluster.scheduler()
        cluster.worker("old", env)
        cluster.wait_for(1)
        r = evaluate(scenarios, out, tag, "--scheduler", address)
    finally:
        left = cluster.stop()
    here = checkout.commit()
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr[-3000:]
    assert lines[0].startswith("evaluate: error: worker tcp://127.0.0.1:")
    assert lines[0].endswith(f": commit 000000000000 there, {here[:12]}{here[40:]} here (every host needs the same "
                             "checkout: docs/cluster.md)")
    assert rows(out) == [] and left == [] and gone_within(tagged(tag), 10) == []


def test_an_unreachable_scheduler_is_one_line(scenarios, tmp_path):
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.time()
    r = evaluate(scenarios, tmp_path / "out", str(tmp_path), "--scheduler", f"tcp://127.0.0.1:{port}")
    assert time.time() - t0 < 30
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert lines[0].startswith(f"evaluate: error: no Dask scheduler answers at tcp://127.0.0.1:{port} within 5 s")


def test_ctrl_c_keeps_finished_episodes_and_a_rerun_completes_the_rest(scenarios, local_run, tmp_path):
    """SIGINT to the client's process group (as a terminal's Ctrl-C: its LocalCluster's
    processes get it too) after the first episode; also when this test runs as a background
    job, whose processes start with SIGINT ignored (engine.interruptible)."""
    out, tag = tmp_path / "out", f"{tmp_path}-sigint"
    run = evaluate(scenarios, out, tag, "--workers", "2", popen=True)
    try:
        wait_rows(out, run, 1)
        os.killpg(run.pid, signal.SIGINT)
        stdout, stderr = run.communicate(timeout=60)
        assert run.returncode == 130, stderr[-3000:]
        assert stderr.strip().splitlines()[-1] == "evaluate: interrupted; finished episodes are kept (rerun to resume)"
        assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-3000:]
        assert gone_within(tagged(tag), 15) == []
        done = rows(out)
        assert 1 <= len(done) < len(SCENARIOS) and len({r["name"] for r in done}) == len(done)
        assert all(r["error"] == "" and os.path.isfile(r["bag"]) for r in done)
        again = evaluate(scenarios, out, tag, "--workers", "2")
        assert again.returncode == 0, again.stderr[-3000:]
        assert f"{len(done)} already done, {len(SCENARIOS) - len(done)} to run" in again.stdout
        assert_once_each(rows(out))
        assert metrics(rows(out)) == metrics(rows(local_run[0]))
    finally:
        if run.poll() is None:
            reap(tag, [run])
        reap(tag)
    assert gone_within(tagged(tag), 10) == []
