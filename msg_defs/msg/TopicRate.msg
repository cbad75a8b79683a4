# The rate of one sensor topic, from the monitor's last check window (duty-cycled: the monitor
# subscribes for a short window every few seconds and holds no subscription in between).
string topic
float64 expected_hz
float64 achieved_hz                # the last window's rate; NaN: never measured
string state                       # "ok", "warn", "error", "stale" (nothing to judge yet)
string message
builtin_interfaces/Time checked    # when the last window ended (0: never)
float64 age                        # s since that window ended, at the status' stamp (NaN: never)
uint32 publishers                  # publishers of the topic in the graph now
