# One learned skill (a DMP) of a task.
string name                        # unique in the library, e.g. "stick_grasp/02_grasp"
string task
uint32 index                       # position in the task
string space                       # "joint" or "cartesian"
string[] dimensions                # joint names, or x y z qw qx qy qz
string frame                       # task frame its goal follows: "world", "object" or "goal"
uint32 n_basis
float64 duration                   # mean demonstrated duration (s)
float64 gripper_start              # gripper command at the start and end of the skill
float64 gripper_end
uint32 n_demonstrations
