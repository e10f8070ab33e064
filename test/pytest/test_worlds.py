"""Tests of the simulated worlds: maps, suites (paper Table I, the val splits and the
validation suites V6 and V7), the scenario generator, the renderer and the scripts/scenarios
command line.

    source scripts/env && /usr/bin/python3 -m pytest test/pytest/test_worlds.py

Set DLN_FULL_WORLD_TESTS=1 to compare all 1364 E4 train scenarios with the E4 test ones
(about a minute more); by default the first 200 train scenarios are compared.
"""
import math
import os
import subprocess

import cv2
import numpy as np
import pytest
import yaml

from dln import REPO
from dln.worlds import generator as gen
from dln.worlds import make_maps

MAPS = {  # name: (width cells, height cells, inside width m, inside height m)
    "foyer": (512, 412, 25.0, 20.0),
    "lab": (408, 308, 20.0, 15.0),
    "office": (488, 328, 24.0, 16.0),
    "plaza": (400, 348, 19.6, 17.0),
}
TABLE_I = {  # suite: (map, G, SP, MP, train, test)
    "E1": ("foyer", 8, 0, 0, 42, 0),
    "E2": ("foyer", 12, 0, 0, 17, 0),
    "E3": ("foyer", 6, 3, 2, 23, 0),
    "E4": ("foyer", 3, 2, 3, 1364, 100),
    "E5": ("foyer", 1, 1, 1, 0, 100),
    "E6": ("foyer", 8, 3, 3, 0, 50),
    "E7": ("lab", 8, 3, 3, 0, 50),
}
VAL = {"E1": 20, "E2": 20, "E3": 20, "E4": 20, "E5": 0, "E6": 0, "E7": 0}   # val split of Table I's suites
VALIDATION = {  # validation-only suites: (map, G, SP, MP, train, test, val)
    "V6": ("foyer", 8, 3, 3, 0, 0, 50),
    "V7": ("office", 8, 3, 3, 0, 0, 50),
}
COUNTS = {**{k: v[:4] for k, v in TABLE_I.items()}, **{k: v[:4] for k, v in VALIDATION.items()}}
ALL_SUITES = list(TABLE_I) + ["R4"] + list(VALIDATION)
# points that must be reachable by the robot: the middle of every room and area
PROBES = {
    "foyer": [(12.8, 10.0), (2.0, 12.0), (1.5, 8.5), (2.5, 15.6), (12.8, 1.2), (24.5, 14.0),
              (13.0, 19.3), (23.5, 18.5), (23.0, 1.0), (8.0, 18.0)],
    "lab": [(10.0, 7.6), (1.8, 3.0), (5.2, 4.0), (7.3, 3.0), (10.0, 0.9), (10.0, 3.1),
            (12.3, 5.3), (16.0, 7.0), (16.4, 3.7), (19.5, 2.0), (0.9, 9.9), (3.0, 14.2),
            (5.1, 11.8), (10.0, 9.6), (10.1, 13.0), (10.0, 14.4), (15.0, 9.6),
            (18.0, 10.4), (16.2, 13.2)],
    "office": [(4.3, 8.0), (1.6, 11.5), (3.0, 15.0), (1.6, 0.8), (6.1, 8.2), (12.2, 5.3),
               (12.2, 8.2), (12.2, 11.1), (18.3, 6.0), (9.4, 9.6), (7.0, 3.3), (12.6, 3.2),
               (16.0, 3.6), (16.2, 1.5), (8.1, 12.9), (8.1, 15.5), (13.0, 13.5), (18.2, 13.5),
               (16.35, 15.0), (20.1, 13.7), (21.8, 15.4), (21.0, 8.1), (21.0, 2.0),
               (23.0, 9.5), (22.8, 1.6)],
    "plaza": [(10.0, 8.7), (3.0, 2.0), (17.0, 2.0), (3.0, 15.0), (17.0, 15.0), (10.0, 1.0), (10.0, 16.5),
              (1.5, 5.0), (18.5, 12.0)],
}
SAMPLE = 10   # scenarios per (suite, split) checked in detail


def _split_names():
    names = [(s, sp) for s, v in TABLE_I.items()
             for sp, n in (("train", v[4]), ("test", v[5]), ("val", VAL[s])) if n > 0]
    return names + [(s, "val") for s in VALIDATION]


@pytest.fixture(scope="session")
def samples():
    return {(s, sp): gen.generate_suite(s, sp, limit=SAMPLE) for s, sp in _split_names()}


# ----------------------------------------------------------------------------- maps

