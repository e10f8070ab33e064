"""Why episodes fail: for every episode of an evaluation that did not reach its goal, what
the scenario puts in the robot's way and where the robot stopped.

    python3 -m dln.evaluation.audit EVAL_DIR [--out FILE.md] [--methods expert,navstack]

EVAL_DIR is a `scripts/evaluate` output (episodes.csv, scenarios/, bags/). For each failed
episode it reports:

- progress: how far along the generator's route (docs/scenarios.md) the robot got;
- stuck: how long the robot stayed within 1 m of where it ended;
- the causes found, each a tag (a tag names the thing within reach of where the robot
  stopped, so an episode may have several):
  - ``static route closed (+D m)``: the scenario's obstacles and standing people close the
    shortest route on the map alone, and the generator's route is D > DETOUR m longer (a
    planner that plans once on the static map drives into the closed one);
  - ``gap W m``: the route's narrowest free width (walls, obstacles and standing people,
    measured across the route) within 1.5 m of where the robot stopped is W < GAP_CAREFUL;
  - ``person pacing across the route``: a walking person's back-and-forth line crosses the
    route within 2 m of where the robot stopped; ``... in a passage`` when the route there
    is narrower than PASSAGE_WIDTH;
  - ``standing people``: a static person within 1.5 m of where the robot stopped;
  - ``oscillation``: in the last 30 s the robot drove over 3 m but ended within 1 m of
    where it was;
  - ``replans N``: the planner's plans for the goal, when its status was recorded.

The audit reads only the scenario files, the maps and the bags; it changes nothing.
"""
import argparse
import csv
import math
import os
import sys

import numpy as np

GAP_CAREFUL = 1.4      # m: free width across the route below which a gap is reported
PASSAGE_WIDTH = 1.6    # m: a walking person's crossing in a route this narrow is in a passage
DETOUR = 3.0           # m: a route this much longer than the map-only one takes another way
NEAR = 1.5             # m: things this close to where the robot stopped are named
WIDTH_REACH = 3.0      # m: the width across the route is measured up to this far each side


def _route_widths(grid, obstacles, statics, route, step=0.05):
    """Points along the route and the free width across it at each (walls, obstacles and
    standing people, the people as discs of the generator's PERSON_RADIUS)."""
    from dln.worlds import generator as G
    rs = G.RouteSampler(route)
    s = np.arange(0.0, rs.length, step)
    pts, dirs = zip(*(rs.at(v) for v in s))
    pts, dirs = np.asarray(pts), np.asarray(dirs)
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    r = np.arange(0.0, WIDTH_REACH + 1e-9, grid.res)
    widths = np.zeros(len(pts))
    people = np.asarray([p["start"] for p in statics]).reshape(-1, 2)
    for k, sign in enumerate((1.0, -1.0)):
        ray = pts[:, None, :] + sign * normals[:, None, :] * r[None, :, None]    # N x R x 2
        flat = ray.reshape(-1, 2)
        clear = G.walk_clearance(grid, obstacles, flat)
        for q in people:
            clear = np.minimum(clear, np.hypot(flat[:, 0] - q[0], flat[:, 1] - q[1]) - G.PERSON_RADIUS)
        blocked = (clear <= 0.0).reshape(len(pts), len(r))
        first = np.where(blocked.any(axis=1), np.argmax(blocked, axis=1), len(r) - 1)
        widths += r[first]
    return s, pts, widths


def _trajectory(bag):
    """(t, x, y) of the true robot pose per tick, and the planner's last status (or None)."""
    import rosbag
    t, xy, status = [], [], None
    with rosbag.Bag(bag) as b:
        messages = [(topic, msg) for topic, msg, _ in b.read_messages(topics=["/sim/state", "/global_plan/status"])]
    for topic, msg in messages:
        if topic == "/sim/state":
            t.append(msg.header.stamp.to_sec())
            xy.append((msg.robot_pose.position.x, msg.robot_pose.position.y))
        elif topic == "/global_plan/status":
            status = msg
    return np.asarray(t), np.asarray(xy).reshape(-1, 2), status


def _detour(grid, start, goal, route):
    """How much longer `route` is than the shortest route on the map alone, m."""
    from dln.worlds import generator as G
    empty = G.shortest_route(grid, G.robot_free_mask(grid), start, goal)
    return 0.0 if empty is None else G.polyline_length(route) - G.polyline_length(empty)


