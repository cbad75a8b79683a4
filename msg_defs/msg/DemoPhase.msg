# Ground-truth phase of a (scripted) demonstration, for scoring segmentations.
std_msgs/Header header
string demo_id
uint32 index                       # phase index in the task, from 0
string phase                       # phase name ("approach", "grasp", ...)
