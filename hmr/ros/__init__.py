"""ROS 2 plumbing shared by every hmr node: DDS environment, QoS, the start gate, lockstep helpers."""
