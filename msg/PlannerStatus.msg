# State of the global planner, published (latched) on global_plan/status when it changes.
uint8 IDLE=0          # no goal yet
uint8 PLANNING=1      # a goal arrived; planning at the next odometry message
uint8 FOLLOWING=2     # a path exists; G and the sub-goal are published for every odom
uint8 GOAL_REACHED=3  # the robot is within goal_tolerance of the goal
uint8 FAILED=4        # no path: reason says why (start in obstacle, goal unreachable, goal outside map)
Header header
uint8 state
string reason
geometry_msgs/Point goal
float64 path_length   # m, of the current global plan
uint32 plans          # number of plans computed for this goal (1 + replans)