@pytest.mark.parametrize("name", sorted(MAPS))
def test_map_files_load(name):
    with open(os.path.join(gen.MAPS_DIR, name + ".yaml")) as f:
        meta = yaml.safe_load(f)
    assert meta["image"] == name + ".pgm"
    assert meta["resolution"] == 0.05
    assert meta["origin"] == [0.0, 0.0, 0.0]
    assert meta["negate"] == 0
    assert meta["occupied_thresh"] == 0.65
    assert meta["free_thresh"] == 0.196
    assert meta.get("mode", "trinary") == "trinary"
    img = cv2.imread(os.path.join(gen.MAPS_DIR, meta["image"]), cv2.IMREAD_UNCHANGED)
    w, h, _, _ = MAPS[name]
    assert img.shape == (h, w) and img.dtype == np.uint8
    assert set(np.unique(img).tolist()) == {0, 254}
    grid = gen.load_map(name)
    assert (grid.w, grid.h) == (w, h)
    assert abs(grid.width_m - w * 0.05) < 1e-9 and abs(grid.height_m - h * 0.05) < 1e-9


@pytest.mark.parametrize("name", sorted(MAPS))
def test_map_inside_size(name):
    """The free inside spans the documented size (walls along the image border)."""
    grid = gen.load_map(name)
    iy, ix = np.nonzero(grid.free)
    _, _, wi, hi = MAPS[name]
    assert abs((ix.max() - ix.min() + 1) * grid.res - wi) < 0.051
    assert abs((iy.max() - iy.min() + 1) * grid.res - hi) < 0.051


@pytest.mark.parametrize("name", sorted(MAPS))
def test_map_borders_closed(name):
    free = gen.load_map(name).free
    assert not free[0, :].any() and not free[-1, :].any()
    assert not free[:, 0].any() and not free[:, -1].any()


def test_make_maps_reproducible(tmp_path):
    subprocess.run(["/usr/bin/python3", "-P", "-m", "dln.worlds.make_maps", "--out", str(tmp_path)],
                   check=True, capture_output=True)
    for name in MAPS:
        for ext in (".yaml", ".pgm"):
            with open(os.path.join(gen.MAPS_DIR, name + ext), "rb") as a, \
                    open(os.path.join(str(tmp_path), name + ext), "rb") as b:
                assert a.read() == b.read(), "committed %s%s is stale: run python3 -m dln.worlds.make_maps" \
                    % (name, ext)


@pytest.mark.parametrize("name", sorted(MAPS))
def test_free_space_admits_robot(name):
    """With walls inflated by 0.5 m, one connected region holds (nearly) all the space the
    robot fits in, and every room/area probe point lies in it: every door and aisle that
    matters admits the robot (circumscribed radius 0.45 m)."""
    grid = gen.load_map(name)
    free = grid.robot_free
    n, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
    counts = np.bincount(labels.ravel())[1:]
    assert counts.max() >= 0.97 * free.sum()
    for x, y in PROBES[name]:
        ix, iy = grid.cell(x, y)
        assert grid.main[iy, ix], "%s: (%.1f, %.1f) not reachable by the robot" % (name, x, y)


def test_office_doors_are_routes():
    """Every door of the office has its stated clear width (1.1 m or more, 1.05 m being the
    narrowest the robot's centre passes with the 0.5 m inflation at 0.05 m cells), and the
    robot's centre can go straight through it, from 0.6 m before the wall to 0.6 m after."""
    grid = gen.load_map("office")
    doors = make_maps.DOORS["office"]
    assert len(doors) == 13
    for name, x0, y0, x1, y1 in doors:
        along_x = x1 - x0 > y1 - y0
        width = (x1 - x0) if along_x else (y1 - y0)
        assert 1.1 - 1e-9 <= width <= 3.0, name
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        # clear width: the free run of cells along the wall's centre line through the door
        t = np.arange(-2.0, 2.0 + 1e-9, grid.res / 2)
        pts = np.stack([cx + t, np.full_like(t, cy)] if along_x else [np.full_like(t, cx), cy + t], axis=1)
        ix, iy = grid.cells(pts)
        free = grid.free[iy, ix]
        mid = len(t) // 2
        lo, hi = mid, mid
        while lo > 0 and free[lo - 1]:
            lo -= 1
        while hi < len(t) - 1 and free[hi + 1]:
            hi += 1
        cells = len(set(zip(ix[lo:hi + 1].tolist(), iy[lo:hi + 1].tolist())))
        assert abs(cells * grid.res - width) < 1e-6, (name, cells * grid.res, width)
        assert width >= 2 * gen.INFLATION + grid.res
        # straight through, perpendicular to the wall, inside the robot's main region
        s = np.arange(-0.6, 0.6 + 1e-9, grid.res / 2)
        pts = np.stack([np.full_like(s, cx), cy + s] if along_x else [cx + s, np.full_like(s, cy)], axis=1)
        ix, iy = grid.cells(pts)
        assert grid.main[iy, ix].all(), "office: door %s does not admit the robot" % name


