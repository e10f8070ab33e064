"""Closed-loop imitation: who drives (dln/learning/dagger.py), the loop's state and table
(dln/learning/dagger_loop.py), and a real DAgger episode (scripts/collect --method dagger:
the shipped proposed policy drives, navstack_node's expert answers beside it,
dagger_mux_node executes one of them) whose bag is checked tick by tick."""
import csv
import math
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dln.learning import dagger as G
from dln.learning import dagger_loop as L

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "build", "bin")

MOVING, STOPPED = (0.4, 0.0), (0.0, 0.0)


def drive(takeover, ticks, learner=MOVING, expert=MOVING, t0=0.0):
    return [takeover.decide(t0 + 0.1 * k, learner(k) if callable(learner) else learner, expert)
            for k in range(ticks)]


def test_beta_one_is_the_expert_and_beta_zero_the_learner_while_it_moves():
    assert {d for d, _ in drive(G.Takeover(G.TakeoverConfig(beta=1.0)), 500)} == {G.EXPERT}
    assert {d for d, _ in drive(G.Takeover(G.TakeoverConfig(beta=0.0)), 500)} == {G.LEARNER}


def test_a_stalled_learner_hands_over_for_one_segment():
    t = G.Takeover(G.TakeoverConfig(beta=0.0, stall_time=2.0, segment=10.0))
    out = drive(t, 400, learner=STOPPED)
    drivers = [d for d, _ in out]
    # slow from tick 0: at 2.0 s (tick 20) the expert takes over for 10 s (ticks 20..119)
    assert drivers[:20] == [G.LEARNER] * 20
    assert drivers[20:120] == [G.EXPERT] * 100 and out[20][1] == "stalled"
    # then the learner again, still stopped: 2 s later the next takeover
    assert drivers[120:140] == [G.LEARNER] * 20 and drivers[140] == G.EXPERT


def test_no_stall_when_the_expert_would_wait_too():
    t = G.Takeover(G.TakeoverConfig(beta=0.0))
    assert {d for d, _ in drive(t, 300, learner=STOPPED, expert=STOPPED)} == {G.LEARNER}


def test_a_learner_pushing_without_moving_hands_over():
    # commands 0.4 m/s, the robot measures 0 (against an obstacle): pinned after 2 s, even
    # though the expert would also drive forward and the stall rule sees no slow command
    t = G.Takeover(G.TakeoverConfig(beta=0.0, stall_time=2.0, segment=10.0))
    out = [t.decide(0.1 * k, MOVING, MOVING, speed=0.0) for k in range(150)]
    assert [d for d, _ in out[:20]] == [G.LEARNER] * 20
    assert out[20] == (G.EXPERT, "pinned") and {d for d, _ in out[20:120]} == {G.EXPERT}


def test_no_pinned_takeover_while_the_robot_moves_or_its_speed_is_unknown():
    t = G.Takeover(G.TakeoverConfig(beta=0.0, stall_time=2.0))
    # accelerating from rest: slow for 1 s, then moving; and pushing with no odometry yet
    speeds = [0.0] * 10 + [0.3] * 290
    assert {t.decide(0.1 * k, MOVING, MOVING, speed=v)[0] for k, v in enumerate(speeds)} == {G.LEARNER}
    assert {d for d, _ in drive(G.Takeover(G.TakeoverConfig(beta=0.0)), 300)} == {G.LEARNER}
    # a learner that turns on the spot (v 0) is not pinned
    t = G.Takeover(G.TakeoverConfig(beta=0.0))
    assert {t.decide(0.1 * k, (0.0, 0.8), STOPPED, speed=0.0)[0] for k in range(300)} == {G.LEARNER}


def test_mixing_gives_beta_on_average_in_whole_segments():
    t = G.Takeover(G.TakeoverConfig(beta=0.3, segment=10.0))
    t.reset((3.0, 4.0))
    drivers = np.array([d for d, _ in drive(t, 60000)])
    assert abs(drivers.mean() - 0.3) < 0.05
    assert t.expert_fraction() == pytest.approx(drivers.mean())
    # every expert stretch is a whole segment (100 ticks), except one cut by the run's end
    edges = np.flatnonzero(np.diff(np.r_[0, drivers, 0]))
    lengths = edges[1::2] - edges[::2]
    assert (lengths[:-1] % 100 == 0).all() and len(lengths) > 20


