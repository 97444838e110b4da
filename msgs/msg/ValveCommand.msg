# Command from an actuator controller to its valve. header.stamp is sim time.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
string valve_id
# Signed opening demand, as a fraction of the valve's full opening in [-1, 1]:
# positive connects the actuator chamber to supply (tension rises), negative to return.
float64 command
