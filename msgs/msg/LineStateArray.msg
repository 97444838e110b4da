# All lines at one instant; header.stamp is sim time.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
LineState[] lines
