# Status of the recorder, published periodically and on every change.
std_msgs/Header header
bool recording
string bag_path
string task
string demo_id
uint64 messages                    # messages written in the current recording
uint64 dropped                     # messages lost (gaps in the publishers' sequences)
float64 duration                   # seconds recorded
string error                       # last error (disk full, unwritable path, ...), empty if none
string[] lost_topics               # topics that lost messages in the current recording
uint64[] lost_counts               # per topic, same order as lost_topics: sequence gaps
                                   # (publisher history, transport), the recorder's full queue,
                                   # and, once stopped, samples the publisher skipped
