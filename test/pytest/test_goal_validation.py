"""A scenario's goal in an obstacle or within the robot's radius of one (the global planner's
lethal zone) is rejected by scenario validation, in Python (dln.worlds.generator) and C++
(scenario_check) alike, with one line naming the file and the field goal."""
import glob
import os
import subprocess

import numpy as np
import pytest
import yaml

from dln.robot import robot
from dln.worlds import generator as gen

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SCENARIO_CHECK = os.path.join(REPO, "build", "bin", "scenario_check")
DEFAULT = os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml")


def scenario_check(paths):
    """{path: None (OK) or its error line} from one scenario_check run."""
    if not os.access(SCENARIO_CHECK, os.X_OK):
        pytest.skip("build/bin/scenario_check not built")
    r = subprocess.run([SCENARIO_CHECK, "--map-dir", gen.MAPS_DIR, "--"] + list(paths), capture_output=True,
                       text=True, timeout=120)
    errors = r.stderr.strip().splitlines()
    out = {}
    for p in paths:
        if "OK " + p in r.stdout.splitlines():
            out[p] = None
        else:
            lines = [e for e in errors if e.startswith(p + ": ")]
            assert len(lines) == 1, (p, r.stdout, r.stderr)
            out[p] = lines[0]
    return out


def with_goal(tmp_path, name, goal, obstacles=None):
    scn = yaml.safe_load(open(DEFAULT))
    scn["goal"] = [float(goal[0]), float(goal[1])]
    if obstacles is not None:
        scn["obstacles"] = obstacles
    path = str(tmp_path / (name + ".yaml"))
    gen.write_scenario(scn, path)
    return path


def python_error(path):
    try:
        gen.load_scenario(path)
        return None
    except gen.ScenarioError as e:
        return str(e)


def test_goal_in_the_reception_desk_is_rejected(tmp_path):
    """goal [12.5, 17.5] on the foyer lies in the reception desk (it used to pass)."""
    path = with_goal(tmp_path, "desk", (12.5, 17.5))
    for err in (python_error(path), scenario_check([path])[path]):
        assert err is not None and "\n" not in err
        assert err.startswith(path + ": goal: ") and "lethal zone" in err, err
    assert python_error(DEFAULT) is None and scenario_check([DEFAULT])[DEFAULT] is None


def test_goal_near_a_scenario_obstacle(tmp_path):
    box = {"type": "box", "center": [20.5, 15.0], "size": [0.6, 0.6, 0.6], "yaw": 0.0}   # top edge at y 15.3
    r = robot().circumscribed_radius
    near = with_goal(tmp_path, "near", (20.5, 15.3 + r - 0.05), [box])
    inside = with_goal(tmp_path, "inside", (20.5, 15.1), [box])
    clear = with_goal(tmp_path, "clear", (20.5, 15.3 + r + 0.05), [box])
    cpp = scenario_check([near, inside, clear])
    for path, needle in ((near, "obstacles[0], closer than the robot radius"), (inside, "inside obstacles[0]")):
        for err in (python_error(path), cpp[path]):
            assert err is not None and err.startswith(path + ": goal: ") and needle in err, err
    assert python_error(clear) is None and cpp[clear] is None


def test_python_and_cpp_agree_near_walls(tmp_path):
    """Goals scattered over the foyer's reception desk, walls and corners: both validations
    accept and reject the same ones (and some of each)."""
    rng = np.random.default_rng(7)
    goals = np.concatenate([rng.uniform((10.0, 15.5), (16.0, 19.5), (150, 2)),   # the desk
                            rng.uniform((0.0, 0.0), (25.6, 20.6), (150, 2))])    # anywhere
    paths = [with_goal(tmp_path, "g%03d" % i, np.round(g, 3)) for i, g in enumerate(goals)]
    cpp = scenario_check(paths)
    verdicts = []
    for p in paths:
        py = python_error(p)
        assert (py is None) == (cpp[p] is None), (py, cpp[p])
        if py is not None:
            assert py.startswith(p + ": goal: ") and cpp[p].startswith(p + ": goal: "), (py, cpp[p])
        verdicts.append(py is None)
    assert 30 < sum(verdicts) < len(paths) - 30


def test_lethal_zone_is_the_planners(tmp_path):
    """Cell centre to cell centre, as src/planning/cost_grid.cpp measures it: the goal cell
    whose centre is 0.40 m from a wall cell's centre is refused although the goal is 0.35 m
    from the wall's edge (more than the goal clearance), 0.50 m is fine; a thinner robot may
    go closer."""
    import cv2
    img = np.full((80, 80), 254, dtype=np.uint8)   # 4 m x 4 m at 0.05 m, a wall column at x in [0, 0.05)
    img[:, 0] = 0
    cv2.imwrite(str(tmp_path / "wall.pgm"), img)
    (tmp_path / "wall.yaml").write_text("image: wall.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid = gen.load_map(str(tmp_path / "wall.yaml"))
    at = lambda k: (0.025 + k * 0.05, 2.0)   # noqa: E731  (k cells right of the wall cell's centre)
    assert "lethal zone" in gen.goal_problem(grid, [], at(8))        # 0.40 m
    assert "lethal zone" in gen.goal_problem(grid, [], at(8.4))      # same cell
    assert gen.goal_problem(grid, [], at(9)) is None                 # 0.45 m: not closer than the radius
    assert gen.goal_problem(grid, [], at(10)) is None                # 0.50 m
    assert gen.goal_problem(grid, [], at(8), robot_radius=0.35) is None


def test_shipped_scenarios_stay_valid():
    files = sorted(glob.glob(os.path.join(REPO, "worlds", "scenarios", "*.yaml"))
                   + glob.glob(os.path.join(REPO, "test", "rostest", "scenarios", "*.yaml")))
    assert len(files) >= 5
    for f in files:
        assert python_error(f) is None, python_error(f)
    assert all(v is None for v in scenario_check(files).values()), scenario_check(files)
