# All lines at one instant; header.stamp is sim time.
std_msgs/Header header
LineState[] lines
