# A closed segment of a demonstration: one skill candidate.
builtin_interfaces/Time start
builtin_interfaces/Time end
uint64 start_index                 # first sample (inclusive)
uint64 end_index                   # last sample (exclusive)
string label                       # skill or phase label ("segment_3", "grasp", ...)
string model                       # most probable observation model (BOCPDMS), empty for BOCPD
