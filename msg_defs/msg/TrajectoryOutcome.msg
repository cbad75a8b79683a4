# How a JointTrajectory on /lfd/joint_trajectory ended (sim_bridge, JTC's goal constraints):
# published on /lfd/joint_trajectory/outcome once per finished trajectory.
std_msgs/Header header             # stamp: sim time when judged
bool arrived                       # every joint with a goal tolerance > 0 within it by goal_time
string message
float64 end_time                   # s (sim), the trajectory's end
string[] joint_names
float64[] position_errors          # |measured - last point| per joint (rad or m)
float64[] goal_tolerances          # constraints.<joint>.goal (0: not checked)
