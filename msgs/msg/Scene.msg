# Everything on the table, in the base frame.
std_msgs/Header header
SceneObject[] objects
