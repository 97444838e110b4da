"""The node graph of a scenario: which processes, with which parameters and topics.

One place knows the topology; the launcher starts it, the plant's lockstep barrier waits on it,
every node's start gate counts its peers from it."""

from __future__ import annotations

import json
import math

from hmr_runtime.topics import (
    ACTUATOR_STATES,
    CLOCK,
    DAMPER_STATES,
    ESTIMATE,
    ESTIMATOR_STATE,
    EXCITATION,
    LINE_STATES,
    LOCKSTEP_FAULT,
    LOCKSTEP_PROGRESS,
    MEAS_POSITION,
    MEAS_TENSIONS,
    RELATIVE_MOTION,
    Topic,
)
from sim_nodes.models.excitation import DESIGN_SEA, jonswap_force_per_wave_amplitude

from .scenario import Scenario
from .systems import NodeSpec

__all__ = ["NodeSpec", "chain_depth", "close_barrier", "expected_peers", "node_specs"]


def node_specs(sc: Scenario) -> list[NodeSpec]:
    """Nodes in chain order (the order the plant's barrier names a missing answer in): the plant,
    the sensors, the estimator (every run but tension tracking), then the system's own nodes."""
    v = sc.values
    system = sc.system
    act = sc.actuator_ids
    common = {"dt_s": sc.dt_s}
    if v["excitation.type"] == "bichromatic":
        amps = [c["amplitude_kn"] * 1e3 for c in v["excitation.components"]]
        freqs = [c["frequency_rad_s"] for c in v["excitation.components"]]
    else:
        amps = [v["excitation.amplitude_kn"] * 1e3]
        freqs = [v["excitation.frequency_rad_s"]]
    plant_pub = (
        [CLOCK, RELATIVE_MOTION, EXCITATION, LINE_STATES, LOCKSTEP_PROGRESS, LOCKSTEP_FAULT]
        + ([ACTUATOR_STATES] if act else [])
        + ([DAMPER_STATES] if system.has_damper_states else [])
    )
    plant_params = {
        **common,
        "plant_type": system.plant_type,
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
        "lockstep_timeout_s": v["lockstep.timeout_s"],
        "startup_timeout_s": v["lockstep.startup_timeout_s"],
    }
    if v["excitation.type"] == "jonswap":
        plant_params.update(
            {
                "jonswap_hs_m": v["excitation.hs_m"],
                "jonswap_tp_s": v["excitation.tp_s"],
                "jonswap_gamma": v["excitation.gamma"],
                "jonswap_force_per_wave_amplitude_n_m": jonswap_force_per_wave_amplitude(
                    v["excitation.amplitude_kn"] * 1e3,
                    *DESIGN_SEA,
                    sc.total_mass_kg,
                    sc.damping_n_s_m,
                    sc.line_stiffness_n_m,
                ),
            }
        )
    plant_params.update(system.plant_params(sc))
    specs = [NodeSpec("plant", "sim_nodes.plant_node", plant_params, plant_pub, system.plant_subscribes(sc))]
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
    return specs + system.nodes(sc)


def close_barrier(specs: list[NodeSpec], extra: tuple[tuple[str, Topic, bool], ...] = ()) -> None:
    """Give the plant (specs[0]) its lockstep barrier: every node's answer (and the extra answers,
    (node, topic, fail-safe on loss): the recorder's), subscribed to, and the nodes whose /hmr/ready
    it waits for."""
    plant = specs[0]
    answers = [(s.name, s.answer, s.fail_safe_on_loss) for s in specs if s.answer is not None] + list(extra)
    for _, answer, _ in answers:
        if answer not in plant.subscribes:
            plant.subscribes.append(answer)
    plant.params["barrier_json"] = json.dumps([[n, t.name, t.type, f] for n, t, f in answers])
    plant.params["ready_nodes"] = [s.name for s in specs[1:]] + [n for n, _, _ in extra]


def chain_depth(specs: list[NodeSpec]) -> int:
    """Hops of one lockstep step: the longest chain of answers from the plant's state back to the
    plant (plant -> sensors -> estimator -> plant: 3; Lee's loop: plant -> sensors -> estimator ->
    allocator -> actuator -> valve -> plant: 6)."""
    plant = specs[0]
    depth = {plant.name: 0}
    for s in specs[1:]:  # chain order: a node's inputs come from nodes before it
        feeders = [o for o in specs if o.name in depth and any(t in o.publishes for t in s.subscribes)]
        depth[s.name] = 1 + max(depth[o.name] for o in feeders)
    return 1 + max(depth[s.name] for s in specs if s.answer is not None and s.name != plant.name)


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
