# One control tick under closed-loop imitation (DAgger): the learner's and the privileged
# expert's answers to the same tick, and whose answer was executed. Published by
# dagger_mux_node on dagger/label, recorded in the episode bag; the dataset builder takes
# the expert's (v, w) as the tick's command label.
uint8 LEARNER=0
uint8 EXPERT=1
Header header          # stamp: the tick (the scan and odometry stamp both controllers answered)
float64 learner_v      # m/s
float64 learner_w      # rad/s
float64 expert_v       # m/s
float64 expert_w       # rad/s
float64 robot_v        # m/s, the robot's measured forward speed at the tick (odom); NaN before the first odom
uint8 driver           # LEARNER or EXPERT: whose command went to cmd_vel
string reason          # why the expert drives: "mixing" (beta), "stalled", "pinned", "" when the learner drives
