# global_planner_node's parameters (nodes/global_planner_node.cpp declares each one).
inflation_band: 1.0           # m
cost_scaling: 3.0             # 1/m
occupied_threshold: 65
unknown_is_obstacle: true
neutral_cost: 50
cost_factor: 3
goal_heuristic: true          # A* bounded by the static map's cost-to-go (false: Dijkstra)
start_escape_radius: 0.5      # m
num_waypoints: 10             # G (paper: 10)
waypoint_spacing: 0.5         # m (paper: 0.5)
replan_distance: 1.0          # m
subgoal_lookahead: 2.0        # m: GC's sub-goal
tf_wait: 0.5                  # wall s
map_frame: map
# robot_radius (lethal around obstacles) and goal_tolerance default to config/robot.yaml.
# The obstacle layer (docs/planner.md): lidar hits mark the global cost grid and the
# planner replans around them. false: the paper's plan once on the static map.
obstacle_layer: true
mark_range: 5.0               # m
clear_range: 6.0              # m
static_margin: 0.1            # m
person_radius: 0.6            # m
persistence: 0.0              # s (0: marks go only when rays cross them)
beam_stride: 2
block_skip: 0.5               # m
replan_interval: 1.0          # s
progress_timeout: 15.0        # s (0: never)
progress_distance: 0.5        # m
