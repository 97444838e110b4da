"""Tension allocator node (Lee's active tension control): PID on the estimated relative motion,
force allocated as actuator line tensions."""
from __future__ import annotations

import sys

from hmr_msgs.msg import TensionSetpoints
from nav_msgs.msg import Odometry

from hmr.ros.node import GraphNode, main_for

from .core.build import allocator_from_params, ids

DEFAULTS = {"dt_s": 0.02, "axis": "surge", "kp_n_m": 0.0, "ki_n_m_s": 0.0, "kd_n_s_m": 0.0, "integral_limit_n": 0.0,
            "setpoint_m": 0.0, "min_tension_n": 0.0, "actuator_ids": "", "actuator_directions": [0],
            "actuator_max_tension_n": 0.0}


class AllocatorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("allocator", DEFAULTS)
        self.pid, self.allocator = allocator_from_params(self.p)
        self.ids = ids(self.p["actuator_ids"])
        self.sway = self.p["axis"] == "sway"
        self.saturated = False
        self.publisher("/allocator/tension_setpoints", TensionSetpoints)
        self.subscription("/estimator/relative_motion", Odometry, self.on_estimate)

    def on_estimate(self, msg: Odometry) -> None:
        pos, vel = msg.pose.pose.position, msg.twist.twist.linear
        x, v = (pos.y, vel.y) if self.sway else (pos.x, vel.x)
        demand = self.pid.force_n(x, v, self.p["dt_s"], self.saturated)
        alloc = self.allocator.allocate(demand)
        self.saturated = alloc.saturated
        out = TensionSetpoints(axis=self.p["axis"], force_demand_n=alloc.force_demand_n,
                               force_allocated_n=alloc.force_allocated_n, saturated=alloc.saturated,
                               actuator_ids=self.ids, tension_n=[float(t) for t in alloc.tensions_n])
        out.header.stamp = msg.header.stamp
        self.publish("/allocator/tension_setpoints", out)


def main(args: list[str] | None = None) -> None:
    main_for(AllocatorNode, args)


if __name__ == "__main__":
    main(sys.argv)
