# Ground truth of the simulated world at one control tick (map frame). Published by
# sim_node for the referee and for bags; a real robot has no such topic.
Header header
string scenario                # scenario file the episode runs
uint32 episode                 # increments each time a scenario is loaded
uint64 tick                    # control ticks since the episode started
geometry_msgs/Pose robot_pose  # true 3D pose of base_link in map
geometry_msgs/Twist robot_twist # true velocity of base_link, in base_link
float64 roll                   # rad
float64 pitch                  # rad
bool tipped                    # |roll| or |pitch| beyond the tip-over threshold
bool in_contact                # robot touches a wall, obstacle or person this tick
uint32 contact_events          # rising edges of in_contact since the episode started
uint32 missed_deadlines        # lockstep ticks that timed out waiting for cmd_vel
geometry_msgs/Point goal       # the scenario's goal (z = 0)
TrackedPerson[] persons        # every person in the world, map frame
