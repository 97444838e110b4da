"""Recording and replay: rosbag2-compatible MCAP bags without rosbag2."""
