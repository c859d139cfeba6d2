# Joint velocity command for the arm. name and velocity have equal length.
std_msgs/Header header
string[] name
# rad/s
float64[] velocity
