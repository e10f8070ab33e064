"""Deterministic scenario generator for the suites of worlds/suites/suites.yaml (paper Table I).

    generate(suite, seed)            -> scenario dict (the schema of docs/scenarios.md)
    generate_suite(suite, split)     -> list of scenario dicts, split "train", "test" or "val"
    write_scenario(scenario, path)   /  write_scenarios(scenarios, out_dir) -> paths
    load_scenario(path)              -> validated scenario dict (ScenarioError if bad)
    read_text(path)                  -> a scenario file's text (ScenarioError if not UTF-8)
    validate_scenario(scenario)      -> the schema, and the goal against the map (planner's rule)
    robot_route(scenario)            -> the robot's shortest route (N x 2 array, metres)

A (suite, seed) pair always gives the identical dict: the only randomness is a
numpy.random.default_rng seeded from sha256("<suite>:<seed>"), and every number is
rounded to 1 mm / 1 mrad before it is used in any check.

Guarantees of every scenario (checked while generating and again by test_worlds.py):
  * start and goal lie in the main free region of the map, >= 0.7 m from walls, are
    8-20 m apart in a straight line; the start yaw is uniform in [-pi, pi);
  * the goal stays reachable from the start on the grid where walls are inflated by
    INFLATION (0.5 m = robot radius 0.45 + 0.05 margin) and obstacles and static people by
    CAREFUL_PAD (0.7 m = robot radius + 0.25 m, suites version 2);
    that route (robot_route) is <= 40 m and <= 1.3 x + 2 m the route on the empty map,
    so obstacles never force a long detour;
  * obstacles: the suite's number, boxes (sides 0.5-0.75 m, height 0.5-0.75 m, any yaw)
    or cylinders (radius 0.25-0.375 m, height 0.5-0.75 m); centres within 2 m of the
    robot's route on the empty map (static_route); >= 1.0 m between their footprint and
    start/goal; >= 0.1 m from walls and 0.2 m from each other;
  * static people: the suite's number, standing in groups of 1-3 (field group, 0..), the
    group centre 0.7-2.5 m beside the route around the obstacles (obstacle_route), each
    person >= 1.5 m from start and goal and >= 0.35 m from walls and obstacles;
  * walking people: the suite's number, each walks back and forth (waypoints [B, A],
    loop true, starting between A and B) on a straight segment AB that crosses the
    robot's route (robot_route) at 25-155 deg, 1.5-5 m on each side, at a point >= 1.0 m
    (CROSSING_CLEARANCE) from walls, obstacles and static people (suites version 2); AB keeps
    >= 0.35 m from walls and obstacles, >= 0.8 m from static people, >= 1.5 m from the start
    and >= 1.0 m from the goal; speed drawn in 0.9-1.5 m/s;
  * time_limit 90 s; every number is rounded to 1 mm (speeds to 0.01 m/s).

One module a concern (the package re-exports every name other code imports from it):

    constants    data folders and the numbers of the guarantees above
    errors       ScenarioError
    suite_file   suites.yaml: suites(), suite_info, suite_seeds, scenario_name
    gridmap      GridMap, load_map
    geometry     obstacles, polylines, segments, the robot's box; 1 mm rounding
    routes       free space, reachability, shortest_route, robot_route
    placement    start and goal, obstacles, standing people
    walkers      walking people across the route
    recovery     starts next to an obstacle (recovery suites)
    scenarios    generate, generate_suite
    files        scenario_yaml, write_scenario(s)
    validation   load_scenario, validate_scenario, goal_problem, read_text
"""
from dln.worlds.generator.constants import (  # noqa: F401
    ATTEMPTS, BOX_SIDE, CAREFUL_PAD, CROSSING_CLEARANCE, CYL_RADIUS, DETOUR_EXTRA, DETOUR_FACTOR, GENERATED_DIR,
    GROUP_ROUTE_DIST, HEIGHT, INFLATION, MAPS_DIR, MAX_ROUTE_LENGTH, MAX_START_GOAL, MIN_START_GOAL,
    OBSTACLE_ROUTE_DIST, OBSTACLE_START_GOAL, PERSON_RADIUS, PERSON_START_GOAL, RECOVERY_CLEAR, RECOVERY_GAP,
    RECORDED_MODES, RECOVERY_HEADING, RECOVERY_PEOPLE, RECOVERY_WALL, REQUIRED_KEYS, ROBOT_BOX, ROBOT_RADIUS,
    SCENARIO_KEYS,
    SPLITS, START_WALL_CLEARANCE, SUITES_FILE, SUITES_VERSION, TIME_LIMIT, WALK_ANGLES, WALK_CLEARANCE,
    WALK_GOAL_DIST, WALK_HALF, WALK_SPEED, WALK_START_DIST, WALK_STATIC_DIST, WORLDS_DIR)
from dln.worlds.generator.errors import ScenarioError  # noqa: F401
from dln.worlds.generator.files import scenario_yaml, write_scenario, write_scenarios  # noqa: F401
from dln.worlds.generator.geometry import (  # noqa: F401
    RouteSampler, obstacle_circumradius, obstacle_distance, point_along, polyline_distance, polyline_length,
    polylines_intersect, robot_box_points, segment_distance, segment_points, segments_intersect, walking_polyline)
from dln.worlds.generator.gridmap import GridMap, load_map  # noqa: F401
from dln.worlds.generator.routes import (  # noqa: F401
    ROUTE_COARSE, _mark_obstacle, connected, obstacle_route, reachable, robot_free_mask, robot_route,
    route_free_mask, shortest_route, static_route)
from dln.worlds.generator.scenarios import generate, generate_suite, stable_rng  # noqa: F401
from dln.worlds.generator.suite_file import (  # noqa: F401
    _check_suites_file, crowd_suite_names, recovery_suites, scenario_name, suite_info, suite_seeds, suites,
    validation_suites)
from dln.worlds.generator.validation import (  # noqa: F401
    GOAL_CLEARANCE, goal_problem, load_scenario, read_text, validate_scenario)
from dln.worlds.generator.walkers import walk_clearance  # noqa: F401
