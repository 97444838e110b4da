"""Clamp valve node (one per side of the cargo): commands the control-valve diameter of that side's
damping devices, one command per step of sim time. It answers step k once both the /clock of k
and the supervisor's status of k have arrived (whatever their order, so lockstep runs repeat
exactly). Fail-safe, closed and latched: on a faulted supervisor status, and when the supervisor's
publisher is gone or, on this host, its process has ended (then it answers /clock alone)."""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hmr_msgs.msg import ClampCommand, PlantState
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns, to_stamp
from hmr_runtime.params import STR, ParamSpec

from .core.build import CLAMP_VALVE_PARAMS, clamp_valve_from_params

PARAMS: ParamSpec = {"side_id": STR, **CLAMP_VALVE_PARAMS}
STATUS_TOPIC = T.SUPERVISOR_STATUS.name
(SUPERVISOR,) = T.contract_for(STATUS_TOPIC).publisher  # (its node name: one per run)


class ClampValveNode(GraphNode):
    def __init__(self) -> None:
        # managed (hmr_runtime.lifecycle): not active, its valves are commanded closed (not latched)
        super().__init__("clamp_valve", PARAMS, managed=True)  # the launcher remaps the name to clamp_valve_<side>
        self.side = self.p["side_id"]
        if not self.side:
            raise ValueError("parameter side_id is empty: which side's clamp valves is this?")
        self.core = clamp_valve_from_params(self.p)
        self.topic = T.clamp_command(self.side).name
        self.publisher(self.topic, ClampCommand)
        self.join = self.stamp_join(["clock", "status"])  # a step: its /clock and the supervisor's status (faulted?)
        self.supervisor_lost = False
        self.peers = self.watch_peer_processes()
        self.subscription(T.PLANT_STATE.name, PlantState, self.on_clock)  # (the step's authenticated tick)
        self.subscription(STATUS_TOPIC, DiagnosticArray, self.on_status)
        self.create_timer(0.2, self._watch_supervisor, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def on_clock(self, msg: PlantState) -> None:
        self._fire(self.join.put("clock", stamp_ns(msg.header.stamp), True))

    def on_status(self, msg: DiagnosticArray) -> None:
        faulted = any(s.level >= DiagnosticStatus.ERROR for s in msg.status)
        if faulted and not self.core.fail_safe:
            self.get_logger().error(f"supervisor fault ({'; '.join(s.message for s in msg.status)}): valves closed")
        if faulted:
            self.core.trip()  # at once: the fault is latched whatever happens to this step's /clock
        self._fire(self.join.put("status", stamp_ns(msg.header.stamp), faulted))

    def _watch_supervisor(self) -> None:
        if not self.ready or self.supervisor_lost:
            return
        if self._subs[STATUS_TOPIC].get_publisher_count() == 0 or self.peers.gone(SUPERVISOR):
            self.supervisor_lost = True
            self.core.trip()
            self.get_logger().error(
                "supervisor gone (its publisher left the graph or its process ended): valves closed; "
                "answering /clock alone"
            )
            self._fire(self.join.require(["clock"]))

    def _fire(self, steps: list[tuple[int, dict[str, bool]]]) -> None:
        for ns, v in steps:
            if v.get("status", False):
                self.core.trip()
            out = ClampCommand(
                side_id=self.side,
                control_valve_diameter_m=self.core.diameter_m(ns / 1e9) if self.active else 0.0,
                fail_safe=self.core.fail_safe,
            )
            out.header.stamp = to_stamp(ns)
            self.publish(self.topic, out)


def main(args: list[str] | None = None) -> None:
    main_for(ClampValveNode, args)


if __name__ == "__main__":
    main(sys.argv)
