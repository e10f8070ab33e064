# One tracked person. Pose and twist are expressed in the frame of the enclosing
# TrackedPersons header (odom for the simulator and the tracker adapter).
uint32 id
bool is_static                 # true when the person is standing still by design (sim only; trackers leave false)
geometry_msgs/Pose pose
geometry_msgs/Twist twist
