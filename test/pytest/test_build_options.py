"""Build options: a build without libtorch and with the kernels' portable paths only
(-DDLN_WITH_TORCH=OFF -DDLN_PORTABLE_KERNELS=ON, what an ARM robot computer without
libtorch-dev gets) configures, builds the simulator, planner, Nav. Stack, recorder, nodes and
their gtests, and passes those tests. Its own build folder (build/.options_portable) is kept
between runs, so only the first run builds everything; the folder is hidden because
roslaunch and rostest look for a node's executable everywhere in the package except in
hidden folders, and must find the main build's."""
import json
import os
import re
import subprocess

from dln import REPO

BUILD = os.path.join(os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build")), ".options_portable")


def run(argv, timeout, cwd=None):
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_build_without_torch_and_with_portable_kernels_passes_its_tests():
    cfg = run(["cmake", "-S", REPO, "-B", BUILD, "-DCMAKE_BUILD_TYPE=Release", "-DDLN_WITH_TORCH=OFF",
               "-DDLN_PORTABLE_KERNELS=ON"], 300)
    assert cfg.returncode == 0, cfg.stdout[-2000:] + cfg.stderr[-2000:]
    assert "policy kernels ON, torch operators OFF, portable kernels ON" in cfg.stdout, cfg.stdout[-2000:]
    build = run(["cmake", "--build", BUILD, "-j", str(os.cpu_count() or 2)], 2400)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    assert not os.path.exists(os.path.join(BUILD, "lib", "libdln_torch_ops.so"))
    for node in ("sim_node", "map_server_node", "global_planner_node", "navstack_node", "episode_recorder_node"):
        assert os.path.exists(os.path.join(BUILD, "bin", node)), node
    with open(os.path.join(BUILD, "compile_commands.json")) as f:
        commands = [c["command"] for c in json.load(f)]
    against_torch = [c for c in commands if re.search(r"include/torch|libtorch|torch_cpu|\bc10\b", c)]
    assert commands and not against_torch, against_torch[:1]
    test = run(["ctest", "--output-on-failure", "--timeout", "300"], 1800, cwd=BUILD)
    assert test.returncode == 0 and "100% tests passed" in test.stdout, test.stdout[-3000:]