def test_office_is_neither_lab_nor_foyer():
    office = gen.load_map("office")
    for other in ("lab", "foyer"):
        g = gen.load_map(other)
        h, w = min(g.h, office.h), min(g.w, office.w)
        assert (g.occ[:h, :w] != office.occ[:h, :w]).mean() > 0.1


# ----------------------------------------------------------------------------- suites

def test_suite_counts_match_table_1():
    s = gen.suites()
    assert list(s) == list(TABLE_I)
    for name, (m, g, sp, mp, tr, te) in TABLE_I.items():
        v = s[name]
        assert (v["map"], v["obstacles"], v["static_people"], v["moving_people"],
                v["train"], v["test"]) == (m, g, sp, mp, tr, te), name
        assert len(gen.suite_seeds(name, "train")) == tr
        assert len(gen.suite_seeds(name, "test")) == te
        assert len(gen.suite_seeds(name, "val")) == VAL[name]
    assert sum(v[4] for v in TABLE_I.values()) == 1446


def test_validation_suites():
    """V6: E6's counts on the foyer, V7: E7's on the office map; a val split only; not in Table I."""
    v = gen.validation_suites()
    assert list(v) == list(VALIDATION) and not set(v) & set(gen.suites())
    for name, (m, g, sp, mp, tr, te, va) in VALIDATION.items():
        info = gen.suite_info(name)
        assert (info["map"], info["obstacles"], info["static_people"], info["moving_people"],
                info["train"], info["test"], info["val"]) == (m, g, sp, mp, tr, te, va), name
        assert gen.suite_seeds(name, "val") == list(range(200000, 200000 + va))
        assert gen.suite_seeds(name, "train") == [] and gen.suite_seeds(name, "test") == []
    # V7's map is one that nothing is trained or tested on
    assert gen.suite_info("V7")["map"] not in {t[0] for t in TABLE_I.values()}
    assert gen.scenario_name("V7", "val", 3) == "V7_val_00003"
    with pytest.raises(KeyError, match="unknown split"):
        gen.suite_seeds("E4", "validation")


def test_v6_is_e6_on_validation_seeds_and_deterministic():
    """V6 has E6's counts and map; its val scenarios are the same bytes every time and none is
    an E6 test scenario."""
    v6, e6 = gen.suite_info("V6"), gen.suite_info("E6")
    keys = ("map", "obstacles", "static_people", "moving_people")
    assert [v6[k] for k in keys] == [e6[k] for k in keys] and (v6["train"], v6["test"], v6["val"]) == (0, 0, 50)
    for seed in gen.suite_seeds("V6", "val")[:2]:
        a = gen.scenario_yaml(gen.generate("V6", seed, name="V6_val"))
        gen.generate("E6", 100000)          # unrelated work in between changes nothing
        assert gen.scenario_yaml(gen.generate("V6", seed, name="V6_val")) == a
        scn = yaml.safe_load(a)
        assert len(scn["obstacles"]) == 8
        assert sum(bool(p.get("static")) for p in scn["people"]) == 3
        assert sum(not p.get("static") for p in scn["people"]) == 3
    test_starts = {tuple(s["start"]) for s in gen.generate_suite("E6", "test", limit=5)}
    assert not test_starts & {tuple(s["start"]) for s in gen.generate_suite("V6", "val", limit=5)}


@pytest.mark.parametrize("suite", ALL_SUITES)
def test_split_seeds_disjoint(suite):
    """train, test and val never share a seed, nor a random stream, in any suite."""
    seeds = {sp: gen.suite_seeds(suite, sp) for sp in gen.SPLITS}
    assert sum(map(len, seeds.values())) > 0
    for sp, xs in seeds.items():
        assert all(isinstance(x, int) and x >= 0 for x in xs)
        assert len(set(xs)) == len(xs)
    streams = {sp: {tuple(gen.stable_rng(suite, x).integers(0, 2 ** 62, 2)) for x in xs}
               for sp, xs in seeds.items()}
    for a in gen.SPLITS:
        for b in gen.SPLITS:
            if a < b:
                assert not set(seeds[a]) & set(seeds[b]), (suite, a, b)
                assert not streams[a] & streams[b], (suite, a, b)
    if seeds["val"]:
        assert seeds["val"][0] == 200000


