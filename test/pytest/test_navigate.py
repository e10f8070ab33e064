"""scripts/navigate on bad input: one line, exit 1, fast, and no process left behind."""
import json
import os
import shutil
import subprocess
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
NAVIGATE = ["/usr/bin/python3", "-P", "-m", "dln.ros.navigate"]
NODES = ("rosmaster", "sim_node", "map_server_node", "global_planner_node", "navstack_node", "deep_nav_node")


def ros_processes(tag):
    """The ROS processes that a run tagged `tag` started (they inherit DLN_RUN_TAG; other
    runs on this machine do not count)."""
    found = set()
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout.splitlines()[1:]
    for line in out:
        pid = int(line.split(None, 1)[0])
        if not any(n in line for n in NODES):
            continue
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                if f"DLN_RUN_TAG={tag}".encode() in f.read().split(b"\0"):
                    found.add(pid)
        except OSError:
            pass
    return found


def run(args, tmp_path):
    t0 = time.time()
    r = subprocess.run([*NAVIGATE, "--out", str(tmp_path / "out"), *args], capture_output=True, text=True,
                       timeout=60, env=dict(os.environ, DLN_RUN_TAG=str(tmp_path)))
    took = time.time() - t0
    time.sleep(0.2)
    assert ros_processes(str(tmp_path)) == set(), "navigate left ROS processes behind"
    return r, took


def test_bad_scenario_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = open(os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml")).read()
    bad.write_text(text + "colour: blue\n")
    r, took = run(["--scenario", str(bad)], tmp_path)
    assert r.returncode == 1 and took < 10
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("navigate: error: ") and "colour" in lines[0] and str(bad) in lines[0]
    r, _ = run(["--scenario", str(tmp_path / "missing.yaml")], tmp_path)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "missing.yaml" in r.stderr


def test_scenario_not_utf8_one_line(tmp_path):
    """A byte that is not UTF-8: one line naming the file and the byte's offset, status 2,
    before scenario_check or any node runs."""
    text = open(os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml"), "rb").read()
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(text + b"# caf\xe9\n")
    r, took = run(["--scenario", str(bad), "--method", "navstack"], tmp_path)
    assert r.returncode == 2 and took < 10
    assert r.stderr.splitlines() == [f"navigate: error: {bad}: not UTF-8 at byte {len(text) + 5}"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("method", ["proposed", "gc"])
def test_bad_model_one_line(tmp_path, method):
    r, took = run(["--method", method, "--model-dir", str(tmp_path / "nowhere")], tmp_path)
    assert r.returncode == 1 and took < 15
    assert r.stderr.strip() == f"navigate: error: {tmp_path / 'nowhere'}: no such model folder"
    # a model card for other inputs
    shipped = os.path.join(REPO, "models", method)
    bad = tmp_path / "bad_model"
    shutil.copytree(shipped, bad)
    card = json.load(open(bad / "card.json"))
    card["feature_spec"]["max_people"] = 4
    json.dump(card, open(bad / "card.json", "w"))
    r, _ = run(["--method", method, "--model-dir", str(bad)], tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and "max_people: model 4 vs features 10" in lines[0]


def test_bad_suite_index(tmp_path):
    r, _ = run(["--suite", "E5", "--index", "100"], tmp_path)
    assert r.returncode == 1 and r.stderr.strip() == "navigate: error: --index 100: suite E5 has 100 test scenarios"


def test_controller_pinning(tmp_path):
    """The stack pins a node (and the threads it starts) to the CPUs asked for, and
    controller_cpus picks the last allowed CPU when there are two or more."""
    from dln.ros import roslaunchless
    allowed = sorted(os.sched_getaffinity(0))
    cpus = roslaunchless.controller_cpus()
    if len(allowed) < 2:
        assert cpus is None
        pytest.skip("one CPU: nothing to pin")
    assert cpus == {allowed[-1]}
    stack = roslaunchless.Stack(str(tmp_path))
    try:
        pinned = stack.start("pinned", ["/usr/bin/python3", "-c", "import threading, time; "
                                        "t = threading.Thread(target=time.sleep, args=(5,)); t.start(); t.join()"],
                             cpus=cpus)
        free = stack.start("free", ["sleep", "5"])
        time.sleep(0.5)
        assert os.sched_getaffinity(pinned.pid) == cpus
        for tid in os.listdir(f"/proc/{pinned.pid}/task"):   # its threads too
            assert os.sched_getaffinity(int(tid)) == cpus
        assert os.sched_getaffinity(free.pid) == set(allowed)
    finally:
        stack.close()
