"""Recorded crowds: the ETH/UCY reader (bad rows name file and line), the plaza map, the
real-crowd suites C1 (replay) and C2 (react), and real episodes through the stack in which
recorded people appear, walk their recording and leave.

    source scripts/env && /usr/bin/python3 -m pytest -q test/pytest/test_crowds.py
"""
import csv
import math
import os
import subprocess

import numpy as np
import pytest
import yaml

from dln import REPO
from dln.worlds import crowds
from dln.worlds import generator as gen
from dln.worlds import make_maps
from dln.worlds.crowds import constants as C
from dln.worlds.crowds import suite as crowd_suite

ZARA = os.path.join(REPO, "test", "data", "crowds_zara01.txt")
BIN = os.path.join(os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build")), "bin")
PY = ["/usr/bin/python3", "-P"]
GOOD_ROWS = "0.0\t1.0\t1.0\t2.0\n0.0\t2.0\t5.0\t5.0\n10.0\t1.0\t1.5\t2.0\n10.0\t2.0\t5.0\t5.5\n"


# ----------------------------------------------------------------------------- the reader

def test_reads_zara01():
    rec = crowds.read_recording(ZARA)
    assert len(rec.tracks) == 148
    assert sum(len(tr.t) for tr in rec.tracks.values()) == 5153
    assert rec.step == pytest.approx(0.4) and rec.start == 0.0 and rec.end == pytest.approx(360.4)
    x0, y0, x1, y1 = rec.extent()
    assert 15.0 < x1 - x0 < 16.0 and 12.5 < y1 - y0 < 13.0
    tr = rec.tracks[1]
    assert tr.t[0] == 0.0 and tr.xy[0].tolist() == [13.4487205051, 3.93788669527]
    assert np.all(np.diff(tr.t) > 0)
    speeds = np.concatenate([np.hypot(*np.diff(t.xy, axis=0).T) / np.diff(t.t) for t in rec.tracks.values()])
    assert 1.0 < float(np.median(speeds)) < 1.3      # test/data/README.md: about 1.15 m/s


@pytest.mark.parametrize("text, line, reason", [
    (GOOD_ROWS + "20.0\t1.0\t2.0\n", 5, "expected 4 fields (frame ped_id x y), got 3"),
    (GOOD_ROWS + "20.0\t1.0\tabc\t2.0\n", 5, "x 'abc' is not a number"),
    (GOOD_ROWS + "20.0\t1.0\t2.0\tnan\n", 5, "y 'nan' is not a finite number"),
    (GOOD_ROWS + "20.0\t1.0\tinf\t2.0\n", 5, "x 'inf' is not a finite number"),
    ("0.0\t1.0\t1.0\t2.0\n-10.0\t1.0\t1.0\t2.0\n", 2, "frame '-10.0' is not a whole number >= 0"),
    ("0.0\t1.0\t1.0\t2.0\n10.5\t1.0\t1.0\t2.0\n", 2, "frame '10.5' is not a whole number >= 0"),
    ("0.0\t1.5\t1.0\t2.0\n", 1, "ped_id '1.5' is not a whole number >= 0"),
    (GOOD_ROWS + "\n0.0\t3.0\t1.0\t2.0\n", 6, "frame 0 comes after frame 10 (rows must be in frame order)"),
    (GOOD_ROWS + "10.0\t1.0\t1.0\t2.0\n", 5, "pedestrian 1 is in frame 10 twice (line 3 too)"),
    ("0 1 1 2\n10 1 1 2 7\n", 2, "expected 4 fields (frame ped_id x y), got 5"),
])
def test_a_bad_row_is_one_line_with_file_and_line_number(tmp_path, text, line, reason):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(crowds.RecordingError) as e:
        crowds.read_recording(str(path))
    assert str(e.value) == "%s:%d: %s" % (path, line, reason)
    # on the command line: that one line, exit status 1, no traceback
    r = subprocess.run(PY + ["-m", "dln.worlds.crowds", str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr == "crowds: error: %s:%d: %s\n" % (path, line, reason)


def test_bad_files(tmp_path):
    cases = {"empty.txt": ("", "empty.txt: no rows (expected frame ped_id x y)"),
             "single.txt": ("0 1 1 1\n10 2 1 1\n", "single.txt: no pedestrian has 2 rows or more"),
             "latin1.txt": (b"0 1 1 1\n10 1 1 1\n20 1 \xe91 1\n", "latin1.txt:3: not UTF-8 text")}
    for name, (content, message) in cases.items():
        path = tmp_path / name
        (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
        with pytest.raises(crowds.RecordingError) as e:
            crowds.read_recording(str(path))
        assert str(e.value) == str(tmp_path / message)
    with pytest.raises(crowds.RecordingError, match="cannot read"):
        crowds.read_recording(str(tmp_path / "none.txt"))
    ok = subprocess.run(PY + ["-m", "dln.worlds.crowds", ZARA], capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0 and "148 pedestrians, 5153 samples, 0.0-360.4 s every 0.40 s" in ok.stdout


def test_window_cuts_and_interpolates(tmp_path):
    path = tmp_path / "gaps.txt"
    # pedestrian 1 every 0.4 s from 0 to 2.0 s; pedestrian 2 with a gap (0.4 s, then 2.0 s)
    rows = ["%d 1 %g 0" % (f, f * 0.04) for f in range(0, 60, 10)]
    rows.insert(1, "10 2 0 0")
    rows.append("50 2 1.6 3.2")
    rows.append("60 3 9 9")
    rows.append("70 3 9 9.5")
    path.write_text("\n".join(sorted(rows, key=lambda r: int(r.split()[0]))) + "\n")
    rec = crowds.read_recording(str(path))
    cut = {pid: (t, xy) for pid, t, xy in rec.window(0.6, 1.8)}
    assert sorted(cut) == [1, 2]                     # 3 comes after the window
    t, xy = cut[1]
    assert np.allclose(t, [0.0, 0.2, 0.6, 1.0, 1.2]) and np.allclose(xy[:, 0], [0.6, 0.8, 1.2, 1.6, 1.8])
    t, xy = cut[2]                                   # no sample inside: both ends interpolated
    assert np.allclose(t, [0.0, 1.2]) and np.allclose(xy, [[0.2, 0.4], [1.4, 2.8]])


# ----------------------------------------------------------------------------- the plaza

def test_plaza_holds_the_recording_clear_of_its_furniture():
    grid = gen.load_map("plaza")
    rec = crowds.read_recording(ZARA)
    dx, dy = crowds.crowd_info("C1")["offset"]
    assert (dx, dy) == make_maps.PLAZA_OFFSET
    xy = np.concatenate([tr.xy for tr in rec.tracks.values()]) + [dx, dy]
    ix, iy = grid.cells(xy)
    assert grid.free[iy, ix].all()
    assert grid.clearance[iy, ix].min() >= 1.3       # benches, planters and walls stand in the margin
    x0, y0, x1, y1 = xy[:, 0].min(), xy[:, 1].min(), xy[:, 0].max(), xy[:, 1].max()
    assert min(x0, y0, grid.width_m - x1, grid.height_m - y1) > 1.8


# ----------------------------------------------------------------------------- the suites

@pytest.fixture(scope="module")
def val():
    return gen.generate_suite("C1", "val")


@pytest.fixture(scope="module")
def test_split():
    return gen.generate_suite("C1", "test")


def test_suites_are_registered():
    assert gen.suite_seeds("C1", "val") == list(range(200000, 200025))
    assert gen.suite_seeds("C1", "test") == list(range(100000, 100025))
    assert gen.suite_seeds("C2", "val") == gen.suite_seeds("C1", "val") and gen.suite_seeds("C1", "train") == []
    info = crowds.crowd_info("C2")
    assert info["mode"] == "react" and info["draw_as"] == "C1" and info["map"] == "plaza"
    assert crowds.crowd_info("C1")["mode"] == "replay" and info["time_limit"] == 60.0
    # none of them is in Table I, and `all` does not include them
    assert not set(gen.suites()) & {"C1", "C2"}


def test_generation_is_deterministic_and_c2_is_c1_reacting(val):
    again = gen.generate_suite("C1", "val", limit=5)
    crowd_suite._draw.cache_clear()
    fresh = gen.generate_suite("C1", "val", limit=5)
    for a, b, c in zip(val, again, fresh):
        assert gen.scenario_yaml(a) == gen.scenario_yaml(b) == gen.scenario_yaml(c)
    for c1, c2 in zip(val[:5], gen.generate_suite("C2", "val", limit=5)):
        assert c2["recorded_mode"] == "react" and c1["recorded_mode"] == "replay"
        assert c2["name"] == c1["name"].replace("C1", "C2") and c2["suite"] == "C2"
        assert {k: v for k, v in c2.items() if k not in ("name", "suite", "recorded_mode")} == \
            {k: v for k, v in c1.items() if k not in ("name", "suite", "recorded_mode")}
    assert len({tuple(s["start"]) for s in val}) == len(val)


def test_windows_lie_in_their_split_periods_and_never_overlap(val, test_split):
    info = crowds.crowd_info("C1")
    spans = {}
    for split, scns in (("val", val), ("test", test_split)):
        lo, hi = info["periods"][split]
        spans[split] = [crowds.window("C1", s["seed"]) for s in scns]
        for t0, t1 in spans[split]:
            assert lo <= t0 and t1 <= hi and t1 - t0 == pytest.approx(60.0)
            assert abs(t0 / 0.4 - round(t0 / 0.4)) < 1e-6      # starts on an annotated frame
    assert max(t1 for _, t1 in spans["val"]) < min(t0 for t0, _ in spans["test"])
    assert len(set(spans["val"])) > 15                          # the seeds pick many moments


def test_people_are_the_recording_of_the_window(val, test_split):
    rec = crowds.read_recording(ZARA)
    dx, dy = crowds.crowd_info("C1")["offset"]
    for scn in val[:3] + test_split[:3]:
        t0, t1 = crowds.window("C1", scn["seed"])
        expected = rec.window(t0, t1)
        assert len(scn["people"]) == len(expected) > 5
        for person, (_pid, t, xy) in zip(scn["people"], expected):
            a = np.asarray(person["trajectory"])
            assert list(person) == ["trajectory"] and len(a) >= 2
            assert np.all(np.diff(a[:, 0]) > 0) and a[0, 0] >= 0.0 and a[-1, 0] <= scn["time_limit"]
            assert np.allclose(a[:, 0], t, atol=1e-6)
            assert np.allclose(a[:, 1:], xy + [dx, dy], atol=0.0006)


def test_start_and_goal_cross_the_crowd_clear_of_people(val, test_split):
    grid = gen.load_map("plaza")
    there = 0
    for scn in val + test_split:
        start, goal = scn["start"][:2], scn["goal"]
        assert scn["time_limit"] == 60.0 and scn["map"] == "plaza" and scn["obstacles"] == []
        south = [p for p in (start, goal) if C.SOUTH_BAND[0] <= p[1] <= C.SOUTH_BAND[1]]
        north = [p for p in (start, goal) if C.NORTH_BAND[0] <= p[1] <= C.NORTH_BAND[1]]
        assert len(south) == len(north) == 1, scn["name"]      # opposite sides of the pavement
        assert math.dist(start, goal) >= C.MIN_START_GOAL
        assert min(grid.clearance_at([start, goal])) >= 0.7
        at_t0 = crowds.positions_at(scn["people"], [0.0])[0.0]
        there += len(at_t0)
        if len(at_t0):
            assert np.hypot(*(at_t0 - start).T).min() >= C.START_CLEAR, scn["name"]
            assert np.hypot(*(at_t0 - goal).T).min() >= C.GOAL_CLEAR, scn["name"]
        assert crowds.nearest_person(scn["people"], start, 0.0, C.START_EARLY) >= C.START_CLEAR_EARLY
        # the straight line from start to goal crosses people's paths
        ys = np.concatenate([np.asarray(p["trajectory"])[:, 2] for p in scn["people"]])
        assert min(start[1], goal[1]) < np.percentile(ys, 10) and np.percentile(ys, 90) < max(start[1], goal[1])
    assert there > 3 * len(val + test_split)                    # about 5 people at t = 0 on average
    sides = [s["start"][1] < 8.0 for s in val + test_split]
    assert 0 < sum(sides) < len(sides)                          # the robot starts on both sides


def test_files_pass_both_checkers_and_render(tmp_path):
    r = subprocess.run(PY + ["-m", "dln.worlds.cli", "generate", "--suite", "C2", "--split", "val", "--limit", "3",
                             "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("C2 val: wrote 3 scenarios (seeds 200000-200002, map plaza, react people, windows in ")
    paths = sorted(str(p) for p in tmp_path.glob("*.yaml"))
    assert [os.path.basename(p) for p in paths] == ["C2_val_00000.yaml", "C2_val_00001.yaml", "C2_val_00002.yaml"]
    for p in paths:
        scn = gen.load_scenario(p)
        assert scn["recorded_mode"] == "react" and all("trajectory" in q for q in scn["people"])
    check = os.path.join(BIN, "scenario_check")
    if os.path.exists(check):
        c = subprocess.run([check, "--map-dir", gen.MAPS_DIR] + paths, capture_output=True, text=True, timeout=60)
        assert c.returncode == 0 and c.stdout.count("OK ") == 3, c.stderr
    png = tmp_path / "c.png"
    r = subprocess.run(PY + ["-m", "dln.worlds.cli", "render", paths[0], "--out", str(png)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and png.stat().st_size > 20000, r.stderr
    r = subprocess.run(PY + ["-m", "dln.worlds.cli", "list"], capture_output=True, text=True, timeout=120)
    assert "crowd suite C1 (not in Table I, recorded pedestrians): map plaza, crowds_zara01.txt, people replay" \
        in r.stdout and "crowd suite C2" in r.stdout


def test_validation_rejects_bad_trajectories(val):
    base = dict(val[0])

    def with_person(person, **extra):
        return dict(base, people=[person], **extra)

    cases = [
        ({"trajectory": [[0.0, 5, 5], [0.4, 5, 6], [0.4, 5, 7]]}, "people[0].trajectory[2][0]", "not after"),
        ({"trajectory": [[0.0, 5, 5], [0.4, float("nan"), 6]]}, "people[0].trajectory[1][1]", "finite"),
        ({"trajectory": [[-1.0, 5, 5], [0.4, 5, 6]]}, "people[0].trajectory[0][0]", ">= 0"),
        ({"trajectory": [[0.0, 5, 5]]}, "people[0].trajectory", "at least 2"),
        ({"trajectory": [[0.0, 5, 5], [0.4, 5]]}, "people[0].trajectory[1]", "[t, x, y]"),
        ({"trajectory": [[0.0, 5, 5], [0.4, 5, 6]], "speed": 1.0}, "people[0].speed", "recorded person"),
    ]
    for person, field, needle in cases:
        with pytest.raises(gen.ScenarioError) as e:
            gen.validate_scenario(with_person(person), where="f.yaml")
        assert str(e.value).startswith("f.yaml: %s: " % field) and needle in str(e.value), str(e.value)
        assert "\n" not in str(e.value)
    with pytest.raises(gen.ScenarioError, match="recorded_mode: must be replay or react"):
        gen.validate_scenario(dict(base, recorded_mode="walk"), where="f.yaml")


def test_crowd_suite_entries_are_checked(monkeypatch):
    data = yaml.safe_load(open(gen.SUITES_FILE))
    entry = data["crowd_suites"]["C1"]

    def info_with(**change):
        d = dict(data, crowd_suites={"C1": dict(entry, **change), "C2": {"base": "C1", "mode": "react"}})
        monkeypatch.setattr(crowd_suite, "_suites_file", lambda: d)
        with pytest.raises(gen.ScenarioError) as e:
            crowds.crowd_info("C1")
        return str(e.value)

    assert "crowd_suites.C1.periods: the val period 0-180 s overlaps the test period 150-360.4 s" in \
        info_with(periods={"val": [0.0, 180.0], "test": [150.0, 360.4]})
    assert "crowd_suites.C1.mode: must be one of replay, react" in info_with(mode="walk")
    assert "crowd_suites.C1.periods.val: must be [t0, t1] s with t1 - t0 >= time_limit" in \
        info_with(periods={"val": [0.0, 30.0], "test": [180.4, 360.4]})
    monkeypatch.undo()
    with pytest.raises(gen.ScenarioError, match="C1 seed 5: not a seed of any split"):
        gen.generate("C1", 5)


# ----------------------------------------------------------------------------- real episodes

needs_stack = pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "sim_node")), reason="the stack is not built")


def episode_people(bag):
    """[(t, {id: (x, y)})] of every sim/state of an episode bag."""
    import rosbag
    out = []
    with rosbag.Bag(bag) as b:
        for _, msg, _ in b.read_messages(topics=["/sim/state"]):
            out.append((msg.tick * 0.1, {p.id: (p.pose.position.x, p.pose.position.y) for p in msg.persons}))
    return out


def present(person, t):
    a = np.asarray(person["trajectory"])
    return a[0, 0] - 1e-6 <= t <= a[-1, 0] + 1e-6, a


def run_episodes(tmp_path, suite, *extra):
    out = tmp_path / suite
    r = subprocess.run(PY + ["-m", "dln.evaluation.evaluate", "--suites", suite, "--split", "val", "--limit", "1",
                             "--methods", "navstack", "--workers", "1", "--out", str(out), *extra],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert len(rows) == 1 and rows[0]["error"] == "" and rows[0]["outcome"] in ("reached", "timeout", "tipped")
    scn = gen.load_scenario(str(out / "scenarios" / (rows[0]["name"] + ".yaml")))
    return r, rows[0], scn, episode_people(rows[0]["bag"])


@needs_stack
def test_a_replay_episode_walks_the_recording_and_repeats_bit_for_bit(tmp_path):
    r, row, scn, states = run_episodes(tmp_path, "C1", "--rerun", "1")
    assert "evaluate: determinism: 1 of 1 reruns identical" in r.stdout
    det = list(csv.DictReader(open(tmp_path / "C1" / "rerun" / "determinism.csv")))
    assert det[0]["trace_sha"] == det[0]["rerun_trace_sha"] == row["trace_sha"] != ""
    assert len(states) > 50
    counts = set()
    for t, people in states:
        for i, person in enumerate(scn["people"]):
            there, a = present(person, t)
            boundary = min(abs(t - a[0, 0]), abs(t - a[-1, 0])) < 1e-6
            if boundary:
                continue
            assert (i in people) == there, (t, i)           # appears at its first sample, leaves after its last
            if there:                                       # and walks its recording exactly
                x, y = np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])
                assert math.hypot(people[i][0] - x, people[i][1] - y) < 1e-6, (t, i)
        counts.add(len(people))
    assert len(counts) > 2                                  # people came and went


@needs_stack
def test_a_react_episode_keeps_the_recordings_comings_and_goings(tmp_path):
    _r, row, scn, states = run_episodes(tmp_path, "C2")
    assert scn["recorded_mode"] == "react" and row["suite"] == "C2"
    off = []
    for t, people in states:
        for i, person in enumerate(scn["people"]):
            there, a = present(person, t)
            if min(abs(t - a[0, 0]), abs(t - a[-1, 0])) < 1e-6:
                continue
            assert (i in people) == there, (t, i)
            if there:
                x, y = np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])
                off.append(math.hypot(people[i][0] - x, people[i][1] - y))
    off = np.asarray(off)
    assert off.max() > 1e-3                 # the social force moves them, not the recording
    assert np.median(off) < 0.5             # ... towards their recorded position of the moment