def test_suites_file_rejects_overlapping_seeds():
    import copy
    with open(gen.SUITES_FILE) as f:
        good = yaml.safe_load(f)
    gen._check_suites_file(good)
    data = copy.deepcopy(good)
    data["suites"]["E4"]["val"] = 100              # E4's 100 test seeds start at 100000
    data["seeds"]["val"]["first_seed"] = 100050
    with pytest.raises(gen.ScenarioError, match=r"^worlds/suites/suites\.yaml: suites\.E4\.val: seeds "
                       r"100050-100149 overlap the test seeds 100000-100099$"):
        gen._check_suites_file(data)
    data = copy.deepcopy(good)
    data["validation_suites"]["E4"] = dict(data["validation_suites"]["V7"])
    with pytest.raises(gen.ScenarioError, match=r"validation_suites\.E4: suite already defined in suites$"):
        gen._check_suites_file(data)
    data = copy.deepcopy(good)
    del data["seeds"]["val"]
    with pytest.raises(gen.ScenarioError, match=r"suites\.yaml: seeds\.val\.first_seed: "):
        gen._check_suites_file(data)
    data = copy.deepcopy(good)
    data["version"] = 1                              # a file made for the version-1 guarantees
    with pytest.raises(gen.ScenarioError, match=r"suites\.yaml: version: 1: this generator makes the scenarios "
                       r"of suites version 2"):
        gen._check_suites_file(data)


def _key(scn):
    return (tuple(scn["start"]), tuple(scn["goal"]),
            tuple((o["type"], tuple(o["center"])) for o in scn["obstacles"]))


def test_e4_test_scenarios_differ_from_train():
    n = None if os.environ.get("DLN_FULL_WORLD_TESTS") else 200
    train = {_key(s) for s in gen.generate_suite("E4", "train", limit=n)}
    test = gen.generate_suite("E4", "test")
    val = gen.generate_suite("E4", "val")
    assert len(test) == 100 and len(val) == 20
    assert not {_key(s) for s in val} & {_key(s) for s in test}
    for s in test + val:
        assert _key(s) not in train, s["name"]
        # not even the same start/goal pair
        assert all((s["start"][:2], s["goal"]) != (list(k[0][:2]), list(k[1])) for k in train)


# ----------------------------------------------------------------------------- generator

def test_deterministic():
    for suite, seed in (("E1", 3), ("E4", 17), ("E4", 100017), ("E7", 100001), ("V7", 200002)):
        a = gen.generate(suite, seed, name="x")
        gen.generate("E6", 100005)          # unrelated work in between changes nothing
        b = gen.generate(suite, seed, name="x")
        assert a == b
        assert yaml.safe_load(gen.scenario_yaml(a)) == a
    assert gen.generate("E4", 5) != gen.generate("E4", 6)
    assert gen.generate("E4", 5)["start"] != gen.generate("E3", 5)["start"]


def test_generate_suite_names_and_seeds(samples):
    for (suite, split), scns in samples.items():
        seeds = gen.suite_seeds(suite, split)[:SAMPLE]
        assert [s["seed"] for s in scns] == seeds
        assert [s["name"] for s in scns] == ["%s_%s_%05d" % (suite, split, i)
                                             for i in range(len(seeds))]
        assert all(s["suite"] == suite and s["map"] == COUNTS[suite][0] for s in scns)


def _crossings(a, b, route):
    """Points where segment a-b crosses the polyline."""
    out = []
    p, r = np.asarray(a, float), np.asarray(b, float) - np.asarray(a, float)
    for q0, q1 in zip(route[:-1], route[1:]):
        q, t2 = np.asarray(q0, float), np.asarray(q1, float) - np.asarray(q0, float)
        den = r[0] * t2[1] - r[1] * t2[0]
        if abs(den) < 1e-12:
            continue
        d = q - p
        t = (d[0] * t2[1] - d[1] * t2[0]) / den
        u = (d[0] * r[1] - d[1] * r[0]) / den
        if -1e-3 <= t <= 1 + 1e-3 and -1e-3 <= u <= 1 + 1e-3:
            out.append(p + t * r)
    return out


