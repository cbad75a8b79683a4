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
