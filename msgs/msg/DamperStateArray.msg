# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
DamperState[] dampers
