"""--method external: a controller that lives outside the dln package
(test/controllers/straight_to_goal.py, a rospy node) run by scripts/navigate and
scripts/evaluate against the stack's topics, in lockstep and on a free clock; a command that
does not exist, or a controller that never publishes cmd_vel, fails its episode as
"controller failed" in one line; every process group started is reaped, also on Ctrl-C."""
import csv
import os
import signal
import subprocess
import threading
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
NAVIGATE = ["/usr/bin/python3", "-P", "-m", "dln.ros.navigate"]
EVALUATE = ["/usr/bin/python3", "-P", "-m", "dln.evaluation.evaluate"]
CONTROLLER = os.path.join(REPO, "test", "controllers", "straight_to_goal.py")
# an open stretch of the foyer: 3.5 m to the goal, nobody and nothing in the way
OPEN = """name: {name}
map: foyer
seed: 1
time_limit: 30.0
start: [9.0, 9.0, 0.0]
goal: [{gx}, {gy}]
obstacles: []
people: []
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "open.yaml"
    path.write_text(OPEN.format(name="open", gx=12.5, gy=9.5))
    return str(path)


def process_table():
    """{pid: (pgid, args)} of every process of this machine."""
    out = subprocess.run(["ps", "-eo", "pid=,pgid=,args="], capture_output=True, text=True).stdout
    table = {}
    for line in out.splitlines():
        pid, pgid, args = (line.split(None, 2) + [""])[:3]
        table[int(pid)] = (int(pgid), args)
    return table


def started_by(before, marker):
    """PIDs that were not running in `before` and whose command line holds `marker`."""
    return {pid for pid, (_, args) in process_table().items() if pid not in before and marker in args}


def stack_groups(pid):
    """The process groups of pid's children (roslaunchless starts each node, and the
    controller command, as the leader of a group of its own)."""
    table = process_table()
    kids = [int(e) for e in os.listdir("/proc") if e.isdigit() and _parent(int(e)) == pid]
    return {table[k][0] for k in kids if k in table}


def _parent(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def navigate(tmp_path, scenario, *args, timeout=120):
    """scripts/navigate --method external: (completed process, wall seconds); asserts that no
    process it started is left: none whose command line names this test's folder (the sim's
    scenario) or the controllers of this file."""
    before = process_table()
    t0 = time.time()
    r = subprocess.run([*NAVIGATE, "--scenario", scenario, "--method", "external", "--no-record",
                        "--out", str(tmp_path / "out"), *args], capture_output=True, text=True, timeout=timeout)
    took = time.time() - t0
    time.sleep(0.3)
    left = set()
    for marker in (str(tmp_path), "straight_to_goal", "sleep 311"):
        left |= started_by(before, marker)
    assert not left, f"left behind: {[process_table().get(pid) for pid in left]}"
    return r, took


@pytest.mark.parametrize("lockstep", [True, False], ids=["lockstep", "free"])
def test_navigate_reaches_the_goal(tmp_path, scenario, lockstep):
    """The controller outside dln drives the robot to the goal of an open scenario; in
    lockstep it answers every tick (no missed deadline), on a free clock the line says so."""
    r, _ = navigate(tmp_path, scenario, "--controller-cmd", CONTROLLER,
                    *(["--controller-lockstep"] if lockstep else []))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    clock = [l for l in r.stdout.splitlines() if l.startswith("navigate: clock ")]
    assert len(clock) == 1 and clock[0].startswith(f"navigate: clock {'lockstep' if lockstep else 'free'}: "), clock
    episode = next(l for l in r.stdout.splitlines() if l.startswith("navigate: episode "))
    assert episode.startswith("navigate: episode reached after "), episode
    if lockstep:
        assert episode.endswith("missed deadlines 0"), episode
    assert (tmp_path / "out" / "logs" / "controller.log").is_file()
    assert "Traceback" not in r.stderr


def test_a_command_that_does_not_exist(tmp_path, scenario):
    """One line naming the command and its shell's complaint, status 1, in seconds."""
    r, took = navigate(tmp_path, scenario, "--controller-cmd", "no_such_controller_dln --fast")
    assert r.returncode == 1 and took < 30, (took, r.stderr)
    assert r.stderr.splitlines() == [
        "navigate: error: controller failed: 'no_such_controller_dln --fast' exited with status 127: "
        "/bin/bash: line 1: no_such_controller_dln: command not found"], r.stderr


