std_msgs/Header header
ActuatorState[] actuators
