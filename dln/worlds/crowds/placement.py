"""The people of a window of a recording, and the robot's start and goal clear of them."""
import math

import numpy as np

from dln.worlds.crowds.constants import (
    DRAWS, GOAL_CLEAR, MIN_START_GOAL, NORTH_BAND, ROBOT_X, SOUTH_BAND, START_CLEAR, START_CLEAR_EARLY, START_EARLY,
    STEP_DIGITS)
from dln.worlds.generator.constants import START_WALL_CLEARANCE
from dln.worlds.generator.gridmap import load_map
from dln.worlds.generator.validation import goal_problem


def _r(x):
    v = round(float(x), STEP_DIGITS)
    return 0.0 if v == 0.0 else v      # no -0.0


def window_people(rec, t0, t1, offset):
    """[[[t, x, y], ...], ...]: every pedestrian of the recording in [t0, t1] s, times from t0,
    positions shifted by offset (the plaza's frame), rounded to 1 ms and 1 mm; samples whose
    rounded time does not follow the previous one are dropped, and so are people left with
    fewer than 2."""
    dx, dy = float(offset[0]), float(offset[1])
    people = []
    for _pid, t, xy in rec.window(t0, t1):
        samples = []
        for ti, (x, y) in zip(t, xy):
            s = [_r(ti), _r(x + dx), _r(y + dy)]
            if not samples or s[0] > samples[-1][0]:
                samples.append(s)
        if len(samples) >= 2:
            people.append(samples)
    return people


def positions_at(people, times):
    """{time: N x 2 positions of the people present then} (linear between samples); people are
    lists of [t, x, y] samples or scenario people ({trajectory: ...})."""
    tracks = [np.asarray(p["trajectory"] if isinstance(p, dict) else p, dtype=np.float64) for p in people]
    out = {}
    for t in times:
        pts = []
        for a in tracks:
            if a[0, 0] <= t <= a[-1, 0]:
                pts.append((np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])))
        out[t] = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return out


def nearest_person(people, point, t_from, t_to, step=0.1):
    """The smallest distance (m) from point to a person present at some time in [t_from, t_to],
    looked at every `step` s; inf when nobody is there."""
    n = int(round((t_to - t_from) / step))
    best = math.inf
    for pts in positions_at(people, [t_from + i * step for i in range(n + 1)]).values():
        if len(pts):
            best = min(best, float(np.hypot(pts[:, 0] - point[0], pts[:, 1] - point[1]).min()))
    return best


def start_and_goal(map_name, people, rng):
    """([x, y, yaw], [x, y]) or None after DRAWS draws: the robot starts in the south or the
    north margin of the plaza (one in two) and its goal lies in the other, both >= 0.7 m from
    walls in the robot's main region, >= MIN_START_GOAL apart, the goal one the planner
    accepts; the start >= START_CLEAR from every person at t = 0 and >= START_CLEAR_EARLY
    from every person in the first START_EARLY s, the goal >= GOAL_CLEAR from every person at
    t = 0. Every draw takes the same numbers from rng, so the stream does not depend on what
    was rejected before."""
    grid = load_map(map_name)
    for _ in range(DRAWS):
        north_first = rng.random() < 0.5
        a = (_r(rng.uniform(*ROBOT_X)), _r(rng.uniform(*SOUTH_BAND)))
        b = (_r(rng.uniform(*ROBOT_X)), _r(rng.uniform(*NORTH_BAND)))
        yaw = _r(rng.uniform(-math.pi, math.pi))
        start, goal = (b, a) if north_first else (a, b)
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) < MIN_START_GOAL:
            continue
        if min(grid.clearance_at([start, goal])) < START_WALL_CLEARANCE:
            continue
        if not all(grid.main[grid.cell(*p)[1], grid.cell(*p)[0]] for p in (start, goal)):
            continue
        if goal_problem(grid, [], goal) is not None:
            continue
        if nearest_person(people, start, 0.0, 0.0) < START_CLEAR:
            continue
        if nearest_person(people, start, 0.0, START_EARLY) < START_CLEAR_EARLY:
            continue
        if nearest_person(people, goal, 0.0, 0.0) < GOAL_CLEAR:
            continue
        return [start[0], start[1], yaw], [goal[0], goal[1]]
    return None
