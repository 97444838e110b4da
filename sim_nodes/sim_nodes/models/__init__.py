"""Pure physics models (no rclpy): excitation, lines, actuators, the 1-DOF plant, sensors."""
