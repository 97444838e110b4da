"""Line tension supervisor node (issue 11 item 4): the system's limits and heartbeats over what the
control side reads, and its state machine (core/system_supervisor.py: NORMAL -> DEGRADED -> NORMAL,
-> FAIL_SAFE latched), published every step on /supervisor/status (diagnostic_msgs, one status:
OK / WARN / ERROR) and on /diagnostics (lockstep: on each change of state and once a second of
sim time; real time: beside every node's deadline statistics).

Step k is judged once its load cells (/sensors/line_tensions), its position sample
(/sensors/relative_position: a frozen sensor repeats it), its estimate (/estimator/state),
its actuator states and every valve's state of step k-1 are in (a stamp join, so a lockstep run
repeats exactly; at step 0 no valve has reported yet). The valves and the allocator act on the
status of step k-1 at step k - one exchange step after the fault is seen: the valves close and
hold (a closed 3-way valve holds its cylinder's fluid, and with it the tension), the allocator
holds the pretension setpoints. The actuator states stand in for the rig's pressure transducers
and stroke sensors (the simulator's values; a rig publishes its own)."""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from hmr_msgs.msg import ActuatorStateArray, LineStateArray, MotionEstimate, PositionMeasurement, ValveState

from hmr_runtime import topics as T
from hmr_runtime.link_faults import max_age_ns
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import BOOL, FLOAT, FLOATS, INT, INTS, STR, STRS, ParamSpec

from .core.system_supervisor import (
    LineGeometry,
    LineTensionWatch,
    SystemSupervisor,
    ValveModel,
    line_tension_limits,
    lines_position,
    node_limits,
)
from .core.valve import ValveDriver
from .status import NodeWatch, publish_state, supervisor_status

STATUS_TOPIC = T.SUPERVISOR_STATUS.name
STATUS_NAME = "line_tension_supervisor"
AXIS_INDEX = {"surge": 0, "sway": 1}  # (PositionMeasurement: x_m, y_m)
PARAMS: ParamSpec = {
    "dt_s": FLOAT,
    "mode": STR,
    "actuator_ids": STRS,
    "cylinders": BOOL,  # the thesis's cylinders (pressures, strokes, supply); false: the ideal stand-in
    "swl_per_line_n": FLOAT,
    "lines_per_actuator": INT,
    "line_fault_factor": FLOAT,
    "stroke_m": FLOAT,
    "relief_pa": FLOAT,
    "supply_min_pa": FLOAT,
    "motion_limit_m": FLOAT,
    "valve_residual": FLOAT,
    "valve_residual_s": FLOAT,
    "refusals_in_a_row": INT,
    "position_timeout_s": FLOAT,
    "load_cell_timeout_s": FLOAT,
    "parted_below_n": FLOAT,  # a load cell below it: the lines parted (0: not watched) - the cylinders': ...
    "parted_stretch_m": FLOAT,  # ... while its rod and the cargo's estimated position stretch it by more (0: off)
    "line_initial_stretch_m": FLOATS,  # each actuator's lines: the initial tension / their stiffness
    "initial_retraction_m": FLOAT,  # the cylinders' rod retraction at the start
    "actuator_directions": INTS,  # +1: it pulls the cargo toward +axis
    "watched_nodes": STRS,  # the graph's other nodes it watches (deadlines in real time, lifecycle)
    "watched_loss_tolerated": STRS,  # ... those whose loss is a designed fail-safe (silent: degraded, not a fault)
    "position_frozen_repeats": INT,  # the same position sample this many more times in a row: frozen (0: off)
    "load_cell_frozen_repeats": INT,  # the same load cell reading ...
    "axis": STR,  # the run's axis: the position sample's coordinate the standard lines measure
    "position_residual_m": FLOAT,  # the position sample off the standard lines' own by more: warns (0: off)
    "position_residual_samples": INT,  # ... and fails safe at this many samples in a row off it
    "lines_taut_above_n": FLOAT,  # a standard line's reading above it: taut (5 sigma of the cells' noise)
    "recover_s": FLOAT,
    "valve_time_constant_s": FLOAT,
    "valve_rate_limit_per_s": FLOAT,
}


def input_topics(p: dict[str, Any]) -> list[str]:
    """The topics the supervisor takes, each watched for its messages' age."""
    return [T.MEAS_TENSIONS.name, T.MEAS_POSITION.name, T.ESTIMATOR_STATE.name, T.ACTUATOR_STATES.name] + [
        T.valve_state(a).name for a in p["actuator_ids"]
    ]


