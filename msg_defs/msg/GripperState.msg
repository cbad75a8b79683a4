# State of one gripper, as the simulation (or a robot driver) measures it.
std_msgs/Header header
string hand                        # "right" or "left"
float64 opening                    # distance between the fingers (m)
float64 command                    # last command, 0 = open, 1 = closed
bool in_contact                    # a finger touches an object
float64 grip_force                 # normal force of the fingers on objects (N)
