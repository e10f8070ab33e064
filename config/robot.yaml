# The robot: one description, read by the simulator, the Nav. Stack and the expert, the
# global planner, the scenario generator and the deep navigation node. The C++ side compiles
# it into build/gen/include/dln/robot_description.hpp (scripts/setup rebuilds on a change);
# the Python side reads it with dln.robot. Every key is required; units are SI.
footprint_length: 0.70       # m, the base's box along base_link x (forward)
footprint_width: 0.56        # m, along base_link y
height: 1.20                 # m, the body box's height
circumscribed_radius: 0.45   # m, >= hypot(length, width) / 2 = 0.448: planners' and generator's robot radius
laser_x: 0.25                # m, the lidar's position in base_link (front of the base, facing forward)
laser_z: 0.30                # m, the scan plane's height above the floor
max_linear_speed: 0.6        # m/s, |v| limit (the simulator clamps, the controllers sample within it)
max_angular_speed: 1.2       # rad/s, |w| limit
max_linear_accel: 1.0        # m/s^2
max_angular_accel: 2.5       # rad/s^2
goal_tolerance: 0.5          # m: an episode has reached its goal within this distance (the referee's RG)
