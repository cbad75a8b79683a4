# Outcome of one demonstration or one execution.
std_msgs/Header header
string demo_id
bool success
string message
TaskParameters parameters
float64 max_lift                   # highest lift of the object during transport (m)
float64 place_error                # distance of the released object to the goal (m)