def audit_episode(row, map_dirs=()):
    """The audit of one episodes.csv row: a dict of progress, stuck, at, causes. The map is
    found as the simulator finds it (dln.worlds.map_search: the scenario's folder, map_dirs,
    $DLN_MAP_DIR, worlds/maps)."""
    from dln.worlds import generator as G
    from dln.worlds import map_search
    scn = G.load_scenario(row["scenario"])
    grid = G.load_map(map_search.resolve_map(scn["map"], row["scenario"], map_search.search_dirs(map_dirs)))
    start, goal = tuple(scn["start"][:2]), tuple(scn["goal"][:2])
    obstacles = scn.get("obstacles") or []
    people = scn.get("people") or []
    statics = [p for p in people if p.get("static")]
    walkers = [p for p in people if not p.get("static")]
    route = G.shortest_route(grid, G.robot_free_mask(grid, obstacles, [p["start"] for p in statics]), start, goal)
    out = {"progress": float("nan"), "stuck_s": float("nan"), "at": (float("nan"),) * 2, "causes": []}
    if route is None:
        out["causes"].append("no route")
        return out
    s, pts, widths = _route_widths(grid, obstacles, statics, route)
    t, xy, status = _trajectory(row["bag"]) if row.get("bag") and os.path.exists(row["bag"]) else ([], [], None)
    if len(xy) == 0:
        out["causes"].append("no bag")
        return out
    end = xy[-1]
    out["at"] = (float(end[0]), float(end[1]))
    k = int(np.argmin(np.hypot(pts[:, 0] - end[0], pts[:, 1] - end[1])))
    out["progress"] = float(s[k] / max(s[-1], 1e-9))
    away = np.nonzero(np.hypot(xy[:, 0] - end[0], xy[:, 1] - end[1]) > 1.0)[0]
    out["stuck_s"] = float(t[-1] - (t[away[-1]] if len(away) else t[0]))
    causes = out["causes"]
    detour = _detour(grid, start, goal, route)
    if detour > DETOUR:
        causes.append("static route closed (+%.0f m)" % detour)
    near = np.hypot(pts[:, 0] - end[0], pts[:, 1] - end[1]) < NEAR
    if near.any() and widths[near].min() < GAP_CAREFUL:
        causes.append("gap %.2f m" % widths[near].min())
    for w in walkers:
        line = np.asarray(G.walking_polyline(w))
        for a, b in zip(line[:-1], line[1:]):
            hits = [i for i in range(len(pts) - 1) if G.segments_intersect(a, b, pts[i], pts[i + 1])]
            if any(math.hypot(pts[i][0] - end[0], pts[i][1] - end[1]) < 2.0 for i in hits):
                narrow = min(widths[i] for i in hits) < PASSAGE_WIDTH
                causes.append("person pacing across the route" + (" in a passage" if narrow else ""))
                break
        else:
            continue
        break   # one tag for all the walking people
    if any(math.hypot(p["start"][0] - end[0], p["start"][1] - end[1]) < NEAR for p in statics):
        causes.append("standing people")
    last = t >= t[-1] - 30.0
    if last.sum() > 1:
        seg = xy[last]
        driven = float(np.hypot(*np.diff(seg, axis=0).T).sum())
        if driven > 3.0 and math.hypot(*(seg[-1] - seg[0])) < 1.0:
            causes.append("oscillation")
    if status is not None:
        causes.append("replans %d" % max(int(status.plans) - 1, 0))
    return out


def audit(eval_dir, methods=None, map_dirs=()):
    rows = []
    with open(os.path.join(eval_dir, "episodes.csv")) as f:
        for row in csv.DictReader(f):
            if methods and row["method"] not in methods:
                continue
            if row.get("reached") == "True":
                continue
            a = audit_episode(row, map_dirs)
            rows.append({**row, **a})
    return rows


def to_markdown(rows):
    lines = ["| scenario | method | outcome | progress | stuck (s) | ended at | causes |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %s | %s | %s | %.0f %% | %.0f | (%.1f, %.1f) | %s |" % (
            r["name"], r["method"], r["outcome"] or r.get("error", ""), 100 * r["progress"], r["stuck_s"],
            r["at"][0], r["at"][1], ", ".join(r["causes"]) or "none found"))
    counts = {}
    for r in rows:
        for c in r["causes"]:
            key = c.split(" (")[0] if c.startswith("static") else c.split(" ")[0] if c.startswith(("gap", "replans")) else c
            counts[(r["method"], key)] = counts.get((r["method"], key), 0) + 1
    lines += ["", "| method | cause | failed episodes with it |", "|---|---|---|"]
    for (m, c), n in sorted(counts.items()):
        lines.append("| %s | %s | %d |" % (m, c, n))
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m dln.evaluation.audit", description=__doc__.split("\n")[0])
    ap.add_argument("eval_dir")
    ap.add_argument("--methods", default="", help="comma-separated; default every method in episodes.csv")
    ap.add_argument("--out", default="", help="write the markdown table here (default: print it)")
    ap.add_argument("--map-dir", action="append", default=[], help="more map folders, as scripts/evaluate's")
    args = ap.parse_args(argv)
    if not os.path.exists(os.path.join(args.eval_dir, "episodes.csv")):
        sys.exit("audit: error: %s: no episodes.csv" % args.eval_dir)
    try:
        rows = audit(args.eval_dir, set(filter(None, args.methods.split(","))) or None, args.map_dir)
    except Exception as e:  # noqa: BLE001 - a bad scenario, map or bag: one line
        sys.exit("audit: error: %s" % str(e).splitlines()[0])
    text = to_markdown(rows)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
        print("audit: %d failed episodes: %s" % (len(rows), args.out))
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