def watch_from_params(p: dict[str, Any]) -> LineTensionWatch:
    cyl = bool(p["cylinders"])
    limits, beats = line_tension_limits(
        list(p["actuator_ids"]),
        swl_per_line_n=p["swl_per_line_n"],
        lines_per_actuator=p["lines_per_actuator"],
        line_fault_factor=p["line_fault_factor"],
        stroke_m=p["stroke_m"] if cyl else 0.0,
        relief_pa=p["relief_pa"] if cyl else 0.0,
        supply_min_pa=p["supply_min_pa"] if cyl else 0.0,
        motion_limit_m=p["motion_limit_m"],
        valve_residual=p["valve_residual"],
        valve_residual_s=p["valve_residual_s"],
        refusals_in_a_row=p["refusals_in_a_row"],
        position_timeout_s=p["position_timeout_s"],
        load_cell_timeout_s=p["load_cell_timeout_s"],
        parted_below_n=p["parted_below_n"],
        parted_persist_s=p["dt_s"],  # (two readings in a row)
        parted_stretch_m=p["parted_stretch_m"] if cyl else 0.0,
        input_topics=input_topics(p),
        max_input_age_s=max_age_ns(p["dt_s"]) / 1e9,  # (as the nodes' own guard)
        position_frozen_repeats=p["position_frozen_repeats"],
        load_cell_frozen_repeats=p["load_cell_frozen_repeats"],
        position_residual_m=p["position_residual_m"],
        position_residual_samples=p["position_residual_samples"],
    )
    limits += node_limits(p["watched_nodes"], p["watched_loss_tolerated"])
    valves = {
        a: ValveModel(ValveDriver(p["valve_time_constant_s"], 1.0, p["valve_rate_limit_per_s"]))
        for a in p["actuator_ids"]
    }
    geometry = {}
    if cyl and p["parted_stretch_m"] > 0:
        ids, s0, d = list(p["actuator_ids"]), list(p["line_initial_stretch_m"]), list(p["actuator_directions"])
        if len(s0) != len(ids) or len(d) != len(ids) or any(x not in (1, -1) for x in d):
            raise ValueError(
                f"parameters line_initial_stretch_m ({len(s0)}) and actuator_directions ({len(d)}, each +1 or -1): "
                f"one per actuator of actuator_ids ({len(ids)})"
            )
        r0 = p["initial_retraction_m"]
        if not all(math.isfinite(x) and x >= 0 for x in [*s0, r0, p["parted_stretch_m"]]):
            raise ValueError(
                f"parameters line_initial_stretch_m {s0}, initial_retraction_m {r0!r} and parted_stretch_m "
                f"{p['parted_stretch_m']!r}: finite numbers >= 0"
            )
        geometry = {
            a: LineGeometry(float(x), p["initial_retraction_m"], int(di)) for a, x, di in zip(ids, s0, d, strict=True)
        }
    return LineTensionWatch(
        SystemSupervisor(limits, beats, recover_s=p["recover_s"]),
        valves,
        p["dt_s"],
        stroke_m=p["stroke_m"] if cyl else 0.0,
        axis_index=AXIS_INDEX[p["axis"]],
        position_residual_m=p["position_residual_m"],
        geometry=geometry,
        parted_below_n=p["parted_below_n"],
    )


def status_message(watch: LineTensionWatch, stamp: Any, system: str = "line_tension") -> DiagnosticArray:
    return supervisor_status(watch.supervisor, STATUS_NAME, "line_tension", system, stamp)


class SystemSupervisorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("supervisor", PARAMS, managed=True)  # (armed; it judges, inactive too)
        self.ids = list(self.p["actuator_ids"])
        if not self.ids:
            raise ValueError("parameter actuator_ids is empty: which actuators does this supervise?")
        self.watch = watch_from_params(self.p)
        self.dt_ns = int(round(self.p["dt_s"] * 1e9))
        # Lockstep: step k waits for every valve's state of k-1 (exactly repeatable). Real time: a
        # step is judged on the latest residuals that came - a lost valve state must not stall it.
        self.lockstep = self.p["mode"] != "realtime"
        self.valve_inputs = [f"valve:{a}" for a in self.ids] if self.lockstep else []
        self.join = self.stamp_join(["tensions", "position", "estimate", "actuators", *self.valve_inputs])
        for name in self.valve_inputs:  # (step 0: no valve has reported yet)
            self.join.put(name, 0, None)
        self.residuals: dict[str, float] = {}  # real time: each valve's latest
        self.lost: list[str] = []  # valves whose driver is gone (the plant holds them closed)
        self.publisher(STATUS_TOPIC, DiagnosticArray)
        self.subscription(T.MEAS_TENSIONS.name, LineStateArray, self.on_tensions)
        self.subscription(T.MEAS_POSITION.name, PositionMeasurement, self.on_position)
        self.subscription(T.ESTIMATOR_STATE.name, MotionEstimate, self.on_estimate)
        self.subscription(T.ACTUATOR_STATES.name, ActuatorStateArray, self.on_actuators)
        for a in self.ids:
            self.subscription(T.valve_state(a).name, ValveState, self._valve_callback(a))
        self.inputs = input_topics(self.p)
        self.watched = NodeWatch(self, self.p["watched_nodes"])  # (the other nodes: deadlines, lifecycle)
        self.lost_topics: set[str] = set()  # (a lost driver's state topic: no longer watched for age)
        self.peers = self.watch_peer_processes()
        self.create_timer(0.2, self._watch_valves, clock=self._wall)
        self.system = "line_tension" if self.p["cylinders"] else "line_tension_ideal"  # (its fail-safe action)
        self.diagnostic_sources.append(lambda: list(status_message(self.watch, self._diag_stamp, self.system).status))
        self.to_diagnostics = self.sim_diagnostics()  # (lockstep: its status on /diagnostics too)

    def on_tensions(self, msg: LineStateArray) -> None:
        got = {line.name: line.tension_n for line in msg.lines if line.name in self.ids}
        new = not self.repeated(T.MEAS_TENSIONS.name)  # (one a link fault held is no new reading)
        # (the standard lines' cells: a second measure of the cargo's position, while they are taut)
        x = lines_position([(ln.direction, ln.tension_n, ln.stiffness_n_per_m) for ln in msg.lines
                            if ln.name not in self.ids], self.p["lines_taut_above_n"])  # fmt: skip
        self._fire(self.join.put("tensions", stamp_ns(msg.header.stamp), (msg.header.stamp, got, new, x)))

    def on_position(self, msg: PositionMeasurement) -> None:
        # (the sensor's own values: a frozen one repeats them; one a link fault held is no reading)
        sample = (msg.x_m, msg.y_m) if msg.valid and not self.repeated(T.MEAS_POSITION.name) else None
        self._fire(self.join.put("position", stamp_ns(msg.header.stamp), sample))

    def on_estimate(self, msg: MotionEstimate) -> None:
        est = (msg.position_m, msg.measurement_used, msg.measurement_rejected)
        self._fire(self.join.put("estimate", stamp_ns(msg.header.stamp), est))

    def on_actuators(self, msg: ActuatorStateArray) -> None:
        got = {s.actuator_id: (s.chamber_pressure_pa, s.stroke_m, s.supply_pressure_pa) for s in msg.actuators}
        self._fire(self.join.put("actuators", stamp_ns(msg.header.stamp), got))

    def _valve_callback(self, a: str) -> Any:
        return lambda msg: self.on_valve(a, msg)

    def on_valve(self, a: str, msg: ValveState) -> None:
        # (the model advances on each report, in the order the valve sent them; judged with the next step)
        e = self.watch.residual(a, msg.command, msg.opening, msg.fail_safe)
        if self.lockstep:
            self._fire(self.join.put(f"valve:{a}", stamp_ns(msg.header.stamp) + self.dt_ns, e))
        else:
            self.residuals[a] = e

    def _watch_valves(self) -> None:
        """A valve driver gone (its publisher left, or its process ended on this host): its valve is
        held closed by the plant (a designed fail-safe); judged without it from now on, degraded."""
        if not self.ready:
            return
        for a in self.ids:
            if a in self.lost:
                continue
            if self._subs[T.valve_state(a).name].get_publisher_count() == 0 or self.peers.gone(f"valve_{a}"):
                self.lost.append(a)
                self.lost_topics.add(T.valve_state(a).name)
                self.get_logger().warning(f"valve {a}'s driver is gone: judged without it (the plant holds it closed)")
                if self.lockstep:
                    self._fire(self.join.require([i for i in self.join.inputs if i not in self.valve_inputs
                                                  or i.removeprefix("valve:") not in self.lost]))  # fmt: skip

    def _fire(self, steps: list[tuple[int, dict[str, Any]]]) -> None:
        for ns, v in steps:
            stamp, tensions, tensions_new, lines_x = v["tensions"]
            if self.lockstep:
                residuals = {a: v[f"valve:{a}"] for a in self.ids if v.get(f"valve:{a}") is not None}
            else:
                residuals = dict(self.residuals)
            was = self.watch.supervisor.state
            self.watch.supervisor.take(ns / 1e9, self.watched.readings())
            self.watch.step(
                ns / 1e9,
                tensions,
                v["estimate"],
                v["actuators"] if self.p["cylinders"] else None,
                residuals or None,
                self.lost,
                {t: self.input_age_s(t) for t in self.inputs if t not in self.lost_topics},
                v["position"],
                tensions_new,
                lines_x,
            )
            publish_state(self, self.to_diagnostics, was, self.watch.supervisor, ns / 1e9,
                          status_message(self.watch, stamp, self.system))  # fmt: skip


def main(args: list[str] | None = None) -> None:
    main_for(SystemSupervisorNode, args)


if __name__ == "__main__":
    main(sys.argv)