@pytest.mark.parametrize("command,what", [
    ("sleep 3117 & exec sleep 3118", "advertised no cmd_vel within 3 s of its start"),
    (f"{CONTROLLER} _silent:=true", "published no cmd_vel within 3 s of the episode's start"),
], ids=["never-advertises", "advertises-never-publishes"])
def test_a_controller_that_never_publishes(tmp_path, scenario, command, what):
    """A command that is no ROS node at all (two processes in its group, one of which ignores
    SIGINT as a background job does), and a node that advertises cmd_vel but stays silent:
    'controller failed' within the timeout, one line, and the whole group reaped."""
    r, took = navigate(tmp_path, scenario, "--controller-cmd", command, "--controller-timeout", "3",
                       "--controller-lockstep")
    assert r.returncode == 1 and took < 40, (took, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"navigate: error: controller failed: {command!r} {what}"), lines


def read_lines(stream, into):
    for line in stream:
        into.append(line.rstrip("\n"))


def test_ctrl_c_reaps_the_controller_group(tmp_path, scenario):
    """Ctrl-C in the middle of a free-clock episode: navigate exits 130 and no process group
    it started (the nodes', the controller's) has a member left."""
    proc = subprocess.Popen([*NAVIGATE, "--scenario", scenario, "--method", "external", "--no-record",
                             "--out", str(tmp_path / "out"), "--controller-timeout", "60",
                             "--controller-cmd", f"{CONTROLLER} _silent:=true"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    threading.Thread(target=read_lines, args=(proc.stdout, lines), daemon=True).start()
    try:
        deadline = time.time() + 90
        while not any(l.startswith("navigate: clock free: ") for l in lines):
            assert proc.poll() is None and time.time() < deadline, "\n".join(lines) + proc.stderr.read()
            time.sleep(0.2)
        time.sleep(2.0)   # the episode is running
        groups = stack_groups(proc.pid)
        assert len(groups) >= 6, groups   # master, map server, sim, planner, controller, recorder
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    time.sleep(0.3)
    assert [g for g in groups if group_alive(g)] == []


def evaluate(tmp_path, out, *args):
    scen = tmp_path / "scenarios"
    scen.mkdir(exist_ok=True)
    (scen / "open_a.yaml").write_text(OPEN.format(name="open_a", gx=12.5, gy=9.5))
    (scen / "open_b.yaml").write_text(OPEN.format(name="open_b", gx=12.0, gy=8.0))
    r = subprocess.run([*EVALUATE, "--scenario-dir", str(scen), "--methods", "external", "--workers", "1",
                        "--out", str(tmp_path / out), *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return r, list(csv.DictReader(open(tmp_path / out / "episodes.csv")))


def test_evaluate_with_an_external_controller(tmp_path):
    """scripts/evaluate passes the command and its clock to every worker; each row names the
    clock; the table has the method's row."""
    _, rows = evaluate(tmp_path, "ok", "--controller-cmd", CONTROLLER, "--controller-lockstep")
    assert [(r["name"], r["outcome"], r["clock"], r["error"]) for r in rows] == [
        ("open_a", "reached", "lockstep", ""), ("open_b", "reached", "lockstep", "")]
    assert "| custom (2) | External | " in open(tmp_path / "ok" / "table.md").read()


def test_evaluate_goes_on_after_a_failed_controller(tmp_path):
    """Each episode of a command that does not exist is 'controller failed' with one line
    naming the command, and the run goes on to the next one and to the tables."""
    r, rows = evaluate(tmp_path, "bad", "--controller-cmd", "no_such_controller_dln")
    assert [(r["name"], r["outcome"], r["clock"], r["error"]) for r in rows] == [
        ("open_a", "controller failed", "free", ""), ("open_b", "controller failed", "free", "")]
    assert all(r["failure"].startswith("'no_such_controller_dln' exited with status 127: ") for r in rows)
    said = [l for l in r.stderr.splitlines() if ": controller failed: " in l]
    assert len(said) == 2 and said[0].startswith("evaluate: external open_a: controller failed: "
                                                 "'no_such_controller_dln' exited"), said
    assert "Traceback" not in r.stderr
    assert "| custom (2) | External | 0.00 | 0.0 | 0.000 | 0.0 |" in open(tmp_path / "bad" / "table.md").read()


def test_bad_arguments(tmp_path):
    """The external method without a command, and a command without the method: one error
    line before anything starts."""
    r = subprocess.run([*EVALUATE, "--methods", "external", "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.strip() == \
        "evaluate: error: method external needs --controller-cmd CMD (the command that starts your controller)"
    r = subprocess.run([*NAVIGATE, "--method", "proposed", "--controller-cmd", "x", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.splitlines()[-1].endswith("error: --controller-cmd is only for method external")
    r = subprocess.run([*NAVIGATE, "--robot", "--method", "external", "--controller-cmd", "x", "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and r.stderr.startswith("navigate: error: --robot: --method external is for the simulator")