def _clearance(grid, obs, statics, pt):
    c = float(gen.walk_clearance(grid, obs, [pt])[0])
    for q in statics:
        c = min(c, math.dist(q["start"], pt) - gen.PERSON_RADIUS)
    return c


@pytest.mark.parametrize("suite,split", _split_names())
def test_scenario_properties(samples, suite, split):
    m, n_obs, n_sp, n_mp = COUNTS[suite]
    grid = gen.load_map(m)
    for scn in samples[(suite, split)]:
        name = scn["name"]
        gen.validate_scenario(scn, name)
        assert scn["time_limit"] == 90.0
        start, goal = scn["start"][:2], scn["goal"]
        assert -math.pi <= scn["start"][2] <= math.pi
        d = math.hypot(goal[0] - start[0], goal[1] - start[1])
        assert 8.0 <= d <= 20.0, name
        assert grid.clearance_at([start, goal]).min() >= 0.7, name
        assert gen.reachable(scn), name
        route = gen.robot_route(scn)
        assert route is not None and gen.polyline_length(route) <= 40.0, name

        # obstacles: count, size class, not in walls, not on start/goal, near the route
        obs = scn["obstacles"]
        assert len(obs) == n_obs, name
        route0 = gen.static_route(scn)
        occ = np.zeros_like(grid.occ)
        for o in obs:
            if o["type"] == "box":
                assert all(0.5 <= v <= 0.75 for v in o["size"]), name
            else:
                assert o["type"] == "cylinder"
                assert 0.25 <= o["radius"] <= 0.375 and 0.5 <= o["height"] <= 0.75, name
            assert gen.obstacle_distance(o, [start, goal]).min() >= 1.0, name
            assert gen.polyline_distance(route0, [o["center"]])[0] <= 2.0 + 1e-6, name
            gen._mark_obstacle(grid, occ, o, 0.0)
        assert not (occ & grid.occ).any(), "%s: obstacle inside a wall" % name

        # people: counts, groups, positions
        statics = [p for p in scn["people"] if p.get("static")]
        walkers = [p for p in scn["people"] if not p.get("static")]
        assert len(statics) == n_sp and len(walkers) == n_mp, name
        groups = {}
        for p in statics:
            assert set(p) == {"start", "static", "group"}
            groups.setdefault(p["group"], []).append(p["start"])
            assert math.dist(p["start"], start) >= 1.5 and math.dist(p["start"], goal) >= 1.5
            assert grid.clearance_at([p["start"]])[0] >= 0.35, name
            assert all(gen.obstacle_distance(o, [p["start"]])[0] >= 0.35 for o in obs), name
        assert sorted(groups) == list(range(len(groups)))
        assert all(1 <= len(v) <= 3 for v in groups.values())
        if statics:
            route_obs = gen.obstacle_route(scn)
            for members in groups.values():
                c = np.mean(np.asarray(members), axis=0)
                assert 0.69 <= gen.polyline_distance(route_obs, [c])[0] <= 2.51, name
        for p in walkers:
            assert set(p) == {"start", "waypoints", "speed", "loop"}
            assert p["loop"] is True and 0.9 <= p["speed"] <= 1.5
            b, a = p["waypoints"]
            seg = gen.segment_points(a, b, 0.025)
            assert gen.walk_clearance(grid, obs, seg).min() >= 0.35, name
            assert gen.segment_distance(a, b, [start])[0] >= 1.5, name
            assert gen.segment_distance(a, b, [goal])[0] >= 1.0, name
            assert gen.segment_distance(a, b, [p["start"]])[0] < 1e-2, name
            # the walking route crosses the robot's route, one end on each side
            assert gen.polylines_intersect(np.asarray([a, b]), route, tol=1e-2), name
            assert gen.polylines_intersect(gen.walking_polyline(p), route, tol=1e-2), name
            # ... in a passage at least 2 m wide (suites version 2): no pacing in a door
            crossings = _crossings(a, b, route)
            assert crossings, name
            clear = max(_clearance(grid, obs, statics, c) for c in crossings)
            assert clear >= gen.CROSSING_CLEARANCE - 0.02, "%s: a walker crosses the route where only %.2f m is free" % (name, clear)


def test_yaml_files_round_trip(tmp_path):
    scns = gen.generate_suite("E6", "test", limit=3)
    paths = gen.write_scenarios(scns, str(tmp_path))
    assert [os.path.basename(p) for p in paths] == ["E6_test_%05d.yaml" % i for i in range(3)]
    for p, s in zip(paths, scns):
        assert gen.load_scenario(p) == s
        with open(p) as f:
            raw = yaml.safe_load(f)
        assert set(raw) <= set(gen.SCENARIO_KEYS)


