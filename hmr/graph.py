"""The node graph of a scenario: which processes, with which parameters and topics.

One place knows the topology; the launcher starts it, the plant's lockstep barrier waits on it,
every node's start gate counts its peers from it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hmr_runtime.topics import (
    ACTUATOR_STATES,
    CLOCK,
    DAMPER_STATES,
    ESTIMATE,
    ESTIMATOR_STATE,
    EXCITATION,
    LINE_STATES,
    MEAS_POSITION,
    MEAS_TENSIONS,
    RELATIVE_MOTION,
    SETPOINTS,
    SUPERVISOR_STATUS,
    Topic,
    clamp_command,
    valve_command,
    valve_state,
)
from sim_nodes.models.excitation import DESIGN_SEA, jonswap_force_per_wave_amplitude
from sim_nodes.models.line_actuator import ActuatorParameters

from .scenario import Scenario

EA_DYNEEMA_N = 100e6  # Table 5-1

CLAMP_SIDES = ("pos", "neg")  # the + side and the - side of the cargo


@dataclass
class NodeSpec:
    name: str
    module: str  # python -m <module>
    params: dict[str, Any]
    publishes: list[Topic] = field(default_factory=list)
    subscribes: list[Topic] = field(default_factory=list)
    # The topic this node's answer for a step is recognised by, in the plant's barrier.
    answer: Topic | None = None
    # True for a node whose loss is a designed fail-safe (a clamp valve driver: its valves close;
    # the clamp supervisor: the clamp valves close).
    # The run goes on without it; the plant drops it from the barrier once DDS reports it gone.
    fail_safe_on_loss: bool = False


def node_specs(sc: Scenario) -> list[NodeSpec]:
    """Nodes in chain order (the order the plant's barrier names a missing answer in)."""
    v = sc.values
    act = sc.actuator_ids
    dirs = [sc.actuator_direction(a) for a in act]
    common = {"dt_s": sc.dt_s}
    if v["excitation.type"] == "bichromatic":
        amps = [c["amplitude_kn"] * 1e3 for c in v["excitation.components"]]
        freqs = [c["frequency_rad_s"] for c in v["excitation.components"]]
    else:
        amps = [v["excitation.amplitude_kn"] * 1e3]
        freqs = [v["excitation.frequency_rad_s"]]
    clamping = v["system"] == "clamping"
    physical = v["system"] == "line_tension"  # the thesis's cylinders (issue 4); line_tension_ideal: the stand-in

    def line_stiffness(a: str) -> float:
        length = v["actuators.front_line_length_m"] if a.startswith("front") else v["actuators.aft_line_length_m"]
        return v["actuators.lines_per_actuator"] * EA_DYNEEMA_N / length

    plant_pub = (
        [CLOCK, RELATIVE_MOTION, EXCITATION, LINE_STATES]
        + ([ACTUATOR_STATES] if act else [])
        + ([DAMPER_STATES] if clamping else [])
    )
    plant_params = {
        **common,
        "axis": v["axis"],
        "n_steps": sc.n_steps,
        "mode": v["mode"],
        "seed": v["seed"],
        "total_mass_kg": sc.total_mass_kg,
        "damping_n_s_m": sc.damping_n_s_m,
        "line_stiffness_n_m": sc.line_stiffness_n_m,
        "line_pretension_n": v["plant.line_pretension_kn"] * 1e3,
        "integrator": v["plant.integrator"],
        "excitation_type": v["excitation.type"],
        "excitation_amplitudes_n": amps,
        "excitation_frequencies_rad_s": freqs,
        "excitation_ramp_s": v["excitation.ramp_s"],
        "jonswap_hs_m": v["excitation.hs_m"],
        "jonswap_tp_s": v["excitation.tp_s"],
        "jonswap_gamma": v["excitation.gamma"],
        "jonswap_force_per_wave_amplitude_n_m": jonswap_force_per_wave_amplitude(
            v["excitation.amplitude_kn"] * 1e3, *DESIGN_SEA, sc.total_mass_kg, sc.damping_n_s_m, sc.line_stiffness_n_m
        )
        if v["excitation.type"] == "jonswap"
        else 0.0,
        "actuator_ids": ",".join(act),
        "actuator_directions": dirs or [0],
        "actuator_max_tension_n": v["actuators.max_tension_kn"] * 1e3,
        "actuator_max_tension_rate_n_s": v["actuators.max_tension_rate_kn_s"] * 1e3,
        "actuator_initial_tension_n": (v["tracking.f_min_kn"] if sc.tracking else v["allocator.min_tension_kn"]) * 1e3,
        # tracking: the cargo is moved along x = -A sin(w t) instead of integrated (A = 0: held)
        "tracking": sc.tracking,
        "tracking_cargo_amplitude_m": v["tracking.cargo_amplitude_m"],
        "tracking_frequency_rad_s": v["tracking.frequency_rad_s"],
        "lockstep_timeout_s": v["lockstep.timeout_s"],
        "startup_timeout_s": v["lockstep.startup_timeout_s"],
        "actuator_model": v["actuators.medium"] if physical else "ideal",
        "actuator_line_stiffnesses_n_m": [line_stiffness(a) for a in act] or [0.0],
        "bank_volume_m3": v["bank.volume_m3"],
        "bank_precharge_pa": v["bank.precharge_bar"] * 1e5,
        "bank_pump_power_w": v["bank.pump_power_mw"] * 1e6,
        "bank_pump_max_flow_m3_s": v["bank.pump_max_flow_m3_s"],
        "bank_return_volume_m3": v["bank.return_volume_m3"],
        "bank_return_precharge_pa": v["bank.return_precharge_bar"] * 1e5,
        "clamping": clamping,
        "clamp_devices_per_side": v["clamping.devices_per_side"],
        "clamp_relief_pa": v["clamping.relief_bar"] * 1e5,
        "clamp_fender_precompression_m": v["clamping.fender_precompression_m"],
        "clamp_accumulator_precharge_pa": v["clamping.accumulator_precharge_bar"] * 1e5,
        "clamp_piston_mass_kg": v["clamping.piston_mass_t"] * 1e3,
        "clamp_stale_timeout_s": v["valves.stale_timeout_s"],
    }
    specs = [
        NodeSpec(
            "plant",
            "sim_nodes.plant_node",
            plant_params,
            plant_pub,
            [valve_state(a) for a in act] + ([clamp_command(s) for s in CLAMP_SIDES] if clamping else []),
        )
    ]
    specs.append(
        NodeSpec(
            "sensors",
            "sim_nodes.sensors_node",
            {
                **common,
                "seed": v["seed"],
                "position_noise_m": v["sensors.position_noise_m"],
                "position_decimation": int(round(v["exchange_rate_hz"] / v["sensors.position_rate_hz"])),
                "dropout_probability": v["sensors.dropout_probability"],
                "tension_noise_n": v["sensors.tension_noise_kn"] * 1e3,
                "actuated": bool(act),
            },
            [MEAS_POSITION] + ([MEAS_TENSIONS] if act else []),
            [RELATIVE_MOTION] + ([LINE_STATES] if act else []),
            answer=MEAS_POSITION,
        )
    )
    if not sc.tracking:  # tracking: the tension is demanded, no Lee loop (no estimator, no allocator)
        wave = v["estimator.model"] == "wave_force"
        est_params = {
            **common,
            "axis": v["axis"],
            "model": v["estimator.model"],
            "measurement_sigma_m": v["estimator.measurement_sigma_m"],
            "jerk_psd_m2_s5": v["estimator.jerk_psd_m2_s5"],
            "gate_nis": v["estimator.gate_nis"],
            "gate_max_consecutive": v["estimator.gate_max_consecutive"],
        }
        if wave:  # the controller's own model of the cargo (mass with added mass, damping) and of its sea
            est_params.update(
                {
                    "mass_kg": sc.total_mass_kg,
                    "damping_n_s_m": sc.damping_n_s_m,
                    "wave_frequency_rad_s": v["estimator.wave_frequency_rad_s"],
                    "wave_damping_ratio": v["estimator.wave_damping_ratio"],
                    "wave_force_sigma_n": v["estimator.wave_force_sigma_kn"] * 1e3,
                    "bias_force_psd_n2_s": (v["estimator.bias_force_sigma_kn_sqrt_s"] * 1e3) ** 2,
                    # the net measured line force's noise: every line's load cell (standard lines + actuators)
                    "force_noise_n": v["sensors.tension_noise_kn"] * 1e3 * math.sqrt(2 + len(act)),
                    "prediction_horizon_s": v["estimator.prediction_horizon_s"],
                }
            )
        specs.append(
            NodeSpec(
                "estimator",
                "control_nodes.estimator_node",
                est_params,
                [ESTIMATE, ESTIMATOR_STATE],
                [MEAS_POSITION] + ([MEAS_TENSIONS] if wave else []),
                answer=ESTIMATOR_STATE,
            )
        )
    if clamping:
        specs.append(
            NodeSpec(
                "supervisor",
                "control_nodes.supervisor_node",
                {"fault_at_s": v["supervisor.fault_at_s"]},
                [SUPERVISOR_STATUS],
                [DAMPER_STATES],
                answer=SUPERVISOR_STATUS,
                fail_safe_on_loss=True,
            )
        )
        for side in CLAMP_SIDES:
            specs.append(
                NodeSpec(
                    f"clamp_valve_{side}",
                    "control_nodes.clamp_valve_node",
                    {
                        "side_id": side,
                        "open_diameter_m": v["clamping.open_diameter_m"],
                        "close_start_s": v["clamping.close_start_s"],
                        "close_end_s": v["clamping.close_end_s"],
                    },
                    [clamp_command(side)],
                    [CLOCK, SUPERVISOR_STATUS],
                    answer=clamp_command(side),
                    fail_safe_on_loss=True,
                )
            )
    if sc.tracking:
        specs.append(
            NodeSpec(
                "tension_demand",
                "control_nodes.demand_node",
                {
                    "axis": v["axis"],
                    "actuator_ids": ",".join(act),
                    "demand": v["tracking.demand"],
                    "f_min_n": v["tracking.f_min_kn"] * 1e3,
                    "f_amp_n": v["tracking.f_amp_kn"] * 1e3,
                    "f_peak_n": v["tracking.f_peak_kn"] * 1e3,
                    "omega_rad_s": v["tracking.frequency_rad_s"],
                },
                [SETPOINTS],
                [CLOCK],
                answer=SETPOINTS,
            )
        )
    elif act:
        max_act_n = (
            min(v["actuators.max_tension_kn"], v["actuators.lines_per_actuator"] * v["allocator.max_line_tension_kn"])
            * 1e3
        )
        min_n = v["allocator.min_tension_kn"] * 1e3
        force_limit_n = v["controller.force_limit_kn"] * 1e3
        specs.append(
            NodeSpec(
                "allocator",
                "control_nodes.allocator_node",
                {
                    **common,
                    "axis": v["axis"],
                    "kp_n_m": v["controller.kp_kn_m"] * 1e3,
                    "ki_n_m_s": v["controller.ki_kn_m_s"] * 1e3,
                    "kd_n_s_m": v["controller.kd_kn_s_m"] * 1e3,
                    "integral_limit_n": v["controller.integral_limit_kn"] * 1e3,
                    "setpoint_m": v["controller.setpoint_m"],
                    "virtual_mass_kg": v["controller.virtual_mass_t"] * 1e3,
                    "wave_feedforward_gain": v["controller.wave_feedforward_gain"],
                    "force_limit_n": force_limit_n,
                    "min_tension_n": min_n,
                    "bias_tension_n": v["allocator.bias_tension_kn"] * 1e3,
                    "max_tension_rate_n_s": v["allocator.max_tension_rate_kn_s"] * 1e3,
                    "actuator_ids": ",".join(act),
                    "actuator_directions": dirs,
                    "actuator_max_tension_n": max_act_n,
                },
                [SETPOINTS],
                [ESTIMATOR_STATE],
                answer=SETPOINTS,
            )
        )
    if act:
        ap = ActuatorParameters(medium=v["actuators.medium"])
        for a in act:
            specs.append(
                NodeSpec(
                    f"actuator_{a}",
                    "control_nodes.actuator_node",
                    {
                        **common,
                        "actuator_id": a,
                        "controller": v["actuators.controller"] if physical else "p",
                        "kp_per_n": v["actuators.force_kp_m_per_n"] / ap.valve_max_diameter_m
                        if physical
                        else v["actuators.force_kp_per_kn"] / 1e3,
                        # the controller's own model of its valve and cylinder (ff_pi), from the data sheet (Table E-1)
                        "medium": v["actuators.medium"],
                        "annulus_area_m2": ap.annulus_area_m2,
                        "line_stiffness_n_m": line_stiffness(a),
                        "supply_pa": ap.supply_pa,
                        "valve_max_area_m2": ap.valve_max_area_m2,
                        "valve_area_law": ap.valve_area_law,
                        "valve_time_constant_s": v["valves.time_constant_s"],
                    },
                    [valve_command(a)],
                    [SETPOINTS, MEAS_TENSIONS],
                    answer=valve_command(a),
                )
            )
        for a in act:
            specs.append(
                NodeSpec(
                    f"valve_{a}",
                    "control_nodes.valve_node",
                    {
                        **common,
                        "valve_id": a,
                        "mode": v["mode"],
                        "time_constant_s": v["valves.time_constant_s"],
                        "rate_limit_per_s": v["valves.rate_limit_per_s"],
                        "stale_timeout_s": v["valves.stale_timeout_s"],
                    },
                    [valve_state(a)],
                    [valve_command(a)],
                    answer=valve_state(a),
                    fail_safe_on_loss=physical,
                )
            )
    return specs


def expected_peers(specs: list[NodeSpec], *, recorder: bool = True) -> dict[str, dict[str, int]]:
    """For each node: topic -> number of matched peers its endpoint on that topic must see before
    the run starts (subscribers for its publishers, publishers for its subscriptions). The recorder
    subscribes to every topic; the plant subscribes to every answer topic for its barrier."""
    subs: dict[str, set[str]] = {}
    pubs: dict[str, set[str]] = {}
    for s in specs:
        for t, _ in s.publishes:
            pubs.setdefault(t, set()).add(s.name)
        for t, _ in s.subscribes:
            subs.setdefault(t, set()).add(s.name)
        if s.answer is not None and s.name != "plant":
            subs.setdefault(s.answer[0], set()).add("plant")
    out: dict[str, dict[str, int]] = {}
    for s in specs:
        peers: dict[str, int] = {}
        for t, _ in s.publishes:
            peers[t] = len(subs.get(t, set()) - {s.name}) + (1 if recorder else 0)
        for t, _ in s.subscribes:
            peers[t] = len(pubs.get(t, set()) - {s.name})
        out[s.name] = peers
    return out
