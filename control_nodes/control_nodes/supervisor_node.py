"""Clamp supervisor node (issue 11 item 4): the clamping system's supervisor over the damper states
(core/supervisor.py: its monitors, and the supervisors' state machine NORMAL -> DEGRADED ->
NORMAL, -> FAIL_SAFE latched), published every step on /supervisor/status (diagnostic_msgs, one
status: OK / WARN / ERROR; control_nodes.status) and on /diagnostics (lockstep: on each change of
state and once a second of sim time; real time: beside every node's deadline statistics). The
clamp valve nodes close (latched) on its first fail-safe status."""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
from hmr_msgs.msg import DamperStateArray

from hmr_runtime import topics as T
from hmr_runtime.link_faults import max_age_ns
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import FLOAT, ParamSpec

from .core.build import SUPERVISOR_PARAMS, supervisor_from_params
from .core.supervisor import ClampSupervisor
from .status import NodeWatch, publish_state, supervisor_status

PARAMS: ParamSpec = {**SUPERVISOR_PARAMS, "dt_s": FLOAT}
STATUS_TOPIC = T.SUPERVISOR_STATUS.name
STATUS_NAME = "clamp_supervisor"


def status_message(sup: ClampSupervisor, stamp) -> DiagnosticArray:
    return supervisor_status(sup.supervisor, STATUS_NAME, "clamping", "clamping", stamp)


class SupervisorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("supervisor", PARAMS, managed=True)  # (armed; it judges, inactive too)
        # (the damper states watched for age, as the nodes' own guard: hmr_runtime.link_faults)
        self.core = supervisor_from_params(self.p, (T.DAMPER_STATES.name,), max_age_ns(self.p["dt_s"]) / 1e9)
        self.publisher(STATUS_TOPIC, DiagnosticArray)
        self.subscription(T.DAMPER_STATES.name, DamperStateArray, self.on_dampers)
        self.watched = NodeWatch(self, self.p["watched_nodes"])  # (the other nodes: deadlines, lifecycle)
        # real time: its status joins its deadline statistics on /diagnostics (1 Hz, and recorded)
        self.diagnostic_sources.append(lambda: list(status_message(self.core, self._diag_stamp).status))
        self.to_diagnostics = self.sim_diagnostics()  # (lockstep: its status on /diagnostics too)

    def on_dampers(self, msg: DamperStateArray) -> None:
        was = self.core.state
        self.core.supervisor.take(stamp_ns(msg.header.stamp) / 1e9, self.watched.readings())
        self.core.check(
            stamp_ns(msg.header.stamp) / 1e9,
            [(d.device_id, d.p1_pa, d.p2_pa, d.piston_position_m, d.device_force_n) for d in msg.dampers],
            {T.DAMPER_STATES.name: self.input_age_s(T.DAMPER_STATES.name)},
        )
        t_s, status = stamp_ns(msg.header.stamp) / 1e9, status_message(self.core, msg.header.stamp)
        publish_state(self, self.to_diagnostics, was, self.core.supervisor, t_s, status,
                      "; clamp valves to fail-safe (closed)")  # fmt: skip


def main(args: list[str] | None = None) -> None:
    main_for(SupervisorNode, args)


if __name__ == "__main__":
    main(sys.argv)
