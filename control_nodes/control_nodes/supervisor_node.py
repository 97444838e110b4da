"""Clamp supervisor node: watches the damper states and publishes /supervisor/status
(diagnostic_msgs/DiagnosticArray, one status, level ERROR once faulted) for every step; the clamp
valve nodes go to their fail-safe (closed) on a fault. In real time the same status is also on
/diagnostics, beside every node's deadline statistics. The pure logic is core/supervisor.py."""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hmr_msgs.msg import DamperStateArray

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import ParamSpec

from .core.build import SUPERVISOR_PARAMS, supervisor_from_params
from .core.supervisor import ClampSupervisor

PARAMS: ParamSpec = SUPERVISOR_PARAMS
STATUS_TOPIC = T.SUPERVISOR_STATUS.name
STATUS_NAME = "clamp_supervisor"


def status_message(sup: ClampSupervisor, stamp) -> DiagnosticArray:
    out = DiagnosticArray()
    out.header.stamp = stamp
    st = DiagnosticStatus(
        name=STATUS_NAME,
        hardware_id="clamping",
        level=DiagnosticStatus.ERROR if sup.fault else DiagnosticStatus.OK,
        message=sup.reason if sup.fault else "ok",
    )
    if sup.fault:
        st.values = [KeyValue(key="fault_time_s", value=f"{sup.fault_time_s:.6f}")]
    out.status = [st]
    return out


class SupervisorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("supervisor", PARAMS, managed=True)  # (armed; it judges, inactive too)
        self.core = supervisor_from_params(self.p)
        self.publisher(STATUS_TOPIC, DiagnosticArray)
        self.subscription(T.DAMPER_STATES.name, DamperStateArray, self.on_dampers)
        # real time: its status joins its deadline statistics on /diagnostics (1 Hz, and recorded)
        self.diagnostic_sources.append(lambda: list(status_message(self.core, self._diag_stamp).status))

    def on_dampers(self, msg: DamperStateArray) -> None:
        was = self.core.fault
        self.core.check(
            stamp_ns(msg.header.stamp) / 1e9,
            [(d.device_id, d.p1_pa, d.p2_pa, d.piston_position_m, d.device_force_n) for d in msg.dampers],
        )
        if self.core.fault and not was:
            self.get_logger().error(
                f"FAULT at t = {self.core.fault_time_s:.2f} s: {self.core.reason}; clamp valves to fail-safe (closed)"
            )
        self.publish(STATUS_TOPIC, status_message(self.core, msg.header.stamp))


def main(args: list[str] | None = None) -> None:
    main_for(SupervisorNode, args)


if __name__ == "__main__":
    main(sys.argv)
