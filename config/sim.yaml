# sim_node's parameters (nodes/sim_params.hpp declares each one with its doc and bounds).
# A private ROS parameter of the same name overrides a value here; an unknown name or a
# wrong type stops the node with one line naming this file (or the node) and the key.
# The robot's footprint, limits and goal tolerance come from config/robot.yaml.
lockstep: true                # each tick waits for the controller's cmd_vel
lockstep_timeout: 1.0         # wall s before a missed deadline (the last command is kept)
wait_for_controller: true     # no tick before a cmd_vel publisher exists
controller_settle_time: 0.3   # wall s after the controller appears
min_state_subscribers: 0      # also wait for this many subscribers of sim/state and scan
rate_factor: 1.0              # free-running: sim seconds per wall second
tracking_radius: 10.0         # m: people within it are published on tracked_persons
clock_start: 1.0              # s: ROS time of the first tick (0 means "unset" to ROS)
on_episode_end: continue      # continue | exit | pause
start_paused: false           # no tick before the first sim/load_scenario
control_period: 0.1           # s: one tick
physics_dt: 0.01              # s: ODE step
map_frame: map
odom_frame: odom
base_frame: base_link
laser_frame: laser
lidar:                        # a SICK LMS class 2-D lidar
  beams: 1080
  fov: 4.71238898038469       # rad (270 deg)
  range_min: 0.05             # m
  range_max: 25.0             # m
  noise_stddev: 0.0           # m
  dropout_probability: 0.0
odom:
  linear_noise_stddev: 0.0    # m/s
  angular_noise_stddev: 0.0   # rad/s
