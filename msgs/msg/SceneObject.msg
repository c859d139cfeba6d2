string KIND_BLOCK="block"
string KIND_BIN="bin"
string KIND_OBSTACLE="obstacle"
string KIND_TABLE="table"

string id
# block | bin | obstacle | table
string kind
# Lower-case English colour name (red, blue, ...); empty when it has none.
string color
# Centre of the object in the base frame.
geometry_msgs/Pose pose
# Full extents (m).
geometry_msgs/Vector3 size
