"""Bad scenarios stop sim_node before anything starts: one line naming file and field,
non-zero exit, no hang. Runs the real node against a real ROS master."""
import os
import subprocess

import pytest

from dln import REPO
from dln.ros.roslaunchless import BIN

GOOD = """map: foyer
seed: 3
start: [9.0, 9.0, 0.0]
goal: [20.5, 16.6]
"""

pytestmark = pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "sim_node")), reason="sim_node not built")


def run_sim(master, scenario_path):
    argv = [os.path.join(BIN, "sim_node"), f"__name:=sim_{os.getpid()}", f"_scenario:={scenario_path}",
            f"_map_dirs:={os.path.join(REPO, 'worlds', 'maps')}"]
    return subprocess.run(argv, env=master.env, capture_output=True, text=True, timeout=20)


def fatal_lines(result):
    text = result.stdout + result.stderr
    return [line for line in text.splitlines() if "FATAL" in line]


@pytest.mark.parametrize(
    "text, field",
    [
        (GOOD + "colour: red\n", "colour"),
        (GOOD.replace("goal: [20.5, 16.6]\n", ""), "goal"),
        (GOOD.replace("[9.0, 9.0, 0.0]", "[90.0, 9.0, 0.0]"), "start"),
        (GOOD.replace("[20.5, 16.6]", "[12.85, 11.55]"), "goal"),  # inside a pillar
        (GOOD + "obstacles:\n  - {type: box, center: [9.2, 9.0], size: [0.6, 0.6, 0.6]}\n", "start"),
        (GOOD + "people:\n  - {start: [12.0, 9.0], waypoints: [[12.0, nan]]}\n", "people[0].waypoints[0]"),
        (GOOD + "people:\n  - {trajectory: [[0.0, 12.0, 9.0], [0.4, 12.5, 9.0], [0.4, 13.0, 9.0]]}\n",
         "people[0].trajectory[2][0]"),  # a recorded person's time that does not increase
        (GOOD + "people:\n  - {trajectory: [[0.0, 12.0, 9.0], [0.4, .nan, 9.0]]}\n", "people[0].trajectory[1][1]"),
        (GOOD + "recorded_mode: walk\n", "recorded_mode"),
    ],
)
def test_bad_scenario_fails_fast_with_one_line(master, tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = run_sim(master, str(path))
    assert result.returncode == 1
    lines = fatal_lines(result)
    assert len(lines) == 1, result.stdout + result.stderr
    assert str(path) in lines[0] and field in lines[0], lines[0]


def test_missing_map_image_names_the_map_file(master, tmp_path):
    (tmp_path / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    scenario = tmp_path / "s.yaml"
    scenario.write_text(GOOD.replace("map: foyer", f"map: {tmp_path / 'room.yaml'}"))
    result = run_sim(master, str(scenario))
    assert result.returncode == 1
    lines = fatal_lines(result)
    assert len(lines) == 1 and "room.yaml" in lines[0] and "image" in lines[0], lines


def test_missing_scenario_parameter(master):
    argv = [os.path.join(BIN, "sim_node"), "__name:=sim_noparam"]
    result = subprocess.run(argv, env=master.env, capture_output=True, text=True, timeout=20)
    assert result.returncode == 1
    assert "~scenario" in " ".join(fatal_lines(result))


def test_good_scenario_passes_the_checker():
    result = subprocess.run([os.path.join(BIN, "scenario_check"), "--map-dir", os.path.join(REPO, "worlds", "maps"),
                             os.path.join(REPO, "test", "rostest", "scenarios", "contract.yaml")],
                            capture_output=True, text=True, timeout=20)
    assert result.returncode == 0 and result.stdout.startswith("OK"), result.stderr
