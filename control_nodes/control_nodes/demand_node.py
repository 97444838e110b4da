"""Tension demand node (tension-tracking experiments, thesis 5.4 / 5.5): in place of Lee's
estimator and allocator, it answers each /clock with the demanded tension of the tracked actuator
on /allocator/tension_setpoints, so the actuator and valve nodes run unchanged."""

from __future__ import annotations

import sys

from hmr_msgs.msg import PlantState, TensionSetpoints

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import STR, STRS, ParamSpec

from .core.build import DEMAND_PARAMS, demand_from_params

PARAMS: ParamSpec = {"axis": STR, "actuator_ids": STRS, **DEMAND_PARAMS}


class DemandNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("tension_demand", PARAMS, managed=True)  # (not active: the minimum tension, f_min)
        p = self.p
        self.core = demand_from_params(p)
        self.ids = list(p["actuator_ids"])
        if not self.ids:
            raise ValueError("parameter actuator_ids is empty: whose tension is demanded?")
        self.publisher(T.SETPOINTS.name, TensionSetpoints)
        self.subscription(T.PLANT_STATE.name, PlantState, self.on_clock)  # (the step's authenticated tick)

    def on_clock(self, msg: PlantState) -> None:
        f = self.core.tension_n(stamp_ns(msg.header.stamp) / 1e9) if self.active else self.core.f_min_n
        out = TensionSetpoints(
            axis=self.p["axis"],
            force_demand_n=f,
            force_allocated_n=f,
            saturated=False,
            actuator_ids=self.ids,
            tension_n=[f] * len(self.ids),
        )
        out.header.stamp = msg.header.stamp
        self.publish(T.SETPOINTS.name, out)


def main(args: list[str] | None = None) -> None:
    main_for(DemandNode, args)


if __name__ == "__main__":
    main(sys.argv)