def test_draws_repeat_per_goal_and_seed():
    def run(seed, goal):
        t = G.Takeover(G.TakeoverConfig(beta=0.5, seed=seed))
        t.reset(goal)
        return [d for d, _ in drive(t, 2000)]
    assert run(1, (2.0, 3.0)) == run(1, (2.0, 3.0))
    assert run(1, (2.0, 3.0)) != run(2, (2.0, 3.0))
    assert run(1, (2.0, 3.0)) != run(1, (2.0, 3.5))


@pytest.mark.parametrize("field, value", [("beta", 1.5), ("beta", float("nan")), ("segment", 0.0),
                                          ("stall_time", -1.0)])
def test_bad_config_is_one_line(field, value):
    with pytest.raises(G.DaggerConfigError, match=field):
        G.TakeoverConfig(**{field: value})


# -- the loop's bookkeeping ----------------------------------------------------------------

def fake_iteration(loop, i, rg, c, ps, samples):
    import h5py
    d = loop.it_dir(i)
    os.makedirs(os.path.join(d, "val"), exist_ok=True)
    with h5py.File(loop.dataset(i), "w") as h5:
        h5.attrs["num_samples"] = samples
        h5.attrs["num_episodes"] = 10
        h5.create_dataset("episodes/expert_fraction", data=np.full(10, 0.25))
    with open(os.path.join(d, "val", "episodes.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["method", "suite", "outcome", "reached", "c_events", "ps_events"])
        w.writeheader()
        for m in L.LEARNERS:
            for k in range(10):
                w.writerow({"method": m, "suite": "E4", "outcome": "reached" if k < rg[m] else "timeout",
                            "reached": str(k < rg[m]), "c_events": c if k == 0 else 0, "ps_events": ps})
    for phase in L.PHASES:
        loop.mark(i, phase, 60.0 * (i + 1))


def test_table_rows_and_the_validation_choice(tmp_path):
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--iterations", "2"]))
    fake_iteration(loop, 0, {"proposed": 6, "gc": 4, "tc": 5}, 3, 1, 1000)
    fake_iteration(loop, 1, {"proposed": 8, "gc": 5, "tc": 6}, 2, 1, 300)
    fake_iteration(loop, 2, {"proposed": 8, "gc": 6, "tc": 6}, 1, 2, 280)
    rows = loop.write_table()
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    assert rows[1]["beta"] == 0.5 and rows[2]["beta"] == 0.25 and rows[0]["beta"] == 1.0
    assert rows[2]["total_samples"] == 1580 and rows[2]["new_samples"] == 280
    assert rows[1]["proposed_rg_pct"] == 80.0 and rows[1]["gc_rg_pct"] == 50.0
    assert rows[1]["collect_min"] == 2.0
    table = open(tmp_path / "dagger.md").read()
    assert "| 1 | 0.5 | 10 | 300 | 1,300 | 25 % |" in table
    # iterations 1 and 2 tie on RG; 2 has fewer collisions (C = 1 against 2)
    assert loop.best() == 2
    with open(tmp_path / "dagger.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 3


def test_a_run_with_other_settings_is_refused(tmp_path):
    L.Loop(L.parse_args(["--out", str(tmp_path)]))._save_state()
    with pytest.raises(L.DaggerError, match="settings differ.*beta"):
        L.Loop(L.parse_args(["--out", str(tmp_path), "--beta", "0.3"]))


def test_resume_skips_finished_phases(tmp_path, monkeypatch):
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--iterations", "0"]))
    loop.mark(0, "collect", 5.0)
    calls = []
    monkeypatch.setattr(L.Loop, "build", lambda self, i: calls.append(("dataset", i)))
    monkeypatch.setattr(L.Loop, "train", lambda self, i: (_ for _ in ()).throw(L.DaggerError("train failed")))
    with pytest.raises(L.DaggerError, match="train failed"):
        loop.run()
    assert calls == [("dataset", 0)]
    state = json.load(open(tmp_path / "state.json"))
    assert set(state["done"]) == {"0:collect", "0:dataset"}


# -- a real DAgger episode -----------------------------------------------------------------

@pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "navstack_node")), reason="stack not built")
def test_dagger_episode_labels_every_tick(tmp_path):
    result = subprocess.run([sys.executable, "-P", "-m", "dln.ros.collect", "--method", "dagger", "--policy",
                             "proposed", "--beta", "0.5", "--dagger-param", "segment=5", "--suites", "E4", "--limit",
                             "1", "--workers", "1", "--out", str(tmp_path)], capture_output=True, text=True,
                            timeout=400, env=dict(os.environ, DLN_RUN_TAG=str(tmp_path)))
    assert result.returncode == 0, result.stderr[-3000:]
    with open(tmp_path / "index.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["method"] == "dagger-proposed" and row["outcome"] in ("reached", "timeout"), row
    import rosbag
    with rosbag.Bag(row["bag"]) as bag:
        labels = [m for _, m, _ in bag.read_messages(["/dagger/label"])]
        cmds = [m for _, m, _ in bag.read_messages(["/cmd_vel"])]
        states = [m for _, m, _ in bag.read_messages(["/sim/state"])]
        odom_v = {round(m.header.stamp.to_sec(), 3): m.twist.twist.linear.x
                  for _, m, _ in bag.read_messages(["/odom"])}
    ticks = int(row["ticks"])
    # one label per tick answered, each stamped with its tick, in order
    stamps = [m.header.stamp.to_sec() for m in labels]
    assert len(labels) >= ticks and stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    state_stamps = {round(s.header.stamp.to_sec(), 3) for s in states}
    assert all(round(t, 3) in state_stamps for t in stamps)
    # the executed command is the driver's answer, tick by tick (cmd_vel and labels in order)
    for label, cmd in zip(labels, cmds):
        v, w = (label.expert_v, label.expert_w) if label.driver == label.EXPERT else (label.learner_v, label.learner_w)
        assert (cmd.linear.x, cmd.angular.z) == (v, w)
    # the pinned rule sees the robot's measured speed: each label's robot_v is an odometry
    # reading of the episode, the robot moved, and only the ticks before the first odom lack it
    speeds = [m.robot_v for m in labels if math.isfinite(m.robot_v)]
    assert len(speeds) >= len(labels) - 2 and max(speeds) > 0.2
    odom_values = set(odom_v.values())
    assert all(v in odom_values for v in speeds)
    drivers = [m.driver for m in labels]
    assert G.EXPERT in drivers and G.LEARNER in drivers   # beta 0.5 over a whole episode
    assert any(m.reason == "mixing" for m in labels)
    # the two controllers disagree somewhere: the expert's answers are its own
    assert any(abs(m.learner_v - m.expert_v) > 1e-3 or abs(m.learner_w - m.expert_w) > 1e-3 for m in labels)


def test_the_phases_run_on_the_engine_given(tmp_path, monkeypatch):
    """The engine options (docs/cluster.md) go to every collect and validate phase."""
    engine = ["--workers", "3", "--engine", "dask", "--bags", "return", "--scheduler-file", str(tmp_path / "s.json")]
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--val-suites", "E1", "--per-iteration", "3", *engine]))
    calls = []
    monkeypatch.setattr(L.Loop, "run_tool", lambda self, argv, what: calls.append(argv))
    loop.collect(0)
    loop.collect(1)
    loop.validate(1)
    assert len(calls) == 5 and all(" ".join(engine) in " ".join(argv) for argv in calls)
    with pytest.raises(SystemExit):
        L.parse_args(["--engine", "pool", "--bags", "return"])


def test_phase_commands_use_validation_scenarios_and_fresh_training_ranges(tmp_path, monkeypatch):
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--val-suites", "E1", "--per-iteration", "30"]))
    calls = []
    monkeypatch.setattr(L.Loop, "run_tool", lambda self, argv, what: calls.append(argv))
    loop.collect(2)
    # each learner drives its own third of fresh E4 training scenarios, beta 0.5 * 0.5
    assert [a[a.index("--policy") + 1] for a in calls] == ["proposed", "gc", "tc"]
    assert [a[a.index("--offset") + 1] for a in calls] == ["30", "40", "50"]
    assert {a[a.index("--beta") + 1] for a in calls} == {"0.2500"}
    assert all(a[a.index("--models") + 1] == loop.models(1) and a[a.index("--suites") + 1] == "E4" for a in calls)
    # another suite list applies from the next iteration on; an iteration keeps its own
    calls.clear()
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--val-suites", "E1", "--per-iteration", "30",
                                "--collect-suites", "E4,R4"]))
    loop.collect(2)
    assert [a[a.index("--suites") + 1] for a in calls] == ["E4"] * 3
    calls.clear()
    loop.collect(3)
    assert [(a[a.index("--policy") + 1], a[a.index("--suites") + 1], a[a.index("--offset") + 1],
             a[a.index("--limit") + 1]) for a in calls] == [
        ("proposed", "E4", "60", "5"), ("proposed", "R4", "60", "5"), ("gc", "E4", "70", "5"),
        ("gc", "R4", "70", "5"), ("tc", "E4", "80", "5"), ("tc", "R4", "80", "5")]
    for bad in ("E9", "V7"):
        with pytest.raises(SystemExit):
            L.parse_args(["--collect-suites", f"E4,{bad}"])
    calls.clear()
    loop.validate(1)
    (argv,) = calls
    assert argv[argv.index("--split") + 1] == "val" and argv[argv.index("--suites") + 1] == "E1"
    assert argv[argv.index("--models") + 1] == loop.models(1)
    # the validation scenarios are generated once and copied where scripts/evaluate looks
    cached = sorted(os.listdir(tmp_path / "val_scenarios"))
    assert cached == [f"E1_val_{k:05d}.yaml" for k in range(20)]
    assert sorted(os.listdir(os.path.join(loop.it_dir(1), "val", "scenarios"))) == cached


