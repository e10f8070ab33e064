# navstack_node's parameters: the node, its layered costmap and the social layer
# (nodes/navstack_params.hpp declares each one). The two DWA settings are in
# navstack_baseline.yaml and navstack_expert.yaml. Private ROS parameters override these
# (e.g. _mode:=expert, _expert/social_weight:=9); unknown names or wrong types stop the node.
mode: baseline                # baseline (the Nav. Stack) | expert (the privileged demonstrator)
tf_wait: 0.5                  # wall s to wait for map -> odom at a tick's stamp
costmap_publish_every: 10     # ticks between navstack/costmap messages (0: never)
publish_stamped: false        # also cmd_vel/stamped (TwistStamped, the tick's stamp), for dagger_mux_node
map_frame: map
costmap:
  window_size: 10.0           # m: side of the rolling window
  obstacle_range: 5.0         # m: lidar hits closer than this are marked
  raytrace_range: 6.0         # m: rays clear free space up to this
  inflation_radius: 1.0       # m
  cost_scaling: 5.0           # 1/m
social:                       # proxemic layer (asymmetric Gaussians, Lu et al.)
  amplitude: 77.0
  sigma_side: 0.6             # m
  sigma_rear: 0.6             # m
  sigma_front: 0.6            # m
  velocity_factor: 2.0        # s/m
# costmap/lethal_radius defaults to config/robot.yaml's circumscribed radius.
