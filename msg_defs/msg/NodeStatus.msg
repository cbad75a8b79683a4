# Health of one lfd_ros node.
std_msgs/Header header
string node
string version
string state                       # "ok", "warn", "error"
string message
