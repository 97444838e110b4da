"""The whole graph in one process: the scenario's node specs (hmr.graph, as the launcher starts
them over DDS), each node its real class, on the in-memory transport (hmr_runtime.memory: no DDS,
no CDR, no recorder), stepped in lockstep by the plant's own stepper; the result read from the
messages the nodes publish, as they are published (Columns: no message is kept). For fast
studies, and as the reference the DDS runs are checked against (bit for bit, every column: the
same nodes compute the same messages). tests/reference_loop.py keeps the hand-written loop this
replaced, as an independent check of every array."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus

from hmr_runtime import topics as T
from hmr_runtime.lockstep import values
from hmr_runtime.memory import MemoryBus, node_class
from hmr_runtime.node import peer_params, stamp_ns
from hmr_runtime.node_faults import NODE_KINDS

from .graph import close_barrier, expected_peers, node_specs, override_params
from .scenario import Scenario
from .schema import ScenarioError


class InProcessFault(RuntimeError):
    """The in-process graph stopped: a node did not answer a step, or the plant's state went bad."""


@dataclass
class InProcessResult:
    t_s: np.ndarray
    x_m: np.ndarray  # relative position along the axis (ground truth)
    v_m_s: np.ndarray
    x_est_m: np.ndarray
    v_est_m_s: np.ndarray
    force_demand_n: np.ndarray  # Lee's PID force demand; tracking: the demanded tension
    tensions_n: np.ndarray  # (steps, actuators)
    openings: np.ndarray  # (steps, actuators)
    clamp_diameters_m: np.ndarray  # (steps, 2): the commanded control-valve diameter per side (clamping)
    contact_force_n: np.ndarray  # (steps, 2): force of one device's pad on the hull per side (clamping)
    # The thesis's cylinders (system line_tension), per step and actuator: the allocator's (or the
    # demand's) setpoint, rod retraction, supply flow, power; and the supply pressure.
    setpoints_n: np.ndarray
    stroke_m: np.ndarray
    flow_m3_s: np.ndarray
    power_w: np.ndarray
    energy_j: np.ndarray
    supply_pa: np.ndarray
    # The estimator's controlled axis (NaN where there is none): acceleration, wave force and its
    # prediction (wave_force model), NIS of the step's sample (NaN without one); the true wave force.
    a_est_m_s2: np.ndarray
    wave_force_est_n: np.ndarray
    wave_force_pred_n: np.ndarray
    nis: np.ndarray
    wave_force_n: np.ndarray


def run(sc: Scenario) -> InProcessResult:
    """Run the scenario's graph in this process (always in lockstep, whatever sc's mode)."""
    cols = Columns(sc)
    _run(sc, MemoryBus(keep=False, tap=cols.on))
    return cols.result()


def run_graph(sc: Scenario, overrides: list[str] | tuple[str, ...] = ()) -> dict[str, list[Any]]:
    """Run the scenario's graph in this process; every message published, by topic, in order.
    overrides: NODE.KEY=VALUE, as `hmr run --param` gives them (hmr.graph.override_params)."""
    bus = MemoryBus()
    _run(sc, bus, overrides)
    return bus.sent


def _run(sc: Scenario, bus: MemoryBus, overrides: list[str] | tuple[str, ...] = ()) -> None:
    crash = [f["kind"] for f in sc["faults"] if f["kind"] in NODE_KINDS]
    if crash:  # (a node that dies or hangs needs a process of its own)
        raise ScenarioError(f"faults: {', '.join(crash)} act on a node's process: through the DDS graph (hmr run)")
    specs = node_specs(sc)
    override_params(specs, overrides)
    close_barrier(specs)
    peers = expected_peers(specs, recorder=False)
    faults: list[DiagnosticStatus] = []
    tap = bus.tap

    def on(topic: str, msg: Any) -> None:
        if topic == T.LOCKSTEP_FAULT.name and msg.level == DiagnosticStatus.ERROR:
            faults.append(msg)
        if tap is not None:
            tap(topic, msg)

    bus.tap = on
    nodes = {}
    for s in specs:
        params = {**s.params, **peer_params(peers[s.name])}
        if "mode" in params:
            params["mode"] = "lockstep"
        if s.name == "plant":  # nothing arrives later in memory: what one spin does not bring never comes
            params["lockstep_timeout_s"] = params["startup_timeout_s"] = 0.0
            params["step_budget_s"] = 0.0  # (no watchdog: an in-process run does not depend on the wall clock)
        nodes[s.name] = bus.make(node_class(s.module), params, name=s.name)
    plant = nodes["plant"]
    plant.stepper.echo = lambda line: None  # its progress lines are for a node's log
    try:
        if plant.run() != 0:
            f = faults[-1] if faults else None
            raise InProcessFault(f"{f.name}: {f.message} {values(f)}" if f else "stopped")
    finally:
        bus.close()  # (the nodes and the bus refer to each other: freed now, not by the cycle collector)