def test_train_commands_aggregate_and_fine_tune_at_the_lower_rate(tmp_path, monkeypatch):
    loop = L.Loop(L.parse_args(["--out", str(tmp_path), "--finetune-lr", "2e-4"]))
    calls = []
    monkeypatch.setattr(L.Loop, "run_tool", lambda self, argv, what: calls.append(argv))
    with pytest.raises(L.DaggerError, match="missing dataset of iteration 0"):
        loop.train(1)
    for k in (0, 1):
        os.makedirs(loop.it_dir(k), exist_ok=True)
        open(loop.dataset(k), "w").close()
    loop.train(0)
    loop.train(1)
    first, second = calls
    # iteration 0 from scratch at scripts/train's own rate; iteration 1 on both datasets, from 0's weights
    assert "--init" not in first and "--lr" not in first
    assert second[second.index("--dataset") + 1] == f"{loop.dataset(0)},{loop.dataset(1)}"
    assert second[second.index("--init") + 1] == os.path.join(loop.it_dir(0), "train")
    assert float(second[second.index("--lr") + 1]) == 2e-4
    with pytest.raises(SystemExit):
        L.parse_args(["--finetune-lr", "0"])


def test_ship_copies_the_chosen_iteration_and_names_it_in_the_cards(tmp_path):
    loop = L.Loop(L.parse_args(["--out", str(tmp_path / "run"), "--iterations", "2"]))
    for i, rg in enumerate((5, 8, 7)):
        fake_iteration(loop, i, {"proposed": rg, "gc": 4, "tc": 5}, 1, 1, 100)
        for m in L.LEARNERS:
            os.makedirs(os.path.join(loop.models(i), m))
            with open(os.path.join(loop.models(i), m, "card.json"), "w") as f:
                json.dump({"method": m, "weights_of": i}, f)
    dest = tmp_path / "models"
    os.makedirs(dest / "gc")
    (dest / "gc" / "old.pt").write_text("the previous policy")
    loop.ship(str(dest), restock=False)   # fake cards; restock is tested on real policies
    for m in L.LEARNERS:
        card = json.load(open(dest / m / "card.json"))
        assert card["weights_of"] == 1 and card["dagger"]["iteration"] == 1
        assert [k["iteration"] for k in card["dagger"]["iterations"]] == [0, 1]
        assert card["dagger"]["iterations"][1]["beta"] == 0.5
    assert card["dagger"]["validation"]["proposed"]["rg_pct"] == 80.0
    assert not (dest / "gc" / "old.pt").exists() and not (dest / "gc.partial").exists()
    # the exported cards themselves are left as they were
    assert "dagger" not in json.load(open(os.path.join(loop.models(1), "tc", "card.json")))
