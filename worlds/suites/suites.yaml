# Environment conditions of the paper's Table I (Pokle et al., ICRA 2019) and the seed
# ranges that dln/worlds/generator/ expands into scenarios.
#
#   obstacles      number of geometric obstacles (0.5-0.75 m boxes and cylinders)
#   static_people  number of standing people (groups of 1-3)
#   moving_people  number of walking people whose routes cross the robot's route
#   train / test   number of scenarios of each split (Table I's counts); scenario i of a
#                  split has seed = first_seed + i
#   val            number of validation scenarios (not in the paper): closed-loop
#                  episodes drawn from the training conditions E1-E4, on which learned
#                  policies choose their epoch, checkpoint or iteration. Never trained on,
#                  never reported as a result.
#
# Train seeds are 0 .. train-1, test seeds 100000 + i (i < test) and val seeds 200000 + i
# (i < val), so no two splits share a seed (the generator refuses a file where they would;
# test/pytest/test_worlds.py checks it too). The random stream of a scenario is seeded from
# sha256("<suite>:<seed>"), so equal seeds in different suites still give different
# scenarios. Test suites are never tuned on: planners and controllers are tuned on V7
# (below), learned policies are chosen on the val splits.
# version: the generator's guarantees (docs/scenarios.md#what-the-generator-guarantees);
# version 2 (0.12) inflates obstacles and standing people by 0.7 m on the route and keeps
# walkers' crossings out of passages narrower than 2 m. Scenarios of version 1 (0.11 and
# earlier) had the same names and seeds and other contents.
version: 2
time_limit: 90.0
seeds:
  train: {first_seed: 0}
  test: {first_seed: 100000}
  val: {first_seed: 200000}
suites:
  E1: {map: foyer, obstacles: 8,  static_people: 0, moving_people: 0, train: 42,   test: 0,   val: 20}
  E2: {map: foyer, obstacles: 12, static_people: 0, moving_people: 0, train: 17,   test: 0,   val: 20}
  E3: {map: foyer, obstacles: 6,  static_people: 3, moving_people: 2, train: 23,   test: 0,   val: 20}
  E4: {map: foyer, obstacles: 3,  static_people: 2, moving_people: 3, train: 1364, test: 100, val: 20}
  E5: {map: foyer, obstacles: 1,  static_people: 1, moving_people: 1, train: 0,    test: 100, val: 0}
  E6: {map: foyer, obstacles: 8,  static_people: 3, moving_people: 3, train: 0,    test: 50,  val: 0}
  E7: {map: lab,   obstacles: 8,  static_people: 3, moving_people: 3, train: 0,    test: 50,  val: 0}

# Not in the paper: training-only suites whose scenarios are the base suite's (same counts
# and map, their own seeds) with the robot starting 0.08-0.4 m from an obstacle, facing it
# (within 1.2 rad). Learned policies that drift into obstacles end up in such states and
# the expert's demonstrations never visit them; these show the way out. scripts/collect
# --suites R4 runs them with the expert. A recovery suite has no val split of its own.
recovery_suites:
  R4: {base: E4, train: 400, test: 0}

# Not in the paper: validation-only suites. V7 has E7's counts on the office map, a
# building that is neither a test map (lab) nor the training foyer. Planners and
# controllers (costmap, planner and controller parameters, the expert's and the Nav.
# Stack's settings) are tuned on V7 and nowhere else; learned policies may also use V7's
# episodes, beside the val splits of E1-E4, to choose a checkpoint. Nothing is trained on
# V7 and no result is reported on it. V6 has E6's counts on the foyer (its own seeds and
# random stream): the cluttered condition, where the learned policies stop among
# obstacles, for studying and choosing on that without looking at E6's test scenarios.
# Nothing is trained on V6 and no result is reported on it.
validation_suites:
  V6: {map: foyer,  obstacles: 8, static_people: 3, moving_people: 3, train: 0, test: 0, val: 50}
  V7: {map: office, obstacles: 8, static_people: 3, moving_people: 3, train: 0, test: 0, val: 50}

# Not in the paper: generated buildings (dln/worlds/buildings, docs/scenarios.md#generated-buildings-suite-b).
# Each building is drawn from its own seed (sha256("building:<seed>")): rooms off corridors,
# doors 0.9-1.6 m wide (the way into every room >= 1.1 m), furniture along the walls; its map
# goes beside the scenarios (maps/B_<building seed:07d>). Scenario i of a split has seed
# first_seed + i and lies in building first_seed + i // per_building, start and goal in two
# different rooms. Counts per scenario: the paper's obstacles (boxes and cylinders), standing
# groups beside the route and walking people across it, plus door_people and corridor_people
# standing in a doorway or a corridor near the route and pacing_people walking back and forth
# through a door or along a corridor near it. size: [width, height] m of every building.
# train: 100 buildings (seeds 0-99), val: 20 buildings (seeds 200000-200019); no test split.
building_suites:
  B: {size: [20.0, 15.0], per_building: 5, obstacles: 3, static_people: 2, door_people: 1, corridor_people: 1,
      moving_people: 1, pacing_people: 2, train: 500, test: 0, val: 100}

# Not in the paper: recorded crowds (dln/worlds/crowds, docs/scenarios.md#recorded-crowds).
# The pedestrians of the UCY zara01 recording (test/data/crowds_zara01.txt, Lerner,
# Chrysanthou & Lischinski 2007) walk the plaza map, shifted by offset [dx, dy] m; the robot
# crosses them from the south to the north margin or back. The seed of scenario i picks a
# window of time_limit seconds of the recording, starting on an annotated frame, inside its
# split's period (s of the recording; the periods of two splits never overlap), then start,
# goal and yaw. mode: replay walks each person along its recording exactly (blind to the
# robot), react walks it towards its recorded position of the moment with the social force
# model (it makes way). C2 is C1 with mode react: the same windows, starts and goals.
crowd_suites:
  C1: {map: plaza, recording: test/data/crowds_zara01.txt, offset: [2.3, 2.7], mode: replay, time_limit: 60.0,
       periods: {val: [0.0, 180.0], test: [180.4, 360.4]}, train: 0, test: 25, val: 25}
  C2: {base: C1, mode: react}
