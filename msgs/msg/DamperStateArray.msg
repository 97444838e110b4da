std_msgs/Header header
DamperState[] dampers
