"""scripts/navigate --robot against a stand-in robot that replays the real Hokuyo bag
(512 beams over 180 deg, 5.6 m) on a remapped scan topic: map server, planner and the deep
node (shipped proposed policy) run in wall time, answer the scans with bounded commands,
warn once about the narrower sensor, and leave no process behind."""
import json
import os
import subprocess
import time

from test_navigate import NAVIGATE, ros_processes   # pytest puts test/pytest on sys.path

HERE = os.path.dirname(os.path.abspath(__file__))


def test_robot_mode_on_a_real_scan(tmp_path):
    tag = str(tmp_path)   # the processes this run starts inherit DLN_RUN_TAG; other runs do not count
    nav = subprocess.Popen([*NAVIGATE, "--robot",
                            "--own-master", "--method", "proposed", "--goal", "14", "9", "--remap",
                            "scan:=/front/scan", "--duration", "30", "--out", str(tmp_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ, DLN_RUN_TAG=tag))
    try:
        first = nav.stdout.readline()
        assert first.startswith("navigate: robot mode on http://127.0.0.1:"), first + nav.stderr.read()
        uri = first.split(" on ")[1].split(";")[0]
        env = dict(os.environ, ROS_MASTER_URI=uri)
        time.sleep(3.0)  # the deep node loads torch and the policy
        robot = subprocess.run(["/usr/bin/python3", os.path.join(HERE, "helpers", "robot_replay.py"),
                                "--seconds", "10"], env=env, capture_output=True, text=True, timeout=60)
        assert robot.returncode == 0, robot.stderr[-2000:]
        seen = json.loads(robot.stdout.strip().splitlines()[-1])
    finally:
        nav.terminate()
        out, err = nav.communicate(timeout=30)
    time.sleep(0.3)
    assert ros_processes(tag) == set(), "navigate --robot left processes behind"
    assert seen["scans"] >= 80 and seen["cmds"] >= 0.8 * seen["scans"], seen
    assert seen["finite"] and seen["max_v"] <= 0.6 and seen["max_w"] <= 1.2, seen
    assert seen["moving"] > 0, seen  # the policy answers the real scans with motion
    log = open(tmp_path / "logs" / "deep_nav.log").read()
    assert log.count("scan covers fewer angles than the model's 1080 beams") == 1
