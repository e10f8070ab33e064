"""dln.evaluation.audit: progress along the generator's route, time stuck, and the causes it
names, on an episode bag written here (a robot that drives 40 % of the route and stops)."""
import csv
import os

import numpy as np
import rosbag
import rospy

from deep_local_nav.msg import SimState
from dln import REPO
from dln.evaluation import audit
from dln.worlds import generator as G

SCENARIO = os.path.join(REPO, "test", "rostest", "scenarios", "E6_test_00002.yaml")


def write_bag(path, poses, dt=0.1):
    with rosbag.Bag(path, "w") as bag:
        for i, (x, y) in enumerate(poses):
            s = SimState()
            s.header.stamp = rospy.Time.from_sec(1.0 + i * dt)
            s.header.frame_id = "map"
            s.robot_pose.position.x, s.robot_pose.position.y = float(x), float(y)
            s.robot_pose.orientation.w = 1.0
            bag.write("/sim/state", s, s.header.stamp)


def test_progress_stuck_time_and_a_gap_free_episode(tmp_path):
    scn = G.load_scenario(SCENARIO)
    grid = G.load_map(scn["map"])
    statics = [p["start"] for p in scn["people"] if p.get("static")]
    route = G.shortest_route(grid, G.robot_free_mask(grid, scn["obstacles"], statics),
                             tuple(scn["start"][:2]), tuple(scn["goal"]))
    rs = G.RouteSampler(route)
    # 20 s along the route to 40 % of it, then 60 s standing there
    drive = [rs.at(s)[0] for s in np.linspace(0.0, 0.4 * rs.length, 200)]
    poses = drive + [drive[-1]] * 600
    bag = str(tmp_path / "stuck.bag")
    write_bag(bag, poses)
    reached_bag = str(tmp_path / "reached.bag")
    write_bag(reached_bag, [rs.at(s)[0] for s in np.linspace(0.0, rs.length, 100)])
    with open(tmp_path / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["method", "suite", "name", "scenario", "bag", "outcome", "reached", "error"])
        w.writeheader()
        w.writerow({"method": "expert", "suite": "E6", "name": "stuck", "scenario": SCENARIO, "bag": bag,
                    "outcome": "timeout", "reached": "False", "error": ""})
        w.writerow({"method": "expert", "suite": "E6", "name": "reached", "scenario": SCENARIO,
                    "bag": reached_bag, "outcome": "reached", "reached": "True", "error": ""})
    rows = audit.audit(str(tmp_path))
    assert [r["name"] for r in rows] == ["stuck"]          # reached episodes are not audited
    r = rows[0]
    assert abs(r["progress"] - 0.4) < 0.02
    # stuck: within 1 m (straight line) of the end, so 60 s plus the last metre or so of
    # driving along the route (more where the route bends)
    speed = 0.4 * rs.length / 19.9
    assert 60.0 + 1.0 / speed - 0.2 < r["stuck_s"] < 60.0 + 1.5 / speed
    assert r["at"] == (float(drive[-1][0]), float(drive[-1][1]))
    assert "oscillation" not in r["causes"]
    text = audit.to_markdown(rows)
    assert f"| stuck | expert | timeout | 40 % | {r['stuck_s']:.0f} |" in text


def test_an_oscillating_robot_is_named(tmp_path):
    scn = G.load_scenario(SCENARIO)
    x0, y0 = scn["start"][:2]
    # 30 s of driving 0.6 m back and forth: over 3 m driven, ending where it was
    poses = [(x0 + 0.3 * (1 - np.cos(0.5 * np.pi * i / 10)), y0) for i in range(300)] + [(x0, y0)]
    bag = str(tmp_path / "osc.bag")
    write_bag(bag, poses)
    row = {"method": "navstack", "name": "osc", "scenario": SCENARIO, "bag": bag, "outcome": "timeout"}
    assert "oscillation" in audit.audit_episode(row)["causes"]
