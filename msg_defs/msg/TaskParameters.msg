# Parameters of a task instance: where the object is and where it should go (world frame).
geometry_msgs/Pose object_pose
geometry_msgs/Pose goal_pose
