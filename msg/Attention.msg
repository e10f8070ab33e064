# Attention coefficients of the deep local planner (a_*) and velocity controller (b_*).
Header header
float32 a_g   # global plan G
float32 a_r   # lidar ranges
float32 a_h   # people history
float32 a_o   # odometry
float32 b_l   # local plan L
float32 b_r   # lidar ranges
float32 b_g   # global plan G
