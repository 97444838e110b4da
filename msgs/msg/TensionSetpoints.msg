# Output of the tension allocator (Lee's active tension control): the force the PID asks for and
# the line tensions allocated to the actuators to produce it. header.stamp is sim time.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
# Axis the controller acts on: "surge" or "sway".
string axis
# Force demanded by the controller along the axis [N] (positive toward +axis).
float64 force_demand_n
# Force the allocated tensions actually give along the axis [N] (differs when saturated).
float64 force_allocated_n
# True when a tension limit clipped the allocation.
bool saturated
# One entry per actuator, same order in both arrays.
string[] actuator_ids
float64[] tension_n
