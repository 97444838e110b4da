"""Standard system supervisor node (issue 11 item 4: a supervisor for every system). The lines and
winches are passive - nothing to switch - so this one watches and reports: the relative motion
against 0.15 m, the estimator's refusals, the position sensor's heartbeat (and whether it is
frozen) and the age of its inputs
(core/system_supervisor.py: StandardWatch, the supervisors' state machine NORMAL -> DEGRADED ->
NORMAL, -> FAIL_SAFE latched), published every step on /supervisor/status (diagnostic_msgs, one
status `standard_supervisor`: OK / WARN / ERROR) and on /diagnostics (lockstep: on each change of
state and once a second of sim time; real time: beside every node's deadline statistics).

Step k is judged once its position sample (/sensors/relative_position: a frozen sensor repeats
it) and the estimator's state of step k (/estimator/state: the estimate, and whether the sample
was used or refused) are in (a stamp join). Its FAIL_SAFE is an alarm: no node acts on it
(FAIL_SAFE_ACTIONS["standard"]), and its loss stops nothing (the run goes on, the summary says
LOST)."""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from hmr_msgs.msg import MotionEstimate, PositionMeasurement

from hmr_runtime import topics as T
from hmr_runtime.link_faults import max_age_ns
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import FLOAT, INT, STRS, ParamSpec

from .core.system_supervisor import StandardWatch, SystemSupervisor, node_limits, standard_limits
from .status import NodeWatch, publish_state, supervisor_status

STATUS_TOPIC = T.SUPERVISOR_STATUS.name
STATUS_NAME = "standard_supervisor"
PARAMS: ParamSpec = {
    "dt_s": FLOAT,
    "motion_limit_m": FLOAT,
    "refusals_in_a_row": INT,
    "position_timeout_s": FLOAT,
    "recover_s": FLOAT,
    "position_frozen_repeats": INT,  # the same position sample this many more times in a row: frozen (0: off)
    "watched_nodes": STRS,  # the graph's other nodes it watches (deadlines in real time, lifecycle)
    "watched_loss_tolerated": STRS,  # ... those whose loss is a designed fail-safe (silent: degraded, not a fault)
}
INPUTS = (T.MEAS_POSITION.name, T.ESTIMATOR_STATE.name)


def watch_from_params(p: dict[str, Any]) -> StandardWatch:
    limits, beats = standard_limits(
        motion_limit_m=p["motion_limit_m"],
        refusals_in_a_row=p["refusals_in_a_row"],
        position_timeout_s=p["position_timeout_s"],
        input_topics=INPUTS,
        max_input_age_s=max_age_ns(p["dt_s"]) / 1e9,  # (as the nodes' own guard)
        position_frozen_repeats=p["position_frozen_repeats"],
    )
    limits += node_limits(p["watched_nodes"], p["watched_loss_tolerated"])
    return StandardWatch(SystemSupervisor(limits, beats, recover_s=p["recover_s"]))


def status_message(watch: StandardWatch, stamp: Any) -> DiagnosticArray:
    return supervisor_status(watch.supervisor, STATUS_NAME, "standard", "standard", stamp)


class StandardSupervisorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("supervisor", PARAMS, managed=True)  # (armed; it judges, inactive too)
        self.watch = watch_from_params(self.p)
        self.publisher(STATUS_TOPIC, DiagnosticArray)
        self.join = self.stamp_join(["position", "estimate"])
        self.subscription(T.MEAS_POSITION.name, PositionMeasurement, self.on_position)
        self.subscription(T.ESTIMATOR_STATE.name, MotionEstimate, self.on_estimate)
        self.watched = NodeWatch(self, self.p["watched_nodes"])  # (the other nodes: deadlines, lifecycle)
        self.diagnostic_sources.append(lambda: list(status_message(self.watch, self._diag_stamp).status))
        self.to_diagnostics = self.sim_diagnostics()  # (lockstep: its status on /diagnostics too)

    def on_position(self, msg: PositionMeasurement) -> None:
        # (the sensor's own values: a frozen one repeats them; one a link fault held is no reading)
        sample = (msg.x_m, msg.y_m) if msg.valid and not self.repeated(T.MEAS_POSITION.name) else None
        self._fire(self.join.put("position", stamp_ns(msg.header.stamp), sample))

    def on_estimate(self, msg: MotionEstimate) -> None:
        est = (msg.position_m, msg.measurement_used, msg.measurement_rejected)
        self._fire(self.join.put("estimate", stamp_ns(msg.header.stamp), (msg.header.stamp, est)))

    def _fire(self, steps: list[tuple[int, dict[str, Any]]]) -> None:
        for ns, v in steps:
            stamp, est = v["estimate"]
            was = self.watch.supervisor.state
            self.watch.supervisor.take(ns / 1e9, self.watched.readings())
            self.watch.step(ns / 1e9, est, {t: self.input_age_s(t) for t in INPUTS}, v["position"])
            passive = " (the standard lines are passive: reported, nothing to act on)"
            publish_state(self, self.to_diagnostics, was, self.watch.supervisor, ns / 1e9,
                          status_message(self.watch, stamp), passive)  # fmt: skip


def main(args: list[str] | None = None) -> None:
    main_for(StandardSupervisorNode, args)


if __name__ == "__main__":
    main(sys.argv)
