"""Scenarios on a map of the user's own (not in worlds/maps) through the whole stack, and
the global planner's failure named: scripts/navigate stops at once with the planner's
reason, scripts/evaluate records it in episodes.csv and the worker goes on."""
import csv
import os
import re
import subprocess
import time
import uuid

import cv2
import numpy as np
import pytest

from dln.worlds import map_search

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
NAVIGATE = ["/usr/bin/python3", "-P", "-m", "dln.ros.navigate"]
EVALUATE = ["/usr/bin/python3", "-P", "-m", "dln.evaluation.evaluate"]
NODES = ("rosmaster", "sim_node", "map_server_node", "global_planner_node", "navstack_node", "deep_nav_node")
MAP = "two_rooms_test"   # no such map in worlds/maps


def write_map(folder, name=MAP):
    """10 m x 5 m at 0.05 m: walls around, and a wall at x in [7, 7.1) that closes off the
    room x > 7.1 (no door). Start (1.5, 2.5) and goal (4.5, 2.5) lie in the open part; a
    goal at (8.5, 2.5) is clear of every wall but cannot be reached."""
    os.makedirs(folder, exist_ok=True)
    res, w, h = 0.05, 200, 100
    occ = np.zeros((h, w), dtype=bool)          # row 0 = lowest y
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[:, 140:142] = True
    img = np.where(np.flipud(occ), 0, 254).astype(np.uint8)   # image row 0 = highest y
    assert cv2.imwrite(os.path.join(folder, name + ".pgm"), img)
    with open(os.path.join(folder, name + ".yaml"), "w") as f:
        f.write(f"image: {name}.pgm\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return os.path.join(folder, name + ".yaml")


def write_scenario(path, goal, map_field=MAP, time_limit=60.0):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(f"map: {map_field}\nseed: 1\ntime_limit: {time_limit}\nstart: [1.5, 2.5, 0.0]\n"
                f"goal: [{goal[0]}, {goal[1]}]\nobstacles: []\npeople: []\n")
    return str(path)


def ros_processes(mark):
    """PIDs of the ROS processes whose environment holds DLN_TEST_MARK=mark: the ones a run
    started (they inherit it), not those of other jobs on the machine."""
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout.splitlines()[1:]
    pids = set()
    for line in out:
        pid, args = line.split(None, 1)
        if any(n in args for n in NODES):
            try:
                with open(f"/proc/{pid}/environ", "rb") as f:
                    if f"DLN_TEST_MARK={mark}".encode() in f.read().split(b"\0"):
                        pids.add(int(pid))
            except OSError:
                pass
    return pids


def run(cmd, timeout=300):
    """Runs cmd; asserts that every ROS process it started is gone afterwards."""
    mark = uuid.uuid4().hex
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=dict(os.environ, DLN_TEST_MARK=mark))
    took = time.time() - t0
    time.sleep(0.2)
    assert ros_processes(mark) == set(), "ROS processes left behind"
    return r, took


# ----------------------------------------------------------------------------- the search

