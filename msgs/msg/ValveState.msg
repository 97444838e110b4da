# What a valve (driver + spool) reports back. header.stamp is the sim time of the command step.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
string valve_id
# Last command received, fraction of full opening [-1, 1].
float64 command
# Spool opening actually held over the next step, fraction of full opening [-1, 1].
float64 opening
# True when the valve went to its fail-safe (closed) state, e.g. on a stale command stream.
bool fail_safe
