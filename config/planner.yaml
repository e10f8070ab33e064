# global_planner_node's parameters (nodes/global_planner_node.cpp declares each one).
inflation_band: 1.0           # m
cost_scaling: 3.0             # 1/m
occupied_threshold: 65
unknown_is_obstacle: true
neutral_cost: 50
cost_factor: 3
start_escape_radius: 0.5      # m
num_waypoints: 10             # G (paper: 10)
waypoint_spacing: 0.5         # m (paper: 0.5)
replan_distance: 1.0          # m
subgoal_lookahead: 2.0        # m: GC's sub-goal
tf_wait: 0.5                  # wall s
map_frame: map
# robot_radius (lethal around obstacles) and goal_tolerance default to config/robot.yaml.