def test_validation_rejects_bad_scenarios(tmp_path):
    good = gen.generate("E5", 100000, name="E5_test_00000")
    for bad in ({**good, "colour": 1}, {k: v for k, v in good.items() if k != "goal"},
                {**good, "seed": -1}, {**good, "start": [1, 2]},
                {**good, "people": [{"start": [1, 2], "static": False, "group": 0}]}):
        with pytest.raises(gen.ScenarioError):
            gen.validate_scenario(bad)
    with pytest.raises(gen.ScenarioError):
        gen.load_scenario(str(tmp_path / "missing.yaml"))


# ----------------------------------------------------------------------------- render + CLI

def test_render_writes_png(tmp_path):
    from dln.worlds import render
    out = str(tmp_path / "e6.png")
    render.render_scenario(gen.generate("E6", 100000, name="E6_test_00000"), out)
    with open(out, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=REPO)
    return subprocess.run([os.path.join(REPO, "scripts", "scenarios")] + list(args),
                          capture_output=True, text=True, env=env, timeout=120)


def test_cli_list():
    r = _cli("list")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    for suite, v in TABLE_I.items():
        row = next(l for l in lines if l.startswith(suite + " "))
        assert row.split()[1:8] == [v[0]] + [str(x) for x in v[1:]] + [str(VAL[suite])]
    assert any("1446 train, 300 test, 80 val scenarios" in l for l in lines)
    # the recovery and validation suites are listed apart from Table I
    assert any(l.startswith("recovery suite R4") and "400 train scenarios" in l for l in lines)
    assert any(l.startswith("validation suite V7") and "map office" in l
               and "50 val scenarios, seeds 200000-200049" in l for l in lines)


def test_cli_generate_and_render(tmp_path):
    out = tmp_path / "gen"
    r = _cli("generate", "--suite", "E7", "--split", "test", "--out", str(out), "--limit", "2")
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.strip().splitlines()) == 1 and "wrote 2 scenarios" in r.stdout
    files = sorted(os.listdir(str(out)))
    assert files == ["E7_test_00000.yaml", "E7_test_00001.yaml"]
    png = tmp_path / "x.png"
    r = _cli("render", str(out / files[0]), "--out", str(png))
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10000
    r = _cli("generate", "--suite", "V7", "--split", "val", "--out", str(tmp_path / "v"), "--limit", "1")
    assert r.returncode == 0, r.stderr
    assert "seeds 200000-200000, map office" in r.stdout
    assert os.listdir(str(tmp_path / "v")) == ["V7_val_00000.yaml"]


