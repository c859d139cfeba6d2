std_msgs/Header header
# true closes (grasps), false opens (releases).
bool close
# N; 0 means the gripper's default.
float64 max_effort
