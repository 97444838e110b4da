"""Clamp valve node (one per side of the cargo): commands the control-valve diameter of that side's
damping devices, one command per step of sim time (it answers each /clock)."""
from __future__ import annotations

import sys

from hmr_msgs.msg import ClampCommand
from rosgraph_msgs.msg import Clock

from hmr.ros.node import GraphNode, main_for, stamp_ns

from .core.clamp_valve import ClampValveController

DEFAULTS = {"side_id": "", "open_diameter_m": 0.05, "close_start_s": 100.0, "close_end_s": 700.0}


class ClampValveNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("clamp_valve", DEFAULTS)  # the launcher remaps the name to clamp_valve_<side>
        self.side = self.p["side_id"]
        if not self.side:
            raise ValueError("parameter side_id is empty: which side's clamp valves is this?")
        self.core = ClampValveController(float(self.p["open_diameter_m"]), float(self.p["close_start_s"]), float(self.p["close_end_s"]))
        self.topic = f"/clamp_valves/{self.side}/command"
        self.publisher(self.topic, ClampCommand)
        self.subscription("/clock", Clock, self.on_clock)

    def on_clock(self, msg: Clock) -> None:
        out = ClampCommand(side_id=self.side, control_valve_diameter_m=self.core.diameter_m(stamp_ns(msg.clock) / 1e9),
                           fail_safe=self.core.fail_safe)
        out.header.stamp = msg.clock
        self.publish(self.topic, out)


def main(args: list[str] | None = None) -> None:
    main_for(ClampValveNode, args)


if __name__ == "__main__":
    main(sys.argv)