def test_map_search_order(tmp_path, monkeypatch):
    beside = write_map(str(tmp_path / "scen"))
    first = write_map(str(tmp_path / "a"))
    write_map(str(tmp_path / "b"))
    only_b = write_map(str(tmp_path / "b"), "other")
    env_map = write_map(str(tmp_path / "env"), "env_only")
    scenario = write_scenario(str(tmp_path / "scen" / "s.yaml"), (4.5, 2.5))
    monkeypatch.setenv("DLN_MAP_DIR", f"{tmp_path / 'none'}:{tmp_path / 'env'}")
    dirs = map_search.search_dirs([str(tmp_path / "a") + ":" + str(tmp_path / "b")])
    assert dirs == [str(tmp_path / d) for d in ("a", "b", "none", "env")] + [map_search.DEFAULT_DIR]
    assert map_search.resolve_map(MAP, scenario, dirs) == beside          # the scenario's folder first
    assert map_search.resolve_map(MAP, str(tmp_path / "x.yaml"), dirs) == first   # then --map-dir, in order
    assert map_search.resolve_map("other", scenario, dirs) == only_b
    assert map_search.resolve_map("env_only", scenario, dirs) == env_map  # then $DLN_MAP_DIR
    assert map_search.resolve_map("foyer", scenario, dirs) == os.path.join(REPO, "worlds", "maps", "foyer.yaml")
    assert map_search.resolve_map("../a/" + MAP + ".yaml", scenario, dirs) == first   # a relative path
    assert map_search.resolve_map(only_b, scenario, []) == only_b                   # an absolute one
    with pytest.raises(map_search.MapNotFound) as e:
        map_search.resolve_map("nowhere", scenario, dirs)
    msg = str(e.value)
    assert msg.startswith(scenario + ": map: ") and "nowhere" in msg and "\n" not in msg
    for d in dirs:
        assert os.path.join(d, "nowhere.yaml") in msg


def test_a_map_without_a_free_cell_is_one_line_before_anything_starts(tmp_path):
    maps = tmp_path / "maps"
    yaml_path = write_map(str(maps), "solid")
    cv2.imwrite(str(maps / "solid.pgm"), np.zeros((100, 200), dtype=np.uint8))   # all occupied
    scenario = write_scenario(str(tmp_path / "scen" / "on_solid.yaml"), (4.5, 2.5), map_field="solid")
    out = tmp_path / "out"
    for cmd, who in (([*EVALUATE, "--scenario-dir", str(tmp_path / "scen"), "--methods", "navstack",
                       "--map-dir", str(maps), "--out", str(out)], "evaluate"),
                     ([*NAVIGATE, "--scenario", scenario, "--method", "navstack", "--map-dir", str(maps),
                       "--out", str(out)], "navigate")):
        r, took = run(cmd, timeout=60)
        lines = r.stderr.strip().splitlines()
        assert r.returncode != 0 and len(lines) == 1, r.stderr
        assert lines[0].startswith(f"{who}: error: ") and f"{yaml_path}: no free cell" in lines[0], lines[0]
        assert took < 20 and not (out / "logs").exists()   # nothing started


