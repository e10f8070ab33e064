"""Parameters: dln.params (Python) and src/params via the real C++ nodes reject unknown
names, wrong types and out-of-range values with one line naming the file or node and the
key; the shipped config/ files load into the nodes' tables; the robot description is one
file that the C++ build and the Python side read alike."""
import importlib.machinery
import importlib.util
import os
import re
import subprocess

import pytest

from dln import REPO
from dln import robot as R
from dln.params import Param, ParamError, ParamTable
from dln.ros.roslaunchless import BIN

CONFIG = os.path.join(REPO, "config")


def table():
    return ParamTable([Param("rate", float, 1.0, "Hz", 0.0, 10.0), Param("count", int, 2, "n", 0),
                       Param("flag", bool, False, "switch"), Param("mode", str, "a", "m", choices=("a", "b")),
                       Param("group/speed", float, 0.5, "m/s")])


def test_yaml_values_nested_keys_and_int_for_float(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("rate: 2\ncount: 3\nflag: true\nmode: b\ngroup: {speed: 0.25}\n")
    v = table().load_yaml(str(f))
    assert v == {"rate": 2.0, "count": 3, "flag": True, "mode": "b", "group/speed": 0.25}
    assert isinstance(v["rate"], float)


@pytest.mark.parametrize("text, message", [
    ("rat: 2\n", "rat: unknown parameter (allowed: count, flag, mode, rate)"),
    ("group: {sped: 1}\n", "group/sped: unknown parameter (allowed: group/speed)"),
    ("count: 2.5\n", "count: expected an integer, got 2.5"),
    ("flag: 1\n", "flag: expected a bool, got 1"),
    ("rate: 'fast'\n", "rate: expected a number, got 'fast'"),
    ("rate: 11\n", "rate: 11.0 is out of range [0.0, 10.0]"),
    ("mode: c\n", "mode: 'c' is not one of a, b"),
    ("- 1\n", "expected a mapping"),
    ("rate: [1,\n", "yaml: syntax error"),
])
def test_bad_files_name_the_file_and_key(tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParamError) as e:
        table().load_yaml(str(f))
    assert str(e.value).startswith(f"{f}: ") and message in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def test_ros_parameters_are_checked_like_file_values():
    names = ["/deep_nav/rate", "/other/x", "/deep_nav/group/speed"]
    got = {"/deep_nav/rate": 3, "/deep_nav/group/speed": 0.1}
    v = table().load_ros(table().defaults(), "/deep_nav", lambda: names, got.get)
    assert v["rate"] == 3.0 and v["group/speed"] == 0.1
    with pytest.raises(ParamError, match=r"^/deep_nav ~: colour: unknown parameter"):
        table().load_ros({}, "/deep_nav", lambda: ["/deep_nav/colour"], lambda n: "red")


def test_robot_description_is_complete_and_checked(tmp_path):
    r = R.load()
    assert r.footprint == (0.70, 0.56) and r.goal_tolerance == 0.5
    text = open(R.default_path()).read()
    missing = tmp_path / "r.yaml"
    missing.write_text(re.sub(r"(?m)^goal_tolerance:.*\n", "", text))
    with pytest.raises(ParamError, match="goal_tolerance: missing"):
        R.load(str(missing))
    small = tmp_path / "s.yaml"
    small.write_text(text.replace("circumscribed_radius: 0.45", "circumscribed_radius: 0.40"))
    with pytest.raises(ParamError, match="circumscribed_radius: 0.4 is less than half the footprint's diagonal"):
        R.load(str(small))


def test_cpp_header_matches_the_description():
    header = os.path.join(os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build")), "gen", "include", "dln",
                          "robot_description.hpp")
    if not os.path.exists(header):
        pytest.skip("not built")
    assert open(header).read() == R.cpp_header(R.load(), "config/robot.yaml")


def deep_nav_table():
    loader = importlib.machinery.SourceFileLoader("deep_nav_node", os.path.join(REPO, "nodes", "deep_nav_node"))
    spec = importlib.util.spec_from_loader("deep_nav_node", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module.param_table()


def test_shipped_deep_nav_file_loads():
    values = deep_nav_table().load_yaml(os.path.join(CONFIG, "deep_nav.yaml"))
    assert values["goal_stop_distance"] == 0.4 and values["max_linear_speed"] == R.load().max_linear_speed


# -- the C++ nodes, against a real master ------------------------------------------------

NODES = {"sim_node": ["_scenario:=" + os.path.join(REPO, "test", "rostest", "scenarios", "E5_test_00001.yaml")],
         "navstack_node": [], "global_planner_node": []}
pytestmark_nodes = pytest.mark.skipif(not all(os.path.exists(os.path.join(BIN, n)) for n in NODES),
                                      reason="nodes not built")


_runs = iter(range(1_000_000))


def run_node(master, node, *args, timeout=20):
    """The node under a name of its own: private parameters stay on the master after a run."""
    argv = [os.path.join(BIN, node), f"__name:={node}_{next(_runs)}"] + NODES[node] + list(args)
    return subprocess.run(argv, env=master.env, capture_output=True, text=True, timeout=timeout)


def fatal(result):
    lines = [line for line in (result.stdout + result.stderr).splitlines() if "FATAL" in line]
    assert result.returncode == 1 and len(lines) == 1, result.stdout + result.stderr
    return lines[0]


@pytestmark_nodes
@pytest.mark.parametrize("node, arg, message", [
    ("sim_node", "_lockstep_timout:=2.0", "~: lockstep_timout: unknown parameter (did you mean lockstep_timeout?)"),
    ("sim_node", "_lidar/beams:=many", "~: lidar/beams: expected an integer, got a string"),
    ("sim_node", "_on_episode_end:=stop", "on_episode_end: 'stop' is not one of continue, exit, pause"),
    ("navstack_node", "_expert/social_weight:=abc", "~: expert/social_weight: expected a number, got a string"),
    ("navstack_node", "_mode:=fast", "~: mode: 'fast' is not one of baseline, expert"),
    ("global_planner_node", "_num_waypoints:=0", "~: num_waypoints: 0 is out of range [1, "),
])
def test_cpp_nodes_refuse_bad_ros_parameters(master, node, arg, message):
    line = fatal(run_node(master, node, arg))
    assert message in line, line


@pytestmark_nodes
def test_cpp_node_names_the_bad_file_and_key(master, tmp_path):
    bad = tmp_path / "navstack.yaml"
    bad.write_text("costmap:\n  window_size: true\n")
    line = fatal(run_node(master, "navstack_node", f"_params_file:={bad}"))
    assert f"{bad}: costmap/window_size: expected a number, got 'true'" in line, line
    expert = tmp_path / "expert.yaml"
    expert.write_text("social_weigth: 9\n")
    line = fatal(run_node(master, "navstack_node", f"_expert_file:={expert}"))
    assert f"{expert}: expert/social_weigth: unknown parameter (did you mean expert/social_weight?)" in line, line


@pytestmark_nodes
def test_shipped_files_load_into_the_cpp_nodes(master):
    """Every key of config/{sim,navstack*,planner}.yaml is known and well typed: the nodes get past
    their parameters (and then wait for their inputs: ended by the timeout, not by an error)."""
    for node in NODES:
        try:
            result = run_node(master, node, timeout=3)
        except subprocess.TimeoutExpired as e:
            out = (e.stdout or b"").decode() + (e.stderr or b"").decode()
            assert "FATAL" not in out, out
            continue
        pytest.fail(f"{node} exited {result.returncode}: {result.stdout + result.stderr}")
