# deep_nav_node's parameters (nodes/deep_nav_node's param_table declares each one). Private
# ROS parameters override these (e.g. _method:=gc); an unknown name or a wrong type stops the
# node with one line naming this file (or the node) and the key. max_linear_speed and
# max_angular_speed default to config/robot.yaml's limits.
max_input_age: 0.5        # s: a scan (free-running) or input older than this stops the robot
goal_stop_distance: 0.4   # m: (0, 0) this close to the goal, inside robot.yaml's goal_tolerance
map_frame: map
tf_wait: 1.0              # wall s to wait for map -> odom at a stamp
threads: 1                # torch threads of the policy
watchdog_rate: 50.0       # Hz, free-running only
recovery: false           # true: pinned against an obstacle, back up and turn to the plan (decision 0028)
publish_stamped: false    # also cmd_vel/stamped (TwistStamped, the tick's stamp), for dagger_mux_node
marker_period: 0.5        # s of stamps between deep_nav/markers messages
