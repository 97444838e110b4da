# Command of a clamp valve node to the control valves of its side's damping devices.
# header.stamp is the sim time of the step it is for.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
string side_id
# Control-valve diameter [m]: 0 is closed (the clamp stiff), 0.05 fully open.
float64 control_valve_diameter_m
# True when the node has gone to its fail-safe state (closed).
bool fail_safe
