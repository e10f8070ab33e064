"""scripts/evaluate on a folder of one scenario with two methods: the per-episode CSV,
summary.csv with Table II's columns, table.md, comparison.md, plots, and resuming."""
import csv
import os
import shutil
import subprocess

import pytest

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
        "evaluate: error: --methods: unknown method 'dwa' (expected navstack, expert, gc, tc, proposed, external)"
    r = run("--scenario-dir", str(tmp_path / "none"), "--out", str(tmp_path))
    assert r.returncode == 2 and "no such folder" in r.stderr
    r = run("--models", str(tmp_path / "nomodels"), "--methods", "navstack,proposed", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.strip() == \
        f"evaluate: error: --models: {tmp_path / 'nomodels' / 'proposed'}: no such model folder"


def test_an_unknown_recovery_behaviour_is_one_line_naming_it(tmp_path):
    # the Nav. Stack refuses to start; the episode's error (and the retry line) is the node's
    # one line, without rosconsole's colour codes, and no row claims an outcome
    scen = tmp_path / "scenarios"
    scen.mkdir()
    shutil.copy(SCENARIO, scen)
    out = tmp_path / "out"
    r = run("--scenario-dir", str(scen), "--methods", "navstack", "--workers", "1", "--out", str(out),
            "--navstack-param", "baseline/recovery_sequence=escape,dance")
    (row,) = list(csv.DictReader(open(out / "episodes.csv")))
    assert "unknown recovery behaviour 'dance' in recovery_sequence" in row["error"], row["error"]
    assert "\x1b" not in row["error"] and "\x1b" not in r.stderr
    assert row["outcome"] == ""


# ----------------------------------------------------------------------------- resuming

def scenario(name, suite="E5"):
    """A scenario_tasks tuple (suite, name, path, map YAML); the files are not read."""
    return (suite, name, f"scenarios/{name}.yaml", "maps/foyer.yaml")


def row(method, name, bag="", error="", outcome="reached"):
    from dln.evaluation import evaluate
    return {**dict.fromkeys(evaluate.FIELDS, ""), "method": method, "suite": "E5", "name": name,
            "scenario": f"scenarios/{name}.yaml", "bag": bag or f"bags/{name}_{method}.bag", "error": error,
            "outcome": "" if error else outcome, "attempts": "1"}


def write_rows(path, rows):
    from dln.evaluation import evaluate
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=evaluate.FIELDS)
        w.writeheader()
        w.writerows(rows)


def resume(path, methods, scenarios, bad_bags=()):
    """evaluate.resume with bags that are all fine but bad_bags; (rows, todo names, log lines)."""
    from dln.evaluation import evaluate
    log = []
    rows, todo = evaluate.resume(str(path), methods, scenarios,
                                 check_bag=lambda b: "missing" if b in bad_bags else None, log=log.append)
    return rows, [(m, s[1]) for m, s in todo], log


def test_torn_last_row_is_dropped_and_runs_again(tmp_path):
    from dln.evaluation import evaluate
    path = tmp_path / "episodes.csv"
    write_rows(path, [row("navstack", "a"), row("navstack", "b")])
    whole = path.read_bytes()
    with open(path, "ab") as f:  # a crash in the middle of writing c's row
        f.write(b"navstack,E5,c,scenarios/c.yaml,bags/c_navstack.bag,12.")
    rows, todo, log = resume(path, ["navstack"], [scenario(n) for n in "abc"])
    assert [r["name"] for r in rows] == ["a", "b"] and todo == [("navstack", "c")]
    assert log == ["evaluate: episodes.csv: dropped a torn last row (line 4); that episode runs again"]
    assert path.read_bytes() == whole                       # rewritten without it
    assert not os.path.exists(str(path) + ".tmp")
    index, writer = evaluate.open_index(str(path), rows)    # c's row of the rerun starts a line of its own
    writer.writerow(row("navstack", "c"))
    index.close()
    assert [r["name"] for r in csv.DictReader(open(path))] == ["a", "b", "c"]
    rows, todo, log = resume(path, ["navstack"], [scenario(n) for n in "abc"])
    assert len(rows) == 3 and todo == [] and log == []