def test_cli_bad_input(tmp_path):
    missing = str(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: [1, 2\ngoal: {\n")
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("map: foyer\nseed: 1\nstart: [1, 1, 0]\ngoal: [9, 9]\nfoo: 1\n")
    for path in (missing, str(bad), str(unknown), str(tmp_path)):
        r = _cli("render", path, "--out", str(tmp_path / "o.png"))
        assert r.returncode == 1, (path, r.stdout, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert path in r.stderr and "Traceback" not in r.stderr
    r = _cli("generate", "--suite", "E9", "--split", "test")
    assert r.returncode == 1 and "E9" in r.stderr and "Traceback" not in r.stderr


SCENARIO_CHECK = os.path.join(REPO, "build", "bin", "scenario_check")


def test_scenario_check_accepts_generated_files(tmp_path):
    if not os.access(SCENARIO_CHECK, os.X_OK):
        pytest.skip("build/bin/scenario_check not built")
    scns = [gen.generate(s, sd, name="%s_%d" % (s, sd))
            for s, sd in (("E1", 0), ("E4", 100000), ("E6", 100001), ("E7", 100002), ("V7", 200000))]
    paths = gen.write_scenarios(scns, str(tmp_path))
    r = subprocess.run([SCENARIO_CHECK, "--map-dir", gen.MAPS_DIR] + paths, capture_output=True,
                       text=True, timeout=60, cwd=REPO)
    assert r.returncode == 0, (r.stdout, r.stderr)
    for p in paths:
        assert "OK " + p in r.stdout.splitlines(), (p, r.stdout, r.stderr)


# ----------------------------------------------------------------------------- recovery suites

def test_recovery_suites_are_training_only_and_outside_table_1():
    r = gen.recovery_suites()
    assert r and not set(r) & set(gen.suites())
    for name, v in r.items():
        info = gen.suite_info(name)
        base = TABLE_I[v["base"]]
        assert (info["map"], info["obstacles"], info["static_people"], info["moving_people"]) == base[:4]
        assert info["test"] == 0 and info["train"] > 0 and info["start"] == "near_obstacle"
        assert info["val"] == 0 and gen.suite_seeds(name, "val") == []   # not the base suite's val
    with pytest.raises(KeyError, match="unknown suite"):
        gen.suite_info("R99")


def test_recovery_starts_face_a_nearby_obstacle_and_can_get_away():
    for i, seed in enumerate(gen.suite_seeds("R4", "train")[:6]):
        scn = gen.generate("R4", seed, name=gen.scenario_name("R4", "train", i))
        assert gen.generate("R4", seed, name=scn["name"]) == scn          # deterministic
        gen.validate_scenario(scn, scn["name"])
        x, y, yaw = scn["start"]
        box = gen.robot_box_points(x, y, yaw)
        gaps = [gen.obstacle_distance(o, box).min() for o in scn["obstacles"]]
        assert min(gaps) >= gen.RECOVERY_CLEAR, scn["name"]      # the box is clear of every obstacle
        radius = 0.5 * math.hypot(*gen.ROBOT_BOX)                 # and the sim_node start check passes
        assert all(gen.obstacle_distance(o, [(x, y)])[0] >= radius for o in scn["obstacles"]), scn["name"]

        def faced(o, gap):  # 0.08-0.42 m away, and within 1.2 rad of the direction to its centre
            bearing = math.atan2(o["center"][1] - y, o["center"][0] - x)
            off = (bearing - yaw + math.pi) % (2 * math.pi) - math.pi
            return gen.RECOVERY_GAP[0] <= gap <= gen.RECOVERY_GAP[1] + 0.02 and abs(off) <= gen.RECOVERY_HEADING + 0.01
        assert any(faced(o, gap) for o, gap in zip(scn["obstacles"], gaps)), scn["name"]
        # no person close by, off the walls, and the goal still reachable past the obstacles
        for p in scn["people"]:
            if p.get("static"):
                assert math.dist(p["start"], (x, y)) >= gen.RECOVERY_PEOPLE
            else:
                assert gen.polyline_distance(gen.walking_polyline(p), [(x, y)])[0] >= gen.RECOVERY_PEOPLE
        grid = gen.load_map(scn["map"])
        assert grid.clearance_at([(x, y)])[0] >= gen.RECOVERY_WALL


def test_robot_box_has_one_source():
    """The generator keeps starts and goals clear with the robot's box, the simulator's physics
    and the Nav. Stack's footprint use it, and the deep node draws it: all read
    config/robot.yaml (C++ through the generated robot_description.hpp); no code writes the
    footprint's figures again."""
    import re
    import subprocess
    from dln import robot as R
    r = R.load()
    assert gen.ROBOT_BOX == r.footprint and gen.ROBOT_RADIUS == r.circumscribed_radius
    sim = open(os.path.join(REPO, "src", "sim", "include", "dln", "sim", "config.hpp")).read()
    assert "double length = robot::kFootprintLength;" in sim and "double width = robot::kFootprintWidth;" in sim
    types = open(os.path.join(REPO, "src", "navstack", "include", "dln", "navstack", "types.hpp")).read()
    assert "robot::kFootprintLength" in types and "robot::kFootprintWidth" in types
    code = subprocess.run(["git", "ls-files", "src", "nodes", "dln"], cwd=REPO, capture_output=True, text=True,
                          check=True).stdout.split()
    pattern = re.compile(r"\b0\.70?\s*[,x*]\s*0\.56\b|\(0\.70?, 0\.56\)")
    offenders = [f for f in code if os.path.isfile(os.path.join(REPO, f)) and not f.endswith((".pt", ".png"))
                 and pattern.search(open(os.path.join(REPO, f), errors="replace").read())]
    assert offenders == [], offenders


# ----------------------------------------------------------------------------- the package's modules

def test_validation_reports_the_first_bad_field_in_schema_order():
    """Top-level fields before obstacles, obstacles before people, people before the map; one line
    '<where>: <field>: <why>'."""
    good = gen.generate("E5", 100000, name="E5_test_00000")
    walker = next(p for p in good["people"] if not p.get("static"))
    cases = [
        ({**good, "seed": -1, "obstacles": [{"type": "cone"}]}, "x.yaml: seed: must be an integer >= 0"),
        ({**good, "obstacles": [{"type": "cone"}], "people": [{}]},
         "x.yaml: obstacles[0]: must be a mapping with type box or cylinder"),
        ({**good, "obstacles": [{"type": "cylinder", "center": [1.0, 1.0], "radius": 0.3, "height": 0}],
          "map": "no_such_map"}, "x.yaml: obstacles[0].height: must be a number > 0"),
        ({**good, "people": [{**walker, "group": 0}], "map": "no_such_map"},
         "x.yaml: people[0].group: only static people have a group"),
        ({**good, "people": [{**walker, "loop": 1}]}, "x.yaml: people[0].loop: must be true or false"),
        ({**good, "people": [{"start": [1.0, 2.0], "static": True, "group": -2}]},
         "x.yaml: people[0].group: must be an integer >= -1 (-1: no group)"),
    ]
    for scn, message in cases:
        with pytest.raises(gen.ScenarioError) as e:
            gen.validate_scenario(scn, "x.yaml")
        assert str(e.value) == message
    assert gen.validate_scenario(good, "x.yaml") is good


def test_walking_segments_keep_their_distances():
    """Every generated walker's segment passes the segment rules; moved onto the start, or onto a
    standing person, it does not."""
    from dln.worlds.generator.walkers import _segment_ok
    scn = gen.generate("E4", 17)
    grid = gen.load_map(scn["map"])
    start, goal = tuple(scn["start"][:2]), tuple(scn["goal"])
    statics = np.asarray([p["start"] for p in scn["people"] if p.get("static")]).reshape(-1, 2)
    walkers = [p for p in scn["people"] if not p.get("static")]
    assert len(walkers) == 3 and len(statics) == 2
    for p in walkers:
        b, a = (tuple(w) for w in p["waypoints"])
        assert _segment_ok(grid, scn["obstacles"], start, goal, statics, a, b)
        shift = np.subtract(start, a)
        assert not _segment_ok(grid, scn["obstacles"], start, goal, statics, start, tuple(np.add(b, shift)))
        q = tuple(statics[0])
        assert not _segment_ok(grid, scn["obstacles"], start, goal, statics, q, tuple(np.add(q, (1.0, 0.0))))


def test_walking_fan_extents_end_at_the_first_bad_step():
    """Along every line of the fan, each step up to the extent keeps the walkers' distances (inside the
    map, from walls, obstacles, start, goal and standing people) and the next step does not, unless the
    extent reached WALK_HALF's maximum: checked point by point."""
    from dln.worlds.generator.walkers import _walk_fan
    scn = gen.generate("E4", 17)
    grid = gen.load_map(scn["map"])
    start, goal, obstacles = tuple(scn["start"][:2]), tuple(scn["goal"]), scn["obstacles"]
    statics = np.asarray([p["start"] for p in scn["people"] if p.get("static")]).reshape(-1, 2)
    route = gen.RouteSampler(gen.robot_route(scn))

    def ok(pt):
        x0, y0 = grid.origin
        return (x0 < pt[0] < x0 + grid.width_m and y0 < pt[1] < y0 + grid.height_m
                and gen.walk_clearance(grid, obstacles, [pt])[0] >= gen.WALK_CLEARANCE + 0.01
                and math.dist(pt, start) >= gen.WALK_START_DIST + 0.01
                and math.dist(pt, goal) >= gen.WALK_GOAL_DIST + 0.01
                and all(math.dist(pt, q) >= gen.WALK_STATIC_DIST + 0.01 for q in statics))
    steps = len(np.arange(0.0, gen.WALK_HALF[1] + 1e-9, grid.res))
    checked = 0
    for s in (0.3, 0.5, 0.7):
        p, d = route.at(s * route.length)
        phi, dirs, ext_p, ext_m = _walk_fan(grid, obstacles, start, goal, statics, p, d)
        np.testing.assert_allclose(np.degrees(phi), gen.WALK_ANGLES)
        np.testing.assert_allclose(np.hypot(dirs[:, 0], dirs[:, 1]), 1.0)
        np.testing.assert_allclose(dirs @ d, np.cos(phi), atol=1e-12)     # at phi to the route
        for sign, ext in ((1.0, ext_p), (-1.0, ext_m)):
            for j, e in enumerate(ext):
                k = int(round(e / grid.res))            # the last good step (-1: p itself is bad)
                assert all(ok(p + sign * dirs[j] * (i * grid.res)) for i in range(k + 1))
                if k + 1 < steps:
                    assert not ok(p + sign * dirs[j] * ((k + 1) * grid.res))
                checked += 1
    assert checked == 3 * 2 * len(gen.WALK_ANGLES)
