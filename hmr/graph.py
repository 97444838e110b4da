"""The node graph of a scenario: which processes, with which parameters and topics.

One place knows the topology; the launcher starts it, the plant's lockstep barrier waits on it,
every node's start gate counts its peers from it."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

from hmr_runtime.link_faults import LINK_KINDS, max_age_ns, on_grid
from hmr_runtime.node_faults import NODE_KINDS
from hmr_runtime.topics import (
    ACTUATOR_STATES,
    CLOCK,
    DAMPER_STATES,
    DIAGNOSTICS,
    ESTIMATE,
    ESTIMATOR_STATE,
    EXCITATION,
    FAULT_MARKERS,
    HIL_DRIVER_KINDS,
    LINE_STATES,
    LOCKSTEP_FAULT,
    LOCKSTEP_PROGRESS,
    MEAS_POSITION,
    MEAS_TENSIONS,
    PLANT_STATE,
    RELATIVE_MOTION,
    Topic,
    contract_for,
    kind_of,
)
from sim_nodes.models.excitation import DESIGN_SEA, jonswap_force_per_wave_amplitude
from sim_nodes.models.faults import PLANT_KINDS

from . import safeyaml
from .faults import faults_json, markers_json
from .schema import (
    AUTO,
    Entry,
    ScenarioError,
    choice,
    components,
    fault_list,
    integer,
    non_negative,
    number,
    positive,
    topic_names,
)
from .systems import NodeSpec

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["SCHEMA", "NodeSpec", "chain_depth", "close_barrier", "expected_peers", "node_specs", "override_params"]

ESTIMATOR_MODELS = ("constant_acceleration", "wave_force")
EXCITATIONS = ("regular", "bichromatic", "jonswap")

# The scenario keys of the nodes every run has - the plant's sea and body, the sensors, the
# estimator, the stepper - each becoming a node parameter in node_specs below (a system's keys
# are in its module, hmr/systems/). Dotted key -> (checker, default, help); None: derived
# (hmr.scenario._derive).
SCHEMA: dict[str, Entry] = {
    "excitation.type": (choice(EXCITATIONS), "regular", "wave force model"),
    "excitation.amplitude_kn": (
        positive(),
        25000.0,
        "regular force amplitude F0; JONSWAP: the design force of the design sea state (Hs 2 m, Tp 10 s, gamma 3.3), "
        "which fixes the hull's force transfer for every sea state",
    ),
    "excitation.frequency_rad_s": (positive(), 0.63, "regular force frequency"),
    "excitation.ramp_s": (non_negative(), 100.0, "half-cosine ramp-up of the force"),
    "excitation.components": (components(), [], "bichromatic: list of {amplitude_kn, frequency_rad_s}"),
    "excitation.hs_m": (number(0.0, 25.0, lo_open=True), 2.0, "JONSWAP significant wave height"),
    "excitation.tp_s": (number(1.0, 40.0), 10.0, "JONSWAP peak period"),
    "excitation.gamma": (number(1.0, 10.0), 3.3, "JONSWAP peak enhancement"),
    "plant.mass_t": (number(1.0, 1e7), 78500.0, "cargo mass (Table 2-2)"),
    "plant.added_mass_t": (non_negative(), None, "added mass (Table 2-3; default by axis)"),
    "plant.damping_t_s": (non_negative(), None, "linear damping (Table 2-3; default by axis)"),
    "plant.line_stiffness_kn_m": (non_negative(), None, "standard lines' stiffness (2.6; default by axis)"),
    "plant.line_pretension_kn": (non_negative(), 1000.0, "pretension of each of the two opposing line groups"),
    "plant.integrator": (choice(("RK45", "DOP853", "LSODA", "Radau", "BDF")), "RK45", "scipy solve_ivp method"),
    "sensors.position_noise_m": (non_negative(), 0.002, "relative position noise (1 sigma)"),
    "sensors.position_rate_hz": (positive(), 10.0, "position sample rate (divides exchange_rate_hz)"),
    "sensors.dropout_probability": (number(0.0, 1.0), 0.0, "probability a position sample is lost"),
    "sensors.tension_noise_kn": (non_negative(), 1.0, "load-cell noise (1 sigma)"),
    "estimator.measurement_sigma_m": (
        positive(),
        None,
        "R of the filter (default: sensors.position_noise_m, at least 1 mm)",
    ),
    "estimator.model": (
        choice(ESTIMATOR_MODELS),
        "constant_acceleration",
        "Kalman process model: constant_acceleration (white jerk) or wave_force (the cargo's equation of motion with "
        "the measured line forces, a wave-force oscillator and a slow bias; needs actuated lines)",
    ),
    "estimator.jerk_psd_m2_s5": (
        positive(),
        1e-3,
        "constant_acceleration: white-jerk spectral density (continuous time, so independent of the exchange rate)",
    ),
    "estimator.wave_frequency_rad_s": (
        positive(),
        None,
        "wave_force: the oscillator's frequency (default: the regular excitation's, the largest bichromatic "
        "component's, or 2 pi / Tp)",
    ),
    "estimator.wave_damping_ratio": (
        number(0.0, 1.0, lo_open=True),
        0.05,
        "wave_force: the oscillator's damping ratio (its bandwidth)",
    ),
    "estimator.wave_force_sigma_kn": (
        positive(),
        2000.0,
        "wave_force: stationary std of the modelled wave force (sets its process noise)",
    ),
    "estimator.bias_force_sigma_kn_sqrt_s": (
        positive(),
        10.0,
        "wave_force: random-walk intensity of the slow bias force [kN/sqrt(s)]",
    ),
    "estimator.prediction_horizon_s": (
        non_negative(),
        None,
        "wave_force: how far ahead the wave force is predicted (default: the valve time constant)",
    ),
    "estimator.gate_nis": (
        positive(),
        25.0,
        "innovation gate: a sample whose NIS exceeds this is rejected as an outlier (25 = 5 sigma)",
    ),
    "estimator.gate_max_consecutive": (
        integer(1, 1000),
        5,
        "after this many rejections in a row the next sample is taken (a real jump)",
    ),
    "faults": (
        fault_list(),
        [],
        "injected faults: a list of {kind, t_s, duration_s (default: to the end), [target,] parameters} - "
        "the position sensor's and a load cell's (sim_nodes/models/faults.py), a valve's "
        "(control_nodes/core/valve.py); a load cell's or valve's names its actuator (target); docs/faults.md",
    ),
    "qos.best_effort_topics": (
        topic_names(),
        AUTO,
        "topics whose subscriptions (and the recorder's) take best effort, so a hardware driver's "
        "best-effort writer (sensor-data QoS) matches them as well as the simulator's reliable one; "
        "auto: in --mode realtime the HIL boundary (what the sensors and valve drivers publish: the "
        "position, the load cells, each valve's state), in lockstep none (a sample lost on one stalls "
        "the step until lockstep.timeout_s names it); [] none",
    ),
    "lockstep.timeout_s": (
        number(0.0, 3600.0, lo_open=True),
        20.0,
        "wall time a node may take to answer one step before it is named as faulty",
    ),
    "realtime.max_missed_fraction": (
        number(0.0, 1.0),
        0.01,
        "real-time mode: the share of steps that may miss their deadline (an input late, or the plant "
        "behind) before the run fails (exit 4)",
    ),
    "lockstep.step_budget_s": (
        number(0.0, 3600.0, lo_open=True),
        20.0,
        "wall time the plant's own step may take before it is a named fault (a watchdog in the plant)",
    ),
    "lockstep.startup_timeout_s": (
        number(0.0, 3600.0, lo_open=True),
        60.0,
        "wall time for every node to start and match its peers",
    ),
}


SUPERVISOR_NODE = "supervisor"  # (every system's supervisor's node name)
SIMULATOR = ("plant", "sensors")  # the simulator's nodes (a rehearsal replays them from the bag; no link faults)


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
        [CLOCK, RELATIVE_MOTION, PLANT_STATE, EXCITATION, LINE_STATES, LOCKSTEP_PROGRESS, LOCKSTEP_FAULT]
        + ([ACTUATOR_STATES] if act else [])
        + ([DAMPER_STATES] if system.has_damper_states else [])
        + ([FAULT_MARKERS] if v["faults"] else [])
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
        "step_budget_s": v["lockstep.step_budget_s"],
        "faults_json": faults_json(v["faults"], PLANT_KINDS),
        # (every fault of the list, whatever node applies it: the ground truth on /sim/faults)
        "fault_markers_json": markers_json(v["faults"], int(round(sc.dt_s * 1e9)), v["exchange_rate_hz"]),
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
                "faults_json": faults_json(v["faults"]),
            },
            [MEAS_POSITION] + ([MEAS_TENSIONS] if act else []),
            [PLANT_STATE] + ([LINE_STATES] if act else []),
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
    specs += system.nodes(sc)
    for s in specs:  # the process faults of the node each names (hmr_runtime.node_faults)
        mine = [
            {"kind": f["kind"], "start_s": f["t_s"], "end_s": None}
            for f in v["faults"]
            if f["kind"] in NODE_KINDS and f["target"] == s.name
        ]
        if mine:
            s.params["node_faults_json"] = json.dumps(mine)
    for s in specs:  # the supervisor watches every other node (deadlines in real time, lifecycle)
        if s.name == SUPERVISOR_NODE:
            watched = [x for x in specs if x.answer is not None and x.name not in ("plant", s.name)]
            s.params["watched_nodes"] = [x.name for x in watched]
            # (an empty list cannot be a typed ROS parameter: "" stands for none)
            s.params["watched_loss_tolerated"] = [x.name for x in watched if x.fail_safe_on_loss] or [""]
    links = [(i, f) for i, f in enumerate(v["faults"]) if f["kind"] in LINK_KINDS]
    for s in specs:  # a topic's faults, to every control-stack node that takes it (hmr_runtime.link_faults)
        if s.name in SIMULATOR:
            continue
        takes = {t.name for t in s.subscribes}
        dt_ns, rate = int(round(sc.dt_s * 1e9)), v["exchange_rate_hz"]
        mine = [  # (in integer nanoseconds on the steps' grid: hmr_runtime.link_faults.on_grid)
            {
                "kind": f["kind"],
                "topic": f["topic"],
                "index": i,
                "start_ns": on_grid(f["t_s"], dt_ns, rate),
                "end_ns": on_grid(f["t_s"] + f["duration_s"], dt_ns, rate) if "duration_s" in f else None,
                "params": {"delay_ns": round(f["delay_s"] * rate) * dt_ns}
                if f["kind"] == "message_delay"
                else {k: f[k] for k in LINK_KINDS[f["kind"]]},
            }
            for i, f in links
            if f["topic"] in takes
        ]
        if mine:
            s.params["link_faults_json"] = json.dumps(
                {"max_age_ns": max_age_ns(sc.dt_s), "seed": v["seed"], "faults": mine}
            )
    return specs


def best_effort_topics(sc: Scenario, specs: list[NodeSpec]) -> list[str]:
    """qos.best_effort_topics as the run takes it: a list as given; auto - in real time the HIL
    boundary, every topic the graph's hardware-driver stand-ins publish (HIL_DRIVER_KINDS), so a
    rig's driver publishing them with sensor-data QoS is read as the simulator's is; in lockstep
    none (a lost sample would stall its step)."""
    v = sc["qos.best_effort_topics"]
    if v != AUTO:
        return list(v)
    if sc["mode"] != "realtime":
        return []
    return sorted({t for s in specs if kind_of(s.name) in HIL_DRIVER_KINDS for t, _ in s.publishes if
                   t != DIAGNOSTICS.name and not contract_for(t).latched})  # fmt: skip


def link_topics(specs: list[NodeSpec]) -> set[str]:
    """The topics a link fault may name: those a node of the control stack takes (the links of a
    rig's network; the simulator's own inputs are its physics, and a fault there would be hidden
    by the sensors node's fresh stamps); not the clock, nor the run's own reports."""
    out = {t.name for s in specs if s.name not in SIMULATOR for t in s.subscribes}
    return {t for t in out if t != CLOCK.name and not t.startswith("/hmr/")}


def close_barrier(specs: list[NodeSpec], extra: tuple[tuple[str, Topic, bool], ...] = ()) -> None:
    """Give the plant (specs[0]) its lockstep barrier: every node's answer (and the extra answers,
    (node, topic, fail-safe on loss): the recorder's), subscribed to, and the nodes whose /hmr/ready
    it waits for."""
    plant = specs[0]
    answers = [(s.name, s.answer, s.fail_safe_on_loss) for s in specs if s.answer is not None] + list(extra)
    for _, answer, _ in answers:
        if answer not in plant.subscribes:
            plant.subscribes.append(answer)
    plant.params.update(
        barrier_nodes=[n for n, _, _ in answers],
        barrier_topics=[t.name for _, t, _ in answers],
        barrier_types=[t.type for _, t, _ in answers],
        barrier_fail_safe=[bool(f) for _, _, f in answers],
    )
    plant.params["ready_nodes"] = [s.name for s in specs[1:]] + [n for n, _, _ in extra]


def chain_depth(specs: list[NodeSpec]) -> int:
    """Hops of one lockstep step: the longest chain of answers from the plant's state back to the
    plant (the standard system: plant -> sensors -> estimator -> supervisor -> plant: 4; Lee's
    loop: plant -> sensors -> estimator -> allocator -> actuator -> valve -> plant: 6)."""
    plant = specs[0]
    depth = {plant.name: 0}
    for s in specs[1:]:  # chain order: a node's inputs come from nodes before it
        feeders = [o for o in specs if o.name in depth and any(t in o.publishes for t in s.subscribes)]
        depth[s.name] = 1 + max(depth[o.name] for o in feeders)
    return 1 + max(depth[s.name] for s in specs if s.answer is not None and s.name != plant.name)


def expected_peers(specs: list[NodeSpec], *, recorder: bool = True) -> dict[str, dict[str, int]]:
    """For each node: topic -> number of matched peers its endpoint on that topic must see before
    the run starts (subscribers for its publishers, publishers for its subscriptions). The recorder
    subscribes to every topic; the clock owner (specs[0]: the plant, or a rehearsal's bag source)
    subscribes to every answer topic for its barrier."""
    owner = specs[0].name
    subs: dict[str, set[str]] = {}
    pubs: dict[str, set[str]] = {}
    for s in specs:
        for t, _ in s.publishes:
            pubs.setdefault(t, set()).add(s.name)
        for t, _ in s.subscribes:
            subs.setdefault(t, set()).add(s.name)
        if s.answer is not None and s.name != owner:
            subs.setdefault(s.answer[0], set()).add(owner)
    out: dict[str, dict[str, int]] = {}
    for s in specs:
        peers: dict[str, int] = {}
        for t, _ in s.publishes:
            peers[t] = len(subs.get(t, set()) - {s.name}) + (1 if recorder else 0)
        for t, _ in s.subscribes:
            peers[t] = len(pubs.get(t, set()) - {s.name})
        out[s.name] = peers
    return out


# Node parameters --param may not set: the step and the run's timing, which every node must share
# and the launcher, the DDS lease and the summary derive from the scenario (strings - choices, ids,
# types - and empty lists are refused too)
RUN_SHAPING = frozenset(
    {"dt_s", "n_steps", "mode", "lockstep_timeout_s", "startup_timeout_s", "step_budget_s", "position_decimation"}
)


# Node parameters other nodes' parameters are derived from (hmr.graph.node_specs): --param would
# set one without the others; the scenario key sets them together
DERIVED_FROM = {
    "position_noise_m": "sensors.position_noise_m: the estimator's measurement noise, the supervisor's frozen-sensor "
    "monitor",
    "tension_noise_n": "sensors.tension_noise_kn: the estimator's force noise, the supervisor's frozen-sensor and "
    "parted-line monitors",
}


def override_params(specs: list[NodeSpec], items: list[str] | tuple[str, ...]) -> list[str]:
    """`--param NODE.KEY=VALUE` (repeatable): set a node's ROS parameter in its params file, past
    the scenario (a ros2_control user's `-p`). NODE must be a node of the graph, KEY one of its
    parameters, VALUE (YAML) of the parameter's type (an int for a float is taken); ScenarioError
    names what is wrong. Returns the overrides as applied, for the run's record."""
    by_name = {s.name: s for s in specs}
    done = []
    for item in items:
        head, sep, raw = item.partition("=")
        node, dot, key = head.strip().partition(".")
        if not sep or not dot or not node or not key:
            raise ScenarioError(f"--param {item!r}: expected NODE.KEY=VALUE (e.g. allocator.kp_n_m=2.0e6)")
        spec = by_name.get(node)
        if spec is None:
            raise ScenarioError(f"--param {item!r}: no node {node!r} in this graph (nodes: {', '.join(by_name)})")
        if key not in spec.params:
            raise ScenarioError(
                f"--param {item!r}: node {node} has no parameter {key!r} (it has: {', '.join(sorted(spec.params))})"
            )
        old = spec.params[key]
        if key in DERIVED_FROM:
            raise ScenarioError(
                f"--param {item!r}: other nodes are set from {node}.{key} ({DERIVED_FROM[key]}); set it in the "
                "scenario (--set), which gives them the same value"
            )
        if (
            key in RUN_SHAPING
            or isinstance(old, str)
            or old is None
            or (isinstance(old, list) and (not old or any(isinstance(e, str) for e in old)))
        ):
            raise ScenarioError(
                f"--param {item!r}: {node}.{key} shapes the run (its timing, its structure, a choice or an id), "
                "not a tuning value; set it in the scenario (--set), where it is checked with what depends on it"
            )
        try:
            value = safeyaml.loads(raw) if raw.strip() else ""
        except safeyaml.SafeYAMLError as e:
            raise ScenarioError(f"--param {item!r}: {e}") from None
        if isinstance(old, list) and (not isinstance(value, list) or len(value) != len(old)):
            raise ScenarioError(f"--param {item!r}: expected a list of {len(old)}, as the parameter is ({old!r})")
        spec.params[key] = _same_type(item, old, value)
        done.append(f"{node}.{key}={spec.params[key]!r}")
    return done


def _same_type(item: str, old: Any, new: Any) -> Any:
    """new as old's type (bool, int, float, str, or a list of one of them), or ScenarioError."""

    def one(o: Any, v: Any) -> Any:
        if isinstance(o, bool) or isinstance(v, bool):
            if isinstance(o, bool) and isinstance(v, bool):
                return v
        elif isinstance(o, float) and isinstance(v, int | float):
            if math.isfinite(float(v)):
                return float(v)
        elif isinstance(o, int) and isinstance(v, int):
            return v
        elif isinstance(o, str) and isinstance(v, str):
            return v
        kind = {bool: "a bool (true/false)", int: "an int", float: "a finite number", str: "a string"}[type(o)]
        raise ScenarioError(f"--param {item!r}: {v!r} is not {kind}, as the parameter is")

    if isinstance(old, list):
        return [one(o, v) for o, v in zip(old, new, strict=True)]
    return one(old, new)