def test_a_last_row_short_of_fields_is_torn(tmp_path):
    """A cut inside a quoted error of several lines ends with a newline, but the row has fewer
    fields than the header; a malformed row in the middle goes too."""
    path = tmp_path / "episodes.csv"
    write_rows(path, [row("gc", "a"), row("gc", "b")])
    text = path.read_text().splitlines(keepends=True)
    text.insert(2, "gc,E5,x,too,few\r\n")
    path.write_text("".join(text) + 'gc,E5,c,scenarios/c.yaml,bags/c_gc.bag,3.0,"worker died\n')
    rows, todo, log = resume(path, ["gc"], [scenario(n) for n in "abcx"])
    assert [r["name"] for r in rows] == ["a", "b"] and todo == [("gc", "c"), ("gc", "x")]
    assert log == ["evaluate: episodes.csv: dropped a malformed row (line 3); that episode runs again",
                   "evaluate: episodes.csv: dropped a torn last row (line 5); that episode runs again"]
    assert [r["name"] for r in csv.DictReader(open(path))] == ["a", "b"]


def test_duplicates_collapse_to_the_newest_valid_row(tmp_path):
    path = tmp_path / "episodes.csv"
    write_rows(path, [row("tc", "a", error="worker died"), row("tc", "b", outcome="timeout"), row("tc", "a"),
                      row("tc", "b", outcome="reached"), row("tc", "c"), row("tc", "c", error="hung"),
                      row("tc", "d", error="hung"), row("tc", "d", error="hung again")])
    rows, todo, log = resume(path, ["tc"], [scenario(n) for n in "abcd"])
    # in the order of the rows kept (a's at line 4, b's at 5, c's first at 6)
    assert [(r["name"], r["outcome"], r["error"]) for r in rows] == [("a", "reached", ""), ("b", "reached", ""),
                                                                     ("c", "reached", "")]
    assert todo == [("tc", "d")]      # no valid row: its error row goes, it runs again
    assert log == ["evaluate: episodes.csv: dropped 4 duplicate rows (the newest valid row of each method and "
                   "scenario is kept)"]
    assert [(r["name"], r["outcome"]) for r in csv.DictReader(open(path))] == [("a", "reached"), ("b", "reached"),
                                                                               ("c", "reached")]


def test_a_deleted_bag_runs_again(tmp_path):
    path = tmp_path / "episodes.csv"
    write_rows(path, [row("proposed", "a"), row("proposed", "b"), row("gc", "b")])
    rows, todo, log = resume(path, ["proposed"], [scenario("a"), scenario("b")],
                             bad_bags={"bags/b_proposed.bag", "bags/b_gc.bag"})
    assert todo == [("proposed", "b")]
    # gc is not in this run: its row stays as it is, bag unchecked
    assert [(r["method"], r["name"]) for r in rows] == [("proposed", "a"), ("gc", "b")]
    assert log == ["evaluate: episodes.csv: proposed b: bag bags/b_proposed.bag is missing; that episode runs again"]
    assert [(r["method"], r["name"]) for r in csv.DictReader(open(path))] == [("proposed", "a"), ("gc", "b")]


