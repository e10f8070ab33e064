"""scripts/collect end to end on a few scenarios, with a crashed and a hung worker.

Runs the real stack (master, sim, planner, navstack expert) in 1 worker process."""
import csv
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COLLECT = ["-P", "-m", "dln.ros.collect"]
BIN = os.path.join(REPO, "build", "bin")

pytestmark = pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "navstack_node")), reason="stack not built")


def run_collect(out, fault="", timeout=240, extra=()):
    # Every process of the run inherits DLN_RUN_TAG, so leftovers can be found in /proc.
    env = dict(os.environ, DLN_WORKER_FAULT=fault, DLN_RUN_TAG=str(out))
    return subprocess.run([sys.executable, *COLLECT, "--out", str(out), "--suites", "E1", "--limit", "2",
                           "--workers", "1", *extra], env=env, capture_output=True, text=True, timeout=timeout)


def rows(out):
    with open(os.path.join(out, "index.csv"), newline="") as f:
        return list(csv.DictReader(f))


def test_collects_bags_and_resumes(tmp_path):
    result = run_collect(tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    first = rows(tmp_path)
    assert [r["name"] for r in sorted(first, key=lambda r: r["name"])] == ["E1_train_00000", "E1_train_00001"]
    import rosbag
    required = {"/scan", "/odom", "/tf", "/tf_static", "/tracked_persons", "/global_plan", "/global_plan/sampled",
                "/global_plan/subgoal", "/cmd_vel", "/sim/state", "/sim/episode", "/clock", "/map"}
    for r in first:
        assert r["outcome"] == "reached", r
        assert os.path.getsize(r["bag"]) == int(r["bag_bytes"]) > 10000
        assert not os.path.exists(r["bag"] + ".tmp")
        with rosbag.Bag(r["bag"]) as bag:
            topics = bag.get_type_and_topic_info().topics
            assert required <= set(topics), required - set(topics)
            # one sim/state per tick, ticks 0..N
            assert topics["/sim/state"].message_count == int(r["ticks"]) + 1
    # Resumable: a second run finds everything done and adds nothing.
    again = run_collect(tmp_path)
    assert again.returncode == 0
    assert "2 already done, 0 to run" in again.stdout
    assert len(rows(tmp_path)) == 2


def test_crashed_worker_is_replaced_and_the_episode_retried_once(tmp_path):
    result = run_collect(tmp_path, fault="crash:E1_train_00000")
    assert result.returncode == 0, result.stderr[-2000:]
    by_name = {r["name"]: r for r in rows(tmp_path)}
    assert by_name["E1_train_00001"]["outcome"] == "reached"
    assert by_name["E1_train_00000"]["outcome"] == "error"  # crashed on both tries, then given up
    assert "worker exited" in result.stderr
    assert processes_tagged(tmp_path) == []  # the dead worker's nodes were reaped


def processes_tagged(tag):
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                if f"DLN_RUN_TAG={tag}".encode() in f.read().split(b"\0"):
                    found.append(pid)
        except OSError:
            pass
    return found


def test_hung_worker_is_killed_after_the_timeout(tmp_path):
    result = run_collect(tmp_path, fault="hang:E1_train_00001", extra=("--episode-timeout", "4"))
    assert result.returncode == 0, result.stderr[-2000:]
    by_name = {r["name"]: r for r in rows(tmp_path)}
    assert by_name["E1_train_00000"]["outcome"] == "reached"
    assert by_name["E1_train_00001"]["outcome"] == "error"
    assert "worker hung" in result.stderr
    # No worker and no node of the killed workers survives.
    assert processes_tagged(tmp_path) == []


def test_navstack_params_reach_the_node(tmp_path):
    # expert/max_linear_speed 0.3 instead of 0.6: the recorded odometry never goes faster;
    # on today's pool of worker processes (the other tests run on the default, Dask)
    result = run_collect(tmp_path, extra=("--limit", "1", "--navstack-param", "expert/max_linear_speed=0.3",
                                          "--engine", "pool"))
    assert result.returncode == 0, result.stderr[-2000:]
    (row,) = rows(tmp_path)
    import rosbag
    with rosbag.Bag(row["bag"]) as bag:
        speeds = [m.twist.twist.linear.x for _, m, _ in bag.read_messages(topics=["/odom"])]
    assert len(speeds) > 50
    assert 0.25 < max(speeds) <= 0.3 + 0.02


def test_malformed_navstack_param_is_refused(tmp_path):
    result = run_collect(tmp_path, extra=("--navstack-param", "expert/max_linear_speed"))
    assert result.returncode == 2
    assert result.stderr.strip() == "collect: error: --navstack-param 'expert/max_linear_speed': expected NAME=VALUE"
    assert not os.path.exists(os.path.join(tmp_path, "index.csv"))


def test_an_unreachable_scheduler_is_one_line_and_writes_no_index(tmp_path):
    import socket
    with socket.socket() as s:   # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    result = run_collect(tmp_path, extra=("--scheduler", f"tcp://127.0.0.1:{port}"))
    assert result.returncode == 1
    assert result.stderr.strip() == (f"collect: error: no Dask scheduler answers at tcp://127.0.0.1:{port} within 5 s "
                                     "(OSError); docs/cluster.md starts one")
    assert not os.path.exists(os.path.join(tmp_path, "index.csv"))
