# One step of a decomposed pick-and-place task.

string MOVE_CART="move_cart"
string CLOSE_GRIPPER="close_gripper"
string OPEN_GRIPPER="open_gripper"
string MOVE_HOME="move_home"

# move_cart | close_gripper | open_gripper | move_home
string action_type
# What the step is about, in words ("red block", "above blue bin").
string target_description
# Tool-centre-point target in the base frame (m); used by move_cart.
geometry_msgs/Point position
# Success radius around position (m).
float64 tolerance
# Fraction of the joint velocity limits to use, 0..1.
float64 speed_scale
