"""The whole graph in one process: the scenario's node specs (hmr.graph, as the launcher starts
them over DDS), each node its real class, on the in-memory transport (hmr_runtime.memory: no DDS,
no CDR, no recorder), stepped in lockstep by the plant's own stepper; the result read back from
the messages the nodes published. For fast studies, and as the reference the DDS runs are checked
against (bit for bit: the same nodes compute the same messages)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus

from hmr_runtime import topics as T
from hmr_runtime.lockstep import values
from hmr_runtime.memory import MemoryBus, node_class
from hmr_runtime.node import peer_params, stamp_ns

from .graph import close_barrier, expected_peers, node_specs
from .scenario import Scenario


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
    return result_of(sc, run_graph(sc))


def run_graph(sc: Scenario) -> dict[str, list[Any]]:
    """Run the scenario's graph in this process; every message published, by topic, in order."""
    specs = node_specs(sc)
    close_barrier(specs)
    peers = expected_peers(specs, recorder=False)
    bus = MemoryBus()
    nodes = {}
    for s in specs:
        params = {**s.params, **peer_params(peers[s.name])}
        if "mode" in params:
            params["mode"] = "lockstep"
        if s.name == "plant":  # nothing arrives later in memory: what one spin does not bring never comes
            params["lockstep_timeout_s"] = params["startup_timeout_s"] = 0.0
        nodes[s.name] = bus.make(node_class(s.module), params, name=s.name)
    plant = nodes["plant"]
    plant.stepper.echo = lambda line: None  # its progress lines are for a node's log
    if plant.run() != 0:
        (fault,) = [f for f in bus.sent.get(T.LOCKSTEP_FAULT.name, []) if f.level == DiagnosticStatus.ERROR][-1:] or [
            None
        ]
        raise InProcessFault(f"{fault.name}: {fault.message} {values(fault)}" if fault else "stopped")
    return bus.sent


def _column(msgs: list[Any], get: Any, n: int, rows: int | None = None) -> np.ndarray:
    """n values, get(m) of the first `rows` (default n) messages, the rest 0."""
    out = np.zeros(n)
    got = [get(m) for m in msgs[: n if rows is None else rows]]
    out[: len(got)] = got
    return out


def result_of(sc: Scenario, sent: dict[str, list[Any]]) -> InProcessResult:
    """The result arrays from the messages of a run (topic -> messages in publish order): steps 0..n
    of the plant's state; the answers of the steps the plant applied (0..n-1; the last row, a step
    no step follows, stays 0)."""
    n = sc.n_steps + 1
    act = sc.actuator_ids
    axis = "y" if sc["axis"] == "sway" else "x"
    motion = sent[T.RELATIVE_MOTION.name]
    t = np.array([stamp_ns(m.header.stamp) / 1e9 for m in motion])
    x = np.array([getattr(m.pose.pose.position, axis) for m in motion])
    v = np.array([getattr(m.twist.twist.linear, axis) for m in motion])
    wave = np.array([getattr(m.wrench.force, axis) for m in sent[T.EXCITATION.name]])
    est = sent.get(T.ESTIMATOR_STATE.name, [])
    nan = np.full(n, np.nan)
    xe, ve = _column(est, lambda m: m.position_m, n), _column(est, lambda m: m.velocity_m_s, n)
    a_est, fw, fwp, nis = (
        (
            np.array([m.acceleration_m_s2 for m in est]),
            np.array([m.wave_force_n for m in est]),
            np.array([m.wave_force_predicted_n for m in est]),
            np.array([m.nis for m in est]),
        )
        if est
        else (nan, nan.copy(), nan.copy(), nan.copy())
    )
    k = len(act)
    states = sent.get(T.ACTUATOR_STATES.name, [])

    def per_actuator(get: Any) -> np.ndarray:
        return np.array([[get(a) for a in m.actuators] for m in states]).reshape(n, k) if k else np.zeros((n, 0))

    setpoints = sent.get(T.SETPOINTS.name, [])
    openings = np.zeros((n, k))
    for i, a in enumerate(act):
        openings[:, i] = _column(sent[T.valve_state(a).name], lambda m: m.opening, n, n - 1)
    diameters = np.zeros((n, 2))
    contact = np.zeros((n, 2))
    if sc.system.has_damper_states:
        for i, side in enumerate(("pos", "neg")):
            diameters[:, i] = _column(sent[T.clamp_command(side).name], lambda m: m.control_valve_diameter_m, n, n - 1)
        contact = np.array([[d.contact_force_n for d in m.dampers] for m in sent[T.DAMPER_STATES.name]])
    return InProcessResult(
        t,
        x,
        v,
        xe,
        ve,
        _column(setpoints, lambda m: m.force_demand_n, n),
        per_actuator(lambda a: a.tension_n),
        openings,
        diameters,
        contact,
        np.array([list(m.tension_n) for m in setpoints]).reshape(n, k) if k else np.zeros((n, 0)),
        per_actuator(lambda a: a.stroke_m),
        per_actuator(lambda a: a.flow_m3_s),
        per_actuator(lambda a: a.power_w),
        per_actuator(lambda a: a.energy_j),
        _column(states, lambda m: m.actuators[0].supply_pressure_pa, n) if k else np.zeros(n),
        a_est,
        fw,
        fwp,
        nis,
        wave,
    )
