"""Reading and checking scenario files: the schema, and the goal against the map as the
global planner sees it."""
import math
import os

import numpy as np
import yaml

from dln.worlds.generator.constants import RECORDED_MODES, REQUIRED_KEYS, ROBOT_RADIUS, SCENARIO_KEYS
from dln.worlds.generator.errors import ScenarioError
from dln.worlds.generator.geometry import obstacle_distance
from dln.worlds.generator.gridmap import load_map


def read_text(path):
    """The text of a scenario file, decoded as UTF-8 (what the sim's YAML reader expects);
    ScenarioError '<path>: not UTF-8 at byte N' (N counted from 0) otherwise. OSError passes."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError("%s: not UTF-8 at byte %d" % (path, e.start)) from None


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vec(v, n):
    return isinstance(v, list) and len(v) == n and all(_is_num(x) for x in v)


def _check_fields(scn, bad):
    """The top-level fields: a mapping of known fields, the required ones present, each of its
    type; ``bad(field, why)`` raises."""
    if not isinstance(scn, dict):
        bad("file", "not a YAML mapping")
    for k in scn:
        if k not in SCENARIO_KEYS:
            bad(k, "unknown field")
    for k in REQUIRED_KEYS:
        if k not in scn:
            bad(k, "missing required field")
    if not isinstance(scn["map"], str) or not scn["map"]:
        bad("map", "must be a map name")
    for k in ("name", "suite"):
        if k in scn and not isinstance(scn[k], str):
            bad(k, "must be a string")
    if not isinstance(scn["seed"], int) or isinstance(scn["seed"], bool) or scn["seed"] < 0:
        bad("seed", "must be an integer >= 0")
    if "time_limit" in scn and not (_is_num(scn["time_limit"]) and scn["time_limit"] > 0):
        bad("time_limit", "must be a positive number")
    if not _vec(scn["start"], 3):
        bad("start", "must be [x, y, yaw]")
    if not _vec(scn["goal"], 2):
        bad("goal", "must be [x, y]")
    if "recorded_mode" in scn and scn["recorded_mode"] not in RECORDED_MODES:
        bad("recorded_mode", "must be %s, got %r" % (" or ".join(RECORDED_MODES), scn["recorded_mode"]))


def _check_obstacles(obstacles, bad):
    """Every obstacle: a box or a cylinder with its own fields and positive sizes."""
    for i, o in enumerate(obstacles):
        f = "obstacles[%d]" % i
        if not isinstance(o, dict) or o.get("type") not in ("box", "cylinder"):
            bad(f, "must be a mapping with type box or cylinder")
        keys = {"box": {"type", "center", "size", "yaw"},
                "cylinder": {"type", "center", "radius", "height"}}[o["type"]]
        for k in o:
            if k not in keys:
                bad("%s.%s" % (f, k), "unknown field for a %s" % o["type"])
        if not _vec(o.get("center"), 2):
            bad(f + ".center", "must be [x, y]")
        if o["type"] == "box":
            if not _vec(o.get("size"), 3) or min(o["size"]) <= 0:
                bad(f + ".size", "must be [sx, sy, sz] > 0")
            if "yaw" in o and not _is_num(o["yaw"]):
                bad(f + ".yaw", "must be a number")
        else:
            for k in ("radius", "height"):
                if not (_is_num(o.get(k)) and o[k] > 0):
                    bad("%s.%s" % (f, k), "must be a number > 0")


def _check_trajectory(p, f, bad):
    """A recorded person: only `trajectory`, >= 2 samples [t, x, y] of finite numbers, times
    >= 0 s and strictly increasing."""
    for k in p:
        if k != "trajectory":
            bad("%s.%s" % (f, k), "unknown field for a recorded person (it has only trajectory)")
    samples = p["trajectory"]
    f += ".trajectory"
    if not isinstance(samples, list) or len(samples) < 2:
        bad(f, "must be a list of at least 2 samples [t, x, y]")
    for j, q in enumerate(samples):
        g = "%s[%d]" % (f, j)
        if not (isinstance(q, list) and len(q) == 3):
            bad(g, "must be [t, x, y]")
        for k, v in enumerate(q):
            if not _is_num(v):
                bad("%s[%d]" % (g, k), "must be a finite number, got %r" % (v,))
        if j == 0 and q[0] < 0:
            bad(g + "[0]", "time must be >= 0 s, got %r" % q[0])
        if j > 0 and not q[0] > samples[j - 1][0]:
            bad(g + "[0]", "time %r s is not after the previous sample's %r s (times must increase)"
                % (q[0], samples[j - 1][0]))


def _check_people(people, bad):
    """Every person: standing (with an optional group), walking (waypoints, speed, loop) or
    recorded (trajectory)."""
    for i, p in enumerate(people):
        f = "people[%d]" % i
        if not isinstance(p, dict):
            bad(f, "must be a mapping")
        if "trajectory" in p:
            _check_trajectory(p, f, bad)
            continue
        for k in p:
            if k not in ("start", "waypoints", "speed", "loop", "static", "group", "trajectory"):
                bad("%s.%s" % (f, k), "unknown field")
        if not _vec(p.get("start"), 2):
            bad(f + ".start", "must be [x, y]")
        if p.get("static"):
            g = p.get("group", 0)
            if not isinstance(g, int) or isinstance(g, bool) or g < -1:
                bad(f + ".group", "must be an integer >= -1 (-1: no group)")
        else:
            if "group" in p:
                bad(f + ".group", "only static people have a group")
            w = p.get("waypoints")
            if not isinstance(w, list) or not w or not all(_vec(q, 2) for q in w):
                bad(f + ".waypoints", "a walking person needs a list of [x, y]")
            if "speed" in p and not (_is_num(p["speed"]) and p["speed"] >= 0):
                bad(f + ".speed", "must be a number >= 0")
            if "loop" in p and not isinstance(p["loop"], bool):
                bad(f + ".loop", "must be true or false")


# The most people and obstacles one scenario may hold: the simulator's cost per 0.1 s tick
# grows with the square of the people (each one's social force sums over every other) and
# with the obstacles (the lidar and every person's obstacle force look at each). Measured
# with bench_sim on the foyer (2 cores, both busy): 200 walking people 26 ms of wall time
# per tick, 1,000 people 0.48 s, 10,000 people 11 s; 500 obstacles 0.5 ms, 2,000 obstacles
# 6 ms. The suites hold at most 7 people and 12 obstacles.
MAX_PEOPLE = 200       # people (standing and walking) in one scenario
MAX_OBSTACLES = 500    # obstacles (boxes and cylinders) in one scenario


def size_problem(scn, where="<scenario>"):
    """Why a scenario holds too many people or obstacles to simulate (one line naming the
    field and its limit), or None; a field that is not a list is left to validate_scenario."""
    if not isinstance(scn, dict):
        return None
    for field, limit in (("people", MAX_PEOPLE), ("obstacles", MAX_OBSTACLES)):
        items = scn.get(field)
        if isinstance(items, list) and len(items) > limit:
            return "%s: %s: %d entries, more than the limit of %d" % (where, field, len(items), limit)
    return None


def validate_scenario(scn, where="<scenario>", path=None, map_dirs=()):
    """Checks a scenario dict against the schema, and its goal against its map as
    src/scenario's validateAgainstMap does (goal_problem); raises ScenarioError (one line).
    The map is found as the simulator finds it (dln/worlds/map_search.py): beside the
    scenario file `path` (None: a dict without a file), then in map_dirs, $DLN_MAP_DIR and
    worlds/maps."""
    def bad(field, why):
        raise ScenarioError("%s: %s: %s" % (where, field, why))

    _check_fields(scn, bad)
    too_large = size_problem(scn, where)
    if too_large:
        raise ScenarioError(too_large)
    obstacles = scn.get("obstacles", []) or []
    if not isinstance(obstacles, list):
        bad("obstacles", "must be a list")
    _check_obstacles(obstacles, bad)
    people = scn.get("people", []) or []
    if not isinstance(people, list):
        bad("people", "must be a list")
    _check_people(people, bad)
    from dln.worlds import map_search
    try:
        map_yaml = map_search.resolve_map(scn["map"], path, map_search.search_dirs(map_dirs), where=where)
    except map_search.MapNotFound as e:
        raise ScenarioError(str(e)) from None
    why = goal_problem(load_map(map_yaml), obstacles, scn["goal"])
    if why:
        bad("goal", why)
    return scn


GOAL_CLEARANCE = 0.2   # m, goal to walls and the map's edge (validateAgainstMap's goal_clearance)


def goal_problem(grid, obstacles, goal, robot_radius=ROBOT_RADIUS, clearance=GOAL_CLEARANCE):
    """Why the global planner could not plan to `goal` on this map with these obstacles, in
    the words and order of src/scenario's validateAgainstMap, or None: the goal inside the
    map and not in a non-free cell; outside the planner's lethal zone (src/planning/cost_grid.cpp:
    the goal cell's centre at least robot_radius from every non-free cell's centre, rounded
    as the planner rounds: float cells times the map message's float resolution);
    `clearance` from walls and the map's edge; robot_radius from every obstacle."""
    x, y = float(goal[0]), float(goal[1])
    x0, y0 = grid.origin
    pt = "(%.6g, %.6g)" % (x, y)
    if not grid.inside(x, y):
        return "%s is outside the map (x in [%.6g, %.6g), y in [%.6g, %.6g))" % (
            pt, x0, x0 + grid.width_m, y0, y0 + grid.height_m)
    ix, iy = grid.cell(x, y)
    if not grid.free[iy, ix]:
        return "%s is inside a wall (a map cell that is not free)" % pt
    k = int(math.ceil(max(robot_radius, clearance) / grid.res)) + 1
    r0, c0 = max(iy - k, 0), max(ix - k, 0)
    rows, cols = np.nonzero(~grid.free[r0:iy + k + 1, c0:ix + k + 1])
    rows, cols = rows + r0, cols + c0
    if len(rows):
        centre = np.hypot(cols - ix, rows - iy).astype(np.float32).astype(np.float64) * float(np.float32(grid.res))
        j = int(np.argmin(centre))
        if centre[j] < robot_radius:
            return ("%s is in the global planner's lethal zone: its cell's centre is %.6g m from a wall cell at "
                    "(%.6g, %.6g), closer than the robot radius %.6g m"
                    % ((pt, centre[j]) + tuple(grid.center(cols[j], rows[j])) + (robot_radius,)))
    cx0, cy0 = x0 + cols * grid.res, y0 + rows * grid.res           # the cells' lower-left corners
    to_square = np.hypot(np.maximum(np.maximum(cx0 - x, 0.0), x - (cx0 + grid.res)),
                         np.maximum(np.maximum(cy0 - y, 0.0), y - (cy0 + grid.res)))
    edge = min(x - x0, x0 + grid.width_m - x, y - y0, y0 + grid.height_m - y)
    near = float(to_square.min()) if len(rows) else math.inf
    if min(near, edge) < clearance:
        what = "the edge of the map" if edge <= near else "a wall cell at (%.6g, %.6g)" % grid.center(
            cols[np.argmin(to_square)], rows[np.argmin(to_square)])
        return "%s is %.6g m from %s, closer than the goal clearance %.6g m" % (pt, min(near, edge), what, clearance)
    dist = [obstacle_distance(o, [(x, y)])[0] for o in obstacles]
    for i, d in enumerate(dist):
        if d <= 0.0:
            return "%s is inside obstacles[%d]" % (pt, i)
        if d < clearance:
            return "%s is %.6g m from obstacles[%d], closer than the goal clearance %.6g m" % (pt, d, i, clearance)
    for i, d in enumerate(dist):
        if d < robot_radius:
            return "%s is %.6g m from obstacles[%d], closer than the robot radius %.6g m" % (pt, d, i, robot_radius)
    return None


def load_scenario(path, map_dirs=()):
    """Reads and validates a scenario file (its map looked up beside it, then in map_dirs,
    $DLN_MAP_DIR and worlds/maps); ScenarioError (one line) on any problem."""
    if not os.path.exists(path):
        raise ScenarioError("%s: no such file" % path)
    if os.path.isdir(path):
        raise ScenarioError("%s: is a directory, not a scenario file" % path)
    try:
        scn = yaml.safe_load(read_text(path))
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = " (line %d)" % (mark.line + 1) if mark is not None else ""
        raise ScenarioError("%s: malformed YAML%s: %s" % (
            path, where, str(getattr(e, "problem", None) or e).splitlines()[0]))
    except OSError as e:
        raise ScenarioError("%s: cannot read: %s" % (path, e))
    return validate_scenario(scn, where=path, path=path, map_dirs=map_dirs)
