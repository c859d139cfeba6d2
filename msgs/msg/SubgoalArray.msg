# A validated plan: the ordered sub-goals for one instruction.
std_msgs/Header header
string task_id
# The instruction as the user gave it.
string instruction
# Which planner backend produced the plan (offline, deepseek-chat, ...).
string planner
Subgoal[] subgoals