def test_bag_problem_with_rosbag(tmp_path):
    """A bag rosbag opens is fine; one cut short (a crash while recording) and a deleted one
    are not, and resume reschedules their episodes."""
    rosbag = pytest.importorskip("rosbag")
    from std_msgs.msg import String
    from dln.evaluation import evaluate
    good, cut = str(tmp_path / "a.bag"), str(tmp_path / "b.bag")
    with rosbag.Bag(good, "w") as bag:
        for _ in range(200):
            bag.write("/x", String(data="x" * 100))
    data = open(good, "rb").read()
    open(cut, "wb").write(data[:len(data) // 2])
    assert evaluate.bag_problem(good) is None
    assert evaluate.bag_problem(cut).startswith("unreadable: ")
    assert evaluate.bag_problem(str(tmp_path / "c.bag")) == "missing"
    path = tmp_path / "episodes.csv"
    write_rows(path, [row("tc", n, bag=str(tmp_path / f"{n}.bag")) for n in "abc"])
    log = []
    rows, todo = evaluate.resume(str(path), ["tc"], [scenario(n) for n in "abc"], log=log.append)
    assert [r["name"] for r in rows] == ["a"] and [s[1] for _, s in todo] == ["b", "c"]
    assert len(log) == 2 and cut in log[0] and str(tmp_path / "c.bag") in log[1]


def test_a_new_index_and_an_old_header(tmp_path):
    from dln.evaluation import evaluate
    rows, todo, log = resume(tmp_path / "none.csv", ["gc"], [scenario("a")])
    assert rows == [] and todo == [("gc", "a")] and log == []
    path = tmp_path / "episodes.csv"
    old = [f for f in evaluate.FIELDS if f != "attempts"]
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows([old, [row("gc", "a")[k] for k in old]])
    rows, todo, log = resume(path, ["gc"], [scenario("a")])
    assert todo == [] and log == [] and rows[0]["attempts"] == ""
    assert next(csv.reader(open(path))) == evaluate.FIELDS   # rewritten with today's header


def test_rows_are_written_whole_and_fsynced(tmp_path, monkeypatch):
    from dln.evaluation import evaluate
    synced = []
    monkeypatch.setattr(evaluate.os, "fsync", synced.append)
    path = str(tmp_path / "episodes.csv")
    index, writer = evaluate.open_index(path, [])
    writes = []
    real_write = index.write
    monkeypatch.setattr(index, "write", lambda text: writes.append(text) or real_write(text))
    writer.writerow(row("gc", "a", error="line one\nline two"))
    assert len(writes) == 1 and writes[0].endswith("\r\n") and len(synced) == 2   # the header's, the row's
    index.close()
    assert [r["error"] for r in csv.DictReader(open(path, newline=""))] == ["line one\nline two"]


def test_a_retry_is_logged_and_recorded():
    from dln.evaluation import evaluate

    class Rows:
        def __init__(self):
            self.rows = []

        def writerow(self, r):
            self.rows.append(r)

    writer, log, done = Rows(), [], []
    handle = evaluate.episode_handler("gc", writer, lambda: done.append(1), log.append)
    task = {"name": "E5_test_00001", "suite": "E5", "scenario": "s.yaml", "bag": "b.bag"}
    assert handle(task, {"ok": False, "error": "worker died (exit 1)\ntraceback ..."}) == [task]
    assert log == ["evaluate: retrying gc E5_test_00001: worker died (exit 1)"] and writer.rows == []
    assert handle(task, {"ok": True, "wall_s": 3.0, "outcome": "reached"}) is None
    assert writer.rows[0]["attempts"] == 2 and writer.rows[0]["outcome"] == "reached" and done == [1]
    other = dict(task, name="E5_test_00002")
    assert handle(other, {"ok": True, "outcome": "timeout"}) is None
    assert writer.rows[1]["attempts"] == 1 and len(log) == 1
    third = dict(task, name="E5_test_00003")
    handle(third, {"ok": False, "error": "hung"})
    handle(third, {"ok": False, "error": "hung"})   # the retry errs too: recorded with its error
    assert writer.rows[2]["error"] == "hung" and writer.rows[2]["attempts"] == 2 and len(log) == 2


def test_a_scenario_that_is_not_utf8(tmp_path, capsys):
    from dln.evaluation import evaluate
    scen = tmp_path / "scen"
    scen.mkdir()
    shutil.copy(SCENARIO, scen / "a.yaml")
    text = open(SCENARIO, "rb").read()
    (scen / "b.yaml").write_bytes(text + b"# caf\xe9\n")
    out = tmp_path / "out"
    assert evaluate.main(["--scenario-dir", str(scen), "--methods", "navstack", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [f"evaluate: error: {scen / 'b.yaml'}: not UTF-8 at byte {len(text) + 5}"]
    assert not out.exists()   # nothing started, nothing written
