"""Where the generator's data lives and the numbers behind its guarantees (docs/scenarios.md)."""
import os

import numpy as np

from dln import REPO
from dln.robot import robot

WORLDS_DIR = os.path.join(REPO, "worlds")   # the data: maps/, suites/, generated/
MAPS_DIR = os.path.join(WORLDS_DIR, "maps")
SUITES_FILE = os.path.join(WORLDS_DIR, "suites", "suites.yaml")
GENERATED_DIR = os.path.join(WORLDS_DIR, "generated")

ROBOT_RADIUS = robot().circumscribed_radius   # m, config/robot.yaml
INFLATION = ROBOT_RADIUS + 0.05   # m, inflation of walls for reachability
# m, inflation of obstacles and standing people for reachability (suites version 2): a gap
# between two of them on the route is >= 1.4 m, the robot's circumscribed diameter with
# 0.25 m each side, and >= 1.2 m between one of them and a wall; the map's own doors keep
# INFLATION (>= 1.0 m), as a careful driver passes a door but not a squeeze between furniture
CAREFUL_PAD = ROBOT_RADIUS + 0.25
# A walking person crosses the robot's route only where no wall, obstacle or standing person
# is within this of the crossing point: a passage >= 2 m wide, where the robot's circumscribed
# disc (0.9 m) and a person (0.5 m) pass each other with 0.6 m to spare; nobody paces back
# and forth in a door (suites version 2)
CROSSING_CLEARANCE = 1.0     # m
PERSON_RADIUS = 0.25         # m, footprint of a person for reachability checks
START_WALL_CLEARANCE = 0.7   # m, start and goal distance to the nearest wall
MIN_START_GOAL = 8.0         # m, straight line
MAX_START_GOAL = 20.0        # m, straight line
MAX_ROUTE_LENGTH = 40.0      # m, robot's shortest route (90 s at ~0.45 m/s)
DETOUR_FACTOR, DETOUR_EXTRA = 1.3, 2.0   # route around obstacles <= 1.3 x empty + 2 m
OBSTACLE_ROUTE_DIST = 2.0    # m, obstacle centres at most this far from the route
OBSTACLE_START_GOAL = 1.0    # m, footprint to start/goal clearance
BOX_SIDE = (0.5, 0.75)
CYL_RADIUS = (0.25, 0.375)
HEIGHT = (0.5, 0.75)
GROUP_ROUTE_DIST = (0.7, 2.5)  # m, static group centre distance to the route
PERSON_START_GOAL = 1.5      # m, static people to start and goal
WALK_START_DIST = 1.5        # m, walking segment to the robot's start
WALK_GOAL_DIST = 1.0         # m, walking segment to the goal
WALK_CLEARANCE = 0.35        # m, walking segment to walls and obstacles
WALK_STATIC_DIST = 0.8       # m, walking segment to static people (centres)
WALK_HALF = (1.5, 5.0)       # m, each end of a walking segment from the crossing point
WALK_SPEED = (0.9, 1.5)      # m/s
WALK_ANGLES = np.arange(25.0, 155.1, 10.0)   # deg, crossing angles tried at a crossing point
TIME_LIMIT = 90.0            # s
# recovery starts (recovery suites): the robot's box (sim RobotConfig) close to an obstacle
ROBOT_BOX = robot().footprint     # m, length x width, centred on the robot's origin (config/robot.yaml)
RECOVERY_GAP = (0.08, 0.40)  # m, the robot box's clearance to the obstacle it starts at
RECOVERY_CLEAR = 0.08        # m, ... and to every other obstacle
RECOVERY_HEADING = 1.2       # rad, yaw within this of the direction to the obstacle
RECOVERY_PEOPLE = 1.2        # m, start to static people and to walking segments
RECOVERY_WALL = 0.55         # m, start to the nearest wall (the box's half diagonal + 0.1)
SPLITS = ("train", "test", "val")   # val: choosing and tuning only, never trained or reported on
# The guarantees' version (docs/scenarios.md): 2 added CAREFUL_PAD and CROSSING_CLEARANCE. A
# scenario of another version has the same name and seed but other contents.
SUITES_VERSION = 2
ATTEMPTS = 400   # start/goal draws before a seed counts as impossible (lab and office need many)

SCENARIO_KEYS = ("name", "suite", "map", "seed", "time_limit", "start", "goal", "recorded_mode",
                 "obstacles", "people")
RECORDED_MODES = ("replay", "react")   # recorded_mode (default replay): how recorded people move
REQUIRED_KEYS = ("map", "seed", "start", "goal")
