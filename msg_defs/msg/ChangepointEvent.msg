# A changepoint detected by the segmenter (online BOCPD/BOCPDMS or offline MAP).
std_msgs/Header header             # stamp: time of the sample at which the change happened
uint64 sample_index                # index of that sample in the stream (0 = first sample)
float64 probability                # posterior probability that a run starts here
uint32 map_run_length              # MAP run length at detection time (samples)
string[] features                  # features that contributed to the detection
string model                       # most probable observation model of the new segment (BOCPDMS)
uint32 delay_samples               # samples between the change and its detection (0 = offline)
builtin_interfaces/Duration detection_latency   # wall/sim time between the change and its detection
string source                      # 'detector' (a causal detection), 'sensory' (final, after the
                                   # live sensory filter) or 'offline' (segment_bag)
