"""Recorded crowds: ETH/UCY pedestrian recordings replayed in the plaza map, the robot crossing
them (docs/scenarios.md, "Recorded crowds").

    rec = read_recording("test/data/crowds_zara01.txt")   # Recording; RecordingError (file:line) if bad
    rec.window(120.0, 180.0)                              # [(ped_id, t from 120 s, xy)], cut to the window
    crowd_info("C1")                                      # the suite's entry (crowd_suites in suites.yaml)
    scn = crowd_scenario("C1", 200003)                    # a scenario dict: recorded_mode, trajectory people
    window("C1", 200003)                                  # (t0, t1) s of the recording it replays
    scns = generate_crowd_suite("C1", "val")              # the val split, named C1_val_00000 ...

Deterministic: a scenario's random stream is numpy's default_rng seeded from
sha256("<suite>:<seed>") (the base suite's name for a suite with `base`), times and positions
are rounded to 1 ms and 1 mm.

One module a concern:

    constants   the bands the robot starts and ends in, the clearances to people
    recording   the ETH/UCY reader (Recording, Track, read_recording, parse_recording)
    placement   the people of a window, start and goal clear of them
    suite       crowd_suites of suites.yaml, seeds, windows, scenarios
"""
from dln.worlds.crowds.constants import MODES  # noqa: F401
from dln.worlds.crowds.recording import (  # noqa: F401
    SECONDS_PER_FRAME, Recording, RecordingError, Track, parse_recording, read_recording)
from dln.worlds.crowds.placement import nearest_person, positions_at, start_and_goal, window_people  # noqa: F401
from dln.worlds.crowds.suite import (  # noqa: F401
    crowd_info, crowd_scenario, crowd_seeds, crowd_suites, generate_crowd_suite, recording_of, seed_split, window)