def test_missing_map_one_line_before_any_worker(tmp_path):
    scen = tmp_path / "scen"
    scenario = write_scenario(str(scen / "lost.yaml"), (4.5, 2.5), map_field="nowhere_map")
    (tmp_path / "maps").mkdir()
    out = tmp_path / "out"
    r, took = run([*EVALUATE, "--scenario-dir", str(scen), "--methods", "navstack", "--map-dir", str(tmp_path / "maps"),
                   "--out", str(out)], timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    assert lines[0].startswith(f"evaluate: error: {scenario}: map: ") and "nowhere_map" in lines[0]
    for place in (str(scen / "nowhere_map.yaml"), str(tmp_path / "maps" / "nowhere_map.yaml"),
                  os.path.join(REPO, "worlds", "maps", "nowhere_map.yaml")):
        assert place in lines[0]
    assert took < 20 and not (out / "logs").exists()   # no worker started
    r, _ = run([*NAVIGATE, "--scenario", scenario, "--method", "expert", "--out", str(out)], timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert lines[0].startswith(f"navigate: error: {scenario}: map: ") and "nowhere_map" in lines[0]
    assert os.path.join(REPO, "worlds", "maps", "nowhere_map.yaml") in lines[0]


def test_an_old_episode_index_gets_the_failure_column(tmp_path):
    """Resuming into an episodes.csv written before the column `failure`: the file is rewritten
    with today's header, its rows kept (failure empty), and new rows line up with it."""
    from dln.evaluation import evaluate
    old = [f for f in evaluate.FIELDS if f != "failure"]
    path = str(tmp_path / "episodes.csv")
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=old)
        w.writeheader()
        w.writerow({k: ("navstack" if k == "method" else "E5_test_00000" if k == "name" else "1") for k in old})
    rows = list(csv.DictReader(open(path)))
    index, writer = evaluate.open_index(path, rows)
    writer.writerow({"method": "navstack", "name": "closed", "failure": "no path", "outcome": "aborted"})
    index.close()
    again = list(csv.DictReader(open(path)))
    assert list(again[0].keys()) == evaluate.FIELDS
    assert [(r["name"], r["failure"], r["outcome"]) for r in again] == [("E5_test_00000", "", "1"),
                                                                       ("closed", "no path", "aborted")]
    index, writer = evaluate.open_index(path, again)   # today's header: appended to as it is
    index.close()
    assert list(csv.DictReader(open(path))) == again


# ----------------------------------------------------------------------------- through the stack

def test_navigate_on_a_user_map_and_planner_failure(tmp_path):
    maps = str(tmp_path / "my_maps")
    write_map(maps)
    reach = write_scenario(str(tmp_path / "scen" / "reach.yaml"), (4.5, 2.5))
    r, _ = run([*NAVIGATE, "--scenario", reach, "--method", "expert", "--map-dir", maps, "--no-record",
                "--out", str(tmp_path / "out_reach")])
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "navigate: episode reached" in r.stdout and "reached yes" in r.stdout, r.stdout[-2000:]

    # A goal in the closed room: valid (clear of walls), but the planner finds no path. The
    # episode stops right after the planner says so (a few ticks; the sim runs on in lockstep
    # while the worker reacts) instead of running its 300 s.
    closed = write_scenario(str(tmp_path / "scen" / "closed.yaml"), (8.5, 2.5), time_limit=300.0)
    check = subprocess.run([os.path.join(REPO, "build", "bin", "scenario_check"), "--map-dir", maps, closed],
                           capture_output=True, text=True, timeout=30)
    assert check.returncode == 0, check.stderr
    out = tmp_path / "out_closed"
    r, took = run([*NAVIGATE, "--scenario", closed, "--method", "expert", "--map-dir", maps, "--out", str(out)])
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stdout[-2000:] + r.stderr[-2000:]
    m = re.fullmatch(r"navigate: error: the global planner failed: (.+); episode stopped after ([0-9.]+) s simulated "
                     r"\(bag (.+)\)", lines[0])
    assert m, lines[0]
    assert float(m.group(2)) < 30.0 and os.path.getsize(m.group(3)) > 0 and took < 90
    assert "no plan" not in r.stdout


def test_evaluate_on_a_user_map_records_the_failure(tmp_path):
    scen = tmp_path / "scen"
    write_map(str(scen))       # the map beside the scenarios (skipped as a scenario)
    write_scenario(str(scen / "a_closed.yaml"), (8.5, 2.5), time_limit=300.0)
    write_scenario(str(scen / "b_reach.yaml"), (4.5, 2.5))
    out = tmp_path / "out"
    r, _ = run([*EVALUATE, "--scenario-dir", str(scen), "--methods", "navstack", "--workers", "1", "--out", str(out)],
               timeout=400)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "2 scenarios x 1 methods" in r.stdout
    rows = {row["name"]: row for row in csv.DictReader(open(out / "episodes.csv"))}
    assert sorted(rows) == ["a_closed", "b_reach"]
    closed, reach = rows["a_closed"], rows["b_reach"]
    # the planner's reason, the episode scored as not reached, its bag written
    assert closed["error"] == "" and closed["failure"] and closed["outcome"] == "aborted", closed
    assert closed["reached"] == "False" and float(closed["duration_s"]) < 30.0
    assert os.path.getsize(closed["bag"]) > 0
    # the worker's next episode runs normally
    assert reach["error"] == "" and reach["failure"] == "" and reach["outcome"] == "reached", reach
    assert reach["reached"] == "True"
    summary = list(csv.DictReader(open(out / "summary.csv")))
    assert [(s["suite"], s["episodes"], s["rg_pct"]) for s in summary] == [("custom", "2", "50.0")]