class Columns:
    """The result arrays of a run, filled from its messages one at a time (`on(topic, msg)`, in
    any order: each message's row is its stamp's step). Steps 0..n of the plant's state; the
    answers of the steps the plant applied (0..n-1; the last row, a step no step follows, stays 0).
    It reads the topic contract's topics (hmr_runtime.topics), whatever node publishes them."""

    def __init__(self, sc: Scenario) -> None:
        n = self.n = sc.n_steps + 1
        self.dt_ns = int(round(sc.dt_s * 1e9))
        self.axis = "y" if sc["axis"] == "sway" else "x"
        act = sc.actuator_ids
        k = len(act)
        z1 = lambda: np.zeros(n)  # noqa: E731
        z2 = lambda m: np.zeros((n, m))  # noqa: E731
        nan = lambda: np.full(n, np.nan)  # noqa: E731
        self.t, self.x, self.v, self.wave = z1(), z1(), z1(), z1()
        self.xe, self.ve, self.fd, self.supply = z1(), z1(), z1(), z1()
        self.a, self.fw, self.fwp, self.nis = nan(), nan(), nan(), nan()
        self.tens, self.sp, self.stroke, self.flow, self.power, self.energy = (z2(k) for _ in range(6))
        self.openings, self.diameters, self.contact = z2(k), z2(2), z2(2)
        self.handlers: dict[str, Any] = {
            T.RELATIVE_MOTION.name: self._motion,
            T.EXCITATION.name: self._excitation,
            T.ESTIMATOR_STATE.name: self._estimate,
            T.ACTUATOR_STATES.name: self._actuators,
            T.SETPOINTS.name: self._setpoints,
            T.DAMPER_STATES.name: self._dampers,
        }
        for i, a in enumerate(act):
            self.handlers[T.valve_state(a).name] = lambda m, i=i: self._applied(self.openings, i, m, m.opening)
        for i, side in enumerate(("pos", "neg")):
            self.handlers[T.clamp_command(side).name] = lambda m, i=i: self._applied(
                self.diameters, i, m, m.control_valve_diameter_m
            )

    def on(self, topic: str, msg: Any) -> None:
        h = self.handlers.get(topic)
        if h is not None:
            h(msg)

    def _row(self, msg: Any) -> int:
        ns = stamp_ns(msg.header.stamp)
        k, rest = divmod(ns, self.dt_ns)
        if rest or not 0 <= k < self.n:
            raise ValueError(
                f"a message stamped {ns} ns is on no step of this run (dt {self.dt_ns} ns, {self.n} steps)"
            )
        return k

    def _motion(self, m: Any) -> None:
        k = self._row(m)
        self.t[k] = stamp_ns(m.header.stamp) / 1e9
        self.x[k], self.v[k] = getattr(m.pose.pose.position, self.axis), getattr(m.twist.twist.linear, self.axis)

    def _excitation(self, m: Any) -> None:
        self.wave[self._row(m)] = getattr(m.wrench.force, self.axis)

    def _estimate(self, m: Any) -> None:
        k = self._row(m)
        self.xe[k], self.ve[k], self.a[k] = m.position_m, m.velocity_m_s, m.acceleration_m_s2
        self.fw[k], self.fwp[k], self.nis[k] = m.wave_force_n, m.wave_force_predicted_n, m.nis

    def _actuators(self, m: Any) -> None:
        k = self._row(m)
        for i, a in enumerate(m.actuators):
            self.tens[k, i], self.stroke[k, i], self.flow[k, i] = a.tension_n, a.stroke_m, a.flow_m3_s
            self.power[k, i], self.energy[k, i] = a.power_w, a.energy_j
        if m.actuators:
            self.supply[k] = m.actuators[0].supply_pressure_pa

    def _setpoints(self, m: Any) -> None:
        k = self._row(m)
        self.fd[k] = m.force_demand_n
        self.sp[k] = list(m.tension_n)

    def _dampers(self, m: Any) -> None:
        self.contact[self._row(m)] = [d.contact_force_n for d in m.dampers]

    def _applied(self, arr: np.ndarray, i: int, m: Any, value: float) -> None:
        k = self._row(m)
        if k < self.n - 1:
            arr[k, i] = value

    def result(self) -> InProcessResult:
        return InProcessResult(
            self.t,
            self.x,
            self.v,
            self.xe,
            self.ve,
            self.fd,
            self.tens,
            self.openings,
            self.diameters,
            self.contact,
            self.sp,
            self.stroke,
            self.flow,
            self.power,
            self.energy,
            self.supply,
            self.a,
            self.fw,
            self.fwp,
            self.nis,
            self.wave,
        )


def result_of(sc: Scenario, sent: dict[str, list[Any]]) -> InProcessResult:
    """The result arrays from a run's messages (topic -> messages: run_graph's, or a bag's)."""
    cols = Columns(sc)
    for topic, msgs in sent.items():
        for m in msgs:
            cols.on(topic, m)
    return cols.result()
