uint8 PLANNING=0
uint8 EXECUTING=1
uint8 SUCCEEDED=2
uint8 FAILED=3
uint8 CANCELLED=4

std_msgs/Header header
string task_id
uint8 state
# 0-based index of the sub-goal being executed.
uint32 current_subgoal
uint32 total_subgoals
# Human-readable progress or the reason for failure.
string message
# Tool-centre-point path length so far (m).
float64 path_length
# Seconds since execution started.
float64 elapsed
# The tool centre point in base_link (the executor's; zero before execution starts).
geometry_msgs/Point tool_position
