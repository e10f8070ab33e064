"""Whole scenarios: the one of (suite, seed), and every scenario of a suite's split."""
from dln.worlds.generator.rng import stable_rng  # noqa: F401 (the package exports it)
from dln.worlds.generator.constants import ATTEMPTS, DETOUR_EXTRA, DETOUR_FACTOR, MAX_ROUTE_LENGTH, TIME_LIMIT
from dln.worlds.generator.geometry import polyline_length
from dln.worlds.generator.gridmap import load_map
from dln.worlds.generator.placement import _place_obstacles, _place_static_people, _sample_start_goal
from dln.worlds.generator.recovery import _recovery_start
from dln.worlds.generator.routes import shortest_route
from dln.worlds.generator.suite_file import _suites_file, scenario_name, suite_info, suite_seeds
from dln.worlds.generator.walkers import _place_walking_people


def generate(suite, seed, name=None):
    """The scenario of (suite, seed): a dict in the scenario schema (see the package doc); a
    crowd suite's is dln.worlds.crowds.crowd_scenario's."""
    info = suite_info(suite)
    seed = int(seed)
    if seed < 0:
        raise ValueError("seed must be >= 0")
    if "recording" in info:
        from dln.worlds.crowds import crowd_scenario
        return crowd_scenario(suite, seed, name)
    grid = load_map(info["map"])
    rng = stable_rng(suite, seed)
    for _attempt in range(ATTEMPTS):
        sg = _sample_start_goal(grid, rng)
        if sg is None:
            continue
        start, yaw, goal, route0 = sg
        max_route = DETOUR_FACTOR * polyline_length(route0) + DETOUR_EXTRA
        for _layout in range(4):
            obstacles, free = _place_obstacles(grid, rng, int(info["obstacles"]), start, goal,
                                               route0, grid.robot_free)
            if obstacles is None:
                continue
            limit = min(max_route, MAX_ROUTE_LENGTH)
            route_obs = shortest_route(grid, free, start, goal)   # around the obstacles
            if route_obs is None or polyline_length(route_obs) > limit:
                continue
            statics, free = _place_static_people(grid, rng, int(info["static_people"]),
                                                 start, goal, route_obs, obstacles, free)
            if statics is None:
                continue
            route1 = shortest_route(grid, free, start, goal)
            if route1 is None or polyline_length(route1) > limit:
                continue
            walkers = _place_walking_people(grid, rng, int(info["moving_people"]), start,
                                            goal, route1, obstacles, statics)
            if walkers is not None:
                break
        else:
            continue
        if info.get("start") == "near_obstacle":
            placed = _recovery_start(grid, rng, obstacles, statics, walkers, free, goal)
            if placed is None:
                continue
            start, yaw = placed
        scn = {}
        if name:
            scn["name"] = name
        scn.update({"suite": suite, "map": info["map"], "seed": seed,
                    "time_limit": float(_suites_file().get("time_limit", TIME_LIMIT)),
                    "start": [start[0], start[1], yaw], "goal": [goal[0], goal[1]],
                    "obstacles": obstacles, "people": statics + walkers})
        return scn
    raise RuntimeError("could not generate a scenario for %s seed %d" % (suite, seed))


def generate_suite(suite, split, limit=None):
    """All scenarios of a split of a suite (the first `limit` if given), named
    <suite>_<split>_<index:05d>."""
    seeds = suite_seeds(suite, split)
    if limit is not None:
        seeds = seeds[:limit]
    return [generate(suite, s, name=scenario_name(suite, split, i)) for i, s in enumerate(seeds)]
