# The plant's state of one lockstep step, authenticated: the ground truth the sensors measure and
# the step tick of the nodes that follow sim time (the clamp valves, the tension demand).
# header.stamp is the step's sim time, header.frame_id the deck frame (htv_deck). The plant also
# publishes the same on /clock and /sim/relative_motion (nav_msgs/Odometry) for tools; those
# standard types carry no MAC, so no node of the control path takes them.
# Its authentication (hmr_msgs/Auth: first, at a fixed place in the CDR).
hmr_msgs/Auth auth
std_msgs/Header header
# Cargo keel relative to the HTV deck [m], [m/s] (the plant's axis; the other is 0).
float64 x_m
float64 y_m
float64 velocity_x_m_s
float64 velocity_y_m_s
