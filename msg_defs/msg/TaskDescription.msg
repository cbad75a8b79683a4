# A task of the library: ordered skills plus the features that mattered.
string name
string robot
SkillDescription[] skills
string[] features
uint32 n_demonstrations
builtin_interfaces/Time learned_at
