"""dln.learning.people_tracking on real pedestrians: the UCY Zara-01 annotations (148 people,
0.4 s steps) fed as anonymous, shuffled detections, as a PoseArray detector gives them."""
import os

import numpy as np
import pytest

from dln import REPO
from dln.learning import people_tracking as T

ZARA = os.path.join(REPO, "test", "data", "crowds_zara01.txt")


def test_real_crowd_keeps_identities_and_speeds():
    d = np.loadtxt(ZARA)
    frames = np.unique(d[:, 0])
    tracker = T.NearestNeighbourTracker()
    rng = np.random.default_rng(0)
    last, kept, switched, speeds, true_speeds = {}, 0, 0, [], []
    prev_pos = {}
    for f in frames:
        rows = d[d[:, 0] == f][rng.permutation(int((d[:, 0] == f).sum()))]
        stamp = (f - frames[0]) / 10 * 0.4
        tracks = tracker.update(stamp, [(r[2], r[3]) for r in rows])
        assert len(tracks) == len(rows) and len({t.id for t in tracks}) == len(rows)
        for r in rows:
            t = min(tracks, key=lambda t: (t.x - r[2]) ** 2 + (t.y - r[3]) ** 2)
            assert (t.x, t.y) == (r[2], r[3])
            pid = int(r[1])
            if pid in last:
                kept += last[pid] == t.id
                switched += last[pid] != t.id
                speeds.append(np.hypot(t.vx, t.vy))
                true_speeds.append(np.hypot(r[2] - prev_pos[pid][0], r[3] - prev_pos[pid][1]) / 0.4)
            last[pid], prev_pos[pid] = t.id, (r[2], r[3])
    assert kept / (kept + switched) >= 0.99          # measured 0.997 (14 switches in 5,005 steps)
    assert np.median(speeds) == pytest.approx(np.median(true_speeds), abs=0.1)


def test_crossing_people_and_forgetting():
    tr = T.NearestNeighbourTracker(T.TrackerConfig(gate=0.8, forget=1.0))
    ids = None
    for k in range(20):  # two people crossing at 1 m/s, 0.1 s steps, 0.6 m apart at the crossing
        t = 0.1 * k
        out = tr.update(t, [(-1.0 + t, 0.3), (1.0 - t, -0.3)][::(1 if k % 2 else -1)])
        by_x = sorted(out, key=lambda p: p.y)
        if ids is None:
            ids = [p.id for p in by_x]
        assert [p.id for p in by_x] == ids
    assert by_x[1].vx == pytest.approx(1.0, abs=0.05) and by_x[0].vx == pytest.approx(-1.0, abs=0.05)
    assert tr.update(3.5, [(0.0, 0.0)])[0].id == 3  # the old tracks were forgotten: a new id
