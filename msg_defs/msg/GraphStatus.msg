# Health of the lfd_ros graph, as seen by the monitor.
std_msgs/Header header
string version
string rmw_implementation
string distro
NodeStatus[] nodes
TopicRate[] topics                 # the sensor topics of the rate_topics parameter
