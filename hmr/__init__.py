"""hmr: ROS 2 prototype of relative horizontal motion reduction systems for float-over/float-off
of heavy floating cargo onto a semi-submersible HTV (after van Beelen 2016, Lee 2012)."""

__version__ = "0.1.0"
