"""Tension allocator node (Lee's active tension control, and beyond): the motion controller on the
estimated relative motion, its force allocated as actuator line tensions."""

from __future__ import annotations

import sys

from hmr_msgs.msg import MotionEstimate, TensionSetpoints

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for
from hmr_runtime.params import ParamSpec

from .core.build import ALLOCATOR_PARAMS, allocator_from_params

PARAMS: ParamSpec = ALLOCATOR_PARAMS


class AllocatorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("allocator", PARAMS)
        self.pid, self.allocator = allocator_from_params(self.p)
        self.ids = list(self.p["actuator_ids"])
        self.saturated = False
        self.publisher(T.SETPOINTS.name, TensionSetpoints)
        self.subscription(T.ESTIMATOR_STATE.name, MotionEstimate, self.on_estimate)

    def on_estimate(self, msg: MotionEstimate) -> None:
        dt = self.p["dt_s"]
        demand = self.pid.force_n(
            msg.position_m, msg.velocity_m_s, dt, self.saturated, msg.acceleration_m_s2, msg.wave_force_predicted_n
        )
        alloc = self.allocator.allocate(demand, dt)
        self.saturated = alloc.saturated
        out = TensionSetpoints(
            axis=self.p["axis"],
            force_demand_n=alloc.force_demand_n,
            force_allocated_n=alloc.force_allocated_n,
            saturated=alloc.saturated,
            actuator_ids=self.ids,
            tension_n=[float(t) for t in alloc.tensions_n],
        )
        out.header.stamp = msg.header.stamp
        self.publish(T.SETPOINTS.name, out)


def main(args: list[str] | None = None) -> None:
    main_for(AllocatorNode, args)


if __name__ == "__main__":
    main(sys.argv)
