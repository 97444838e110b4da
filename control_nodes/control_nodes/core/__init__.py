"""Pure control cores (numpy/filterpy, no rclpy). They never import simulator code."""
