"""scripts/evaluate on a folder of one scenario with two methods: the per-episode CSV,
summary.csv with Table II's columns, table.md, comparison.md, plots, and resuming."""
import csv
import os
import shutil
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
EVALUATE = ["/usr/bin/python3", "-P", "-m", "dln.evaluation.evaluate"]
SCENARIO = os.path.join(REPO, "test", "rostest", "scenarios", "E5_test_00001.yaml")


def run(*args):
    return subprocess.run([*EVALUATE, *args], capture_output=True, text=True, timeout=600)


def test_evaluate_folder_two_methods(tmp_path):
    scen = tmp_path / "scenarios"
    scen.mkdir()
    shutil.copy(SCENARIO, scen)
    out = tmp_path / "out"
    r = run("--scenario-dir", str(scen), "--methods", "navstack,proposed", "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert sorted(r["method"] for r in rows) == ["navstack", "proposed"]
    assert all(r["error"] == "" and r["outcome"] in ("reached", "timeout", "tipped") for r in rows)
    by = {r["method"]: r for r in rows}
    assert by["proposed"]["outcome"] == "reached"  # as the rostest deep_proposed_E5 asserts
    summary = list(csv.DictReader(open(out / "summary.csv")))
    assert list(summary[0].keys()) == ["method", "suite", "episodes", "running_time_min", "distance_m",
                                       "linear_vel_mps", "rg_pct", "failures", "c", "pc", "ps"]
    assert {s["method"] for s in summary} == {"navstack", "proposed"} and all(s["suite"] == "E5" for s in summary)
    prop = next(s for s in summary if s["method"] == "proposed")
    assert float(prop["rg_pct"]) == 100.0
    assert abs(float(prop["running_time_min"]) - float(by["proposed"]["duration_s"]) / 60) < 0.01
    table = open(out / "table.md").read().splitlines()
    assert table[0].startswith("| Env. | Method | Running time (min)") and len(table) == 4
    comparison = open(out / "comparison.md").read()
    # ours beside the paper's E5 row: "ours / paper", marked as 1 of the paper's 100 episodes
    assert "| E5 (1 of 100) | Proposed | " in comparison and " | 100 / 93 | " in comparison
    for png in ("bars.png", "attention.png", "trajectory_E5_navstack.png", "trajectory_E5_proposed.png"):
        assert os.path.getsize(out / png) > 5000, png
    again = run("--scenario-dir", str(scen), "--methods", "navstack,proposed", "--workers", "1", "--out", str(out))
    assert again.returncode == 0 and "2 already done, 0 to run" in again.stdout
    assert len(list(csv.DictReader(open(out / "episodes.csv")))) == 2


def test_evaluate_bad_arguments(tmp_path):
    r = run("--methods", "dwa", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.strip() == \
        "evaluate: error: --methods: unknown method 'dwa' (expected navstack, expert, gc, tc, proposed)"
    r = run("--scenario-dir", str(tmp_path / "none"), "--out", str(tmp_path))
    assert r.returncode == 2 and "no such folder" in r.stderr
    r = run("--models", str(tmp_path / "nomodels"), "--methods", "navstack,proposed", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.strip() == \
        f"evaluate: error: --models: {tmp_path / 'nomodels' / 'proposed'}: no such model folder"
