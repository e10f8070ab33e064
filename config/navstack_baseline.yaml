# The Nav. Stack baseline's DWA (keys are navstack_node's ~baseline/NAME). Keys not listed
# keep DwaConfig's defaults (src/navstack/include/dln/navstack/dwa.hpp).
sim_time: 2.0                 # s
v_samples: 8
w_samples: 21
path_weight: 0.6
goal_weight: 1.0
obstacle_weight: 0.4
social_weight: 6.0
speed_weight: 0.3
lookahead: 3.0                # m
goal_stop_distance: 0.3       # m: (0, 0) this close to the path's end, inside robot.yaml's goal_tolerance
# max_linear_speed / max_angular_speed default to config/robot.yaml's speed limits.
replan_on_cut_off: false       # the DWA re-plans only when stuck; the global planner owns the route (decision 0030)
social_patience: 8.0          # s without progress before the social relief (decision 0031)
social_relief: 0.2
progress_timeout: 15.0        # s without progress -> re-plan + recovery
