"""Tension allocator node (Lee's active tension control, and beyond): the motion controller on the
estimated relative motion, its force allocated as actuator line tensions.

Supervised (the line tension supervisor's /supervisor/status): the estimate of step k is joined
with the status of step k-1 (a lockstep run repeats exactly); from the first FAIL_SAFE status, or
once the supervisor is lost, it holds the pretension - every actuator at allocator.min_tension_kn,
the controller no longer stepped (latched, as the valves are)."""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hmr_msgs.msg import MotionEstimate, TensionSetpoints

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import BOOL, STR, ParamSpec

from .core.build import ALLOCATOR_PARAMS, allocator_from_params

PARAMS: ParamSpec = {**ALLOCATOR_PARAMS, "supervised": BOOL, "mode": STR}
STATUS_TOPIC = T.SUPERVISOR_STATUS.name
(SUPERVISOR,) = T.contract_for(STATUS_TOPIC).publisher


class AllocatorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("allocator", PARAMS, managed=True)  # (not active: the pretension, as held)
        self.pid, self.allocator = allocator_from_params(self.p)
        self.ids = list(self.p["actuator_ids"])
        self.saturated = False
        self.publisher(T.SETPOINTS.name, TensionSetpoints)
        self.subscription(T.ESTIMATOR_STATE.name, MotionEstimate, self.on_estimate)
        self.holding = False  # (fail-safe: the pretension held)
        self.join = None
        if self.p["supervised"]:
            self.dt_ns = int(round(self.p["dt_s"] * 1e9))
            if self.p["mode"] != "realtime":  # (lockstep: exactly repeatable; real time: the latest status)
                self.join = self.stamp_join(["estimate", "status"])
                self.join.put("status", 0, False)  # (step 0: no status judged before it)
            self.supervisor_lost = False
            self.subscription(STATUS_TOPIC, DiagnosticArray, self.on_status)
            self.on_publisher_lost(STATUS_TOPIC, SUPERVISOR, self._supervisor_gone)

    def on_lifecycle(self, label: str, goal: int) -> str | None:
        if label == "activate":  # a fresh controller (no integral, no rate memory, not saturated from before)
            self.pid, self.allocator = allocator_from_params(self.p)
            self.saturated = False
        return None

    def on_estimate(self, msg: MotionEstimate) -> None:
        if self.join is None:
            self._step(msg)
        else:
            self._fire(self.join.put("estimate", stamp_ns(msg.header.stamp), msg))

    def on_status(self, msg: DiagnosticArray) -> None:
        faulted = any(s.level >= DiagnosticStatus.ERROR for s in msg.status)
        if self.join is None:
            if faulted:
                self._hold("supervisor fail-safe")
            return
        self._fire(self.join.put("status", stamp_ns(msg.header.stamp) + self.dt_ns, faulted))

    def _supervisor_gone(self) -> None:
        self.supervisor_lost = True
        self._hold("supervisor gone (its publisher left the graph or its process ended)")
        if self.join is not None:
            self._fire(self.join.require(["estimate"]))

    def _fire(self, steps: list[tuple[int, dict[str, Any]]]) -> None:
        for _, v in steps:
            if v.get("status"):
                self._hold("supervisor fail-safe")
            self._step(v["estimate"])

    def _hold(self, why: str) -> None:
        if not self.holding:
            self.get_logger().error(f"{why}: holding the pretension setpoints")
        self.holding = True

    def _step(self, msg: MotionEstimate) -> None:
        dt = self.p["dt_s"]
        if self.holding or not self.active:
            alloc = self.allocator.pretension()
        else:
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
