"""The numbers of the recorded-crowd suites (docs/scenarios.md#recorded-crowds), plaza map metres."""
from dln.worlds.generator.constants import RECORDED_MODES as MODES  # noqa: F401  (replay, react)
# Where the robot starts and ends: x range and the south and north bands of y (m). The recorded
# people walk mostly east-west along y about 5-11 m, so every start-goal line crosses them.
ROBOT_X = (3.0, 17.0)
SOUTH_BAND = (1.0, 3.5)
NORTH_BAND = (12.5, 16.2)
MIN_START_GOAL = 9.0      # m, straight line
START_CLEAR = 1.5         # m, start to every person there at t = 0
START_CLEAR_EARLY = 1.0   # m, start to every person there in the first START_EARLY s (replayed people do not stop)
START_EARLY = 3.0         # s
GOAL_CLEAR = 1.0          # m, goal to every person there at t = 0
DRAWS = 200               # start/goal draws in a window before the next window is drawn
WINDOWS = 8               # windows drawn before a seed counts as impossible
STEP_DIGITS = 3           # times and positions are rounded to 1 ms and 1 mm
