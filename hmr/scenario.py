"""Scenario files: load YAML, apply --set overrides, validate every key, convert to SI once.

Scenario files speak the thesis's units (kN, t, t/s, kN/m); everything downstream is SI.
Invalid input raises ScenarioError naming the key, the value and what is allowed."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hmr_runtime.link_faults import LINK_KINDS
from hmr_runtime.node_faults import NODE_KINDS
from sim_nodes.models.faults import PLANT_KIND_PLANTS

from . import graph, safeyaml, systems
from .graph import ESTIMATOR_MODELS, EXCITATIONS  # noqa: F401  (public names here too)
from .schema import (  # noqa: F401  (ScenarioError and the checkers are this module's public names too)
    Checker,
    Entry,
    ScenarioError,
    choice,
    components,
    integer,
    non_negative,
    number,
    positive,
    text,
)
from .systems.line_tension_ideal import direction

AXES = ("surge", "sway")
MAX_STEPS = 10_000_000  # exchange steps of one run (about 2 days of sim time at 50 Hz)
SEED_MAX = 2**63 - 1  # the nodes' seed parameter is a ROS int64
MODES = ("lockstep", "realtime")

# SPEC section 2 (thesis Tables 2-2, 2-3, section 2.6).
AXIS_DEFAULTS = {
    "surge": {"added_mass_t": 7500.0, "damping_t_s": 1.0, "line_stiffness_kn_m": 4000.0},
    "sway": {"added_mass_t": 80000.0, "damping_t_s": 131.4, "line_stiffness_kn_m": 1150.0},
}

# The run's own keys (what runs, for how long, how often, which seed; the summary's window). The
# keys of the nodes every run has are declared beside those nodes (hmr.graph.SCHEMA), each
# system's in its module (hmr/systems/). Dotted key -> (checker, default, help); None: derived.
COMMON_SCHEMA: dict[str, Entry] = {
    "name": (text(), None, "run name (default: the file's stem)"),
    "description": (lambda k, v: str(v), "", "free text"),
    "system": (choice(tuple(systems.REGISTRY)), "standard", "which motion reduction system (hmr/systems/)"),
    "axis": (choice(AXES), "sway", "the one degree of freedom"),
    "duration_s": (number(0.0, 1e6, lo_open=True), 600.0, "simulated time"),
    "seed": (integer(0, SEED_MAX), 1, "seed of every random draw (sensor noise, dropouts, JONSWAP phases)"),
    "mode": (choice(MODES), "lockstep", "lockstep: deterministic, as fast as it goes; realtime: wall clock"),
    "exchange_rate_hz": (
        number(0.0, 1000.0, lo_open=True),
        50.0,
        "plant <-> graph exchange rate (internal steps are adaptive)",
    ),
    "summary.settle_after_s": (
        non_negative(),
        None,
        "start of the settled window (default: ramp + 100 s, at most half the run; a file's, when "
        "--set duration_s leaves it beyond the run, at the same fraction of the shorter run)",
    ),
}

# Every key: the run's (above), the common nodes' (hmr.graph: plant, sensors, estimator, stepper,
# beside the parameters they become), each system's (hmr/systems/).
SCHEMA: dict[str, Entry] = {**COMMON_SCHEMA, **graph.SCHEMA, **systems.SCHEMA}


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if not isinstance(k, str):
            raise ScenarioError(f"{prefix}{k!r}: keys must be strings")
        key = f"{prefix}{k}"
        inner = _flatten(v, key + ".") if isinstance(v, dict) and key not in SCHEMA else {key: v}
        for k in inner:
            if k in out:
                raise ScenarioError(f"{k}: given twice (nested and dotted)")
        out.update(inner)
    return out


def parse_override(item: str) -> tuple[str, Any]:
    """'excitation.amplitude_kn=8000' -> ('excitation.amplitude_kn', 8000.0); values are YAML."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: expected dotted.key=value")
    key, raw = item.split("=", 1)
    try:
        value = safeyaml.loads(raw) if raw.strip() else ""
    except safeyaml.SafeYAMLError as e:
        raise ScenarioError(f"--set {key}={raw!r}: {e}") from None
    return key.strip(), value


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: `values` holds every schema key (defaults filled, scenario units);
    the properties give SI quantities."""

    values: dict[str, Any]
    source: str

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    @property
    def name(self) -> str:
        return str(self.values["name"])

    # SI views --------------------------------------------------------------------------------
    @property
    def total_mass_kg(self) -> float:
        return (self["plant.mass_t"] + self["plant.added_mass_t"]) * 1e3

    @property
    def damping_n_s_m(self) -> float:
        return self["plant.damping_t_s"] * 1e3

    @property
    def line_stiffness_n_m(self) -> float:
        return self["plant.line_stiffness_kn_m"] * 1e3

    @property
    def dt_s(self) -> float:
        return 1.0 / self["exchange_rate_hz"]

    @property
    def n_steps(self) -> int:
        return int(round(self["duration_s"] * self["exchange_rate_hz"]))

    @property
    def system(self) -> systems.System:
        """The system's registry entry (hmr/systems/)."""
        return systems.get(self["system"])

    @property
    def tracking(self) -> bool:
        return self.system.tracking(self.values)

    @property
    def actuator_ids(self) -> list[str]:
        return self.system.actuator_ids(self.values)

    def actuator_direction(self, actuator_id: str) -> int:
        return direction(actuator_id)

    def to_yaml(self) -> str:
        nested: dict[str, Any] = {}
        for key, v in self.values.items():
            node = nested
            parts = key.split(".")
            for p in parts[:-1]:
                node = node.setdefault(p, {})
            node[parts[-1]] = v
        return safeyaml.dumps(nested)  # (read back the same by safeyaml.loads)


def validate(raw: dict[str, Any], *, source: str = "<dict>", default_name: str = "run") -> Scenario:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: a scenario is a mapping of keys, got {type(raw).__name__}")
    flat = _flatten(raw)
    values: dict[str, Any] = {}
    for key, v in flat.items():
        if key not in SCHEMA:
            near = sorted(k for k in SCHEMA if k.split(".")[0] == key.split(".")[0])
            hint = (
                f"; keys under '{key.split('.')[0]}': {', '.join(near)}"
                if near
                else f"; top-level keys: {', '.join(sorted({k.split('.')[0] for k in SCHEMA}))}"
            )
            raise ScenarioError(f"{key}: unknown key{hint}")
        if v is None:
            raise ScenarioError(f"{key} = null: a value is required")
        values[key] = SCHEMA[key][0](key, v)
    for key, (_, default, _) in SCHEMA.items():
        values.setdefault(key, copy.deepcopy(default))
    _derive(values, default_name)
    _check_consistency(values)
    sc = Scenario(values, source)
    node_faults = [(i, f) for i, f in enumerate(values["faults"]) if f["kind"] in NODE_KINDS]
    links = [(i, f) for i, f in enumerate(values["faults"]) if f["kind"] in LINK_KINDS]
    if links:
        taken = graph.link_topics(graph.node_specs(sc))
        for i, f in links:
            if f["topic"] not in taken:
                raise ScenarioError(
                    f"faults[{i}].topic = {f['topic']!r}: no node of this run's graph takes it (a link fault acts "
                    f"at its subscribers: {', '.join(sorted(taken))})"
                )
    if node_faults:
        names = [s.name for s in graph.node_specs(sc)]
        for i, f in node_faults:
            if f["target"] not in names[1:]:  # (not the plant: the clock owner's end is the run's)
                raise ScenarioError(
                    f"faults[{i}].target = {f['target']!r}: not a node of this run's graph but the plant "
                    f"({', '.join(names[1:])})"
                )
    return sc


def _derive(values: dict[str, Any], default_name: str) -> None:
    if values["name"] is None:
        values["name"] = default_name
    for key, v in AXIS_DEFAULTS[values["axis"]].items():
        if values[f"plant.{key}"] is None:
            values[f"plant.{key}"] = v
    if values["estimator.measurement_sigma_m"] is None:
        values["estimator.measurement_sigma_m"] = max(values["sensors.position_noise_m"], 0.001)
    for key, default in {**systems.System.defaults, **systems.get(values["system"]).defaults}.items():
        if values[key] is None:
            values[key] = default
    if values["estimator.wave_frequency_rad_s"] is None:
        if values["excitation.type"] == "jonswap":
            values["estimator.wave_frequency_rad_s"] = 2.0 * math.pi / values["excitation.tp_s"]
        elif values["excitation.type"] == "bichromatic" and values["excitation.components"]:
            values["estimator.wave_frequency_rad_s"] = max(
                values["excitation.components"], key=lambda c: c["amplitude_kn"]
            )["frequency_rad_s"]
        else:
            values["estimator.wave_frequency_rad_s"] = values["excitation.frequency_rad_s"]
    if values["estimator.prediction_horizon_s"] is None:
        values["estimator.prediction_horizon_s"] = values["valves.time_constant_s"]
    if values["controller.force_limit_kn"] is None:  # what the allocator can deliver one way
        max_act = min(
            values["actuators.max_tension_kn"],
            values["actuators.lines_per_actuator"] * values["allocator.max_line_tension_kn"],
        )
        values["controller.force_limit_kn"] = max(
            min(values["actuators.front"], values["actuators.aft"]) * (max_act - values["allocator.min_tension_kn"]),
            1.0,
        )
    if values["supervisor.position_timeout_s"] is None:  # 0.5 s, at least 5 of the sensor's periods
        values["supervisor.position_timeout_s"] = max(0.5, 5.0 / values["sensors.position_rate_hz"])
    if values["summary.settle_after_s"] is None:
        values["summary.settle_after_s"] = min(values["excitation.ramp_s"] + 100.0, 0.5 * values["duration_s"])


def _check_consistency(v: dict[str, Any]) -> None:
    if v["plant.mass_t"] + v["plant.added_mass_t"] <= 0:
        raise ScenarioError("plant.mass_t + plant.added_mass_t must be > 0")
    ratio = v["exchange_rate_hz"] / v["sensors.position_rate_hz"]
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            f"sensors.position_rate_hz = {v['sensors.position_rate_hz']!r}: must divide exchange_rate_hz = "
            f"{v['exchange_rate_hz']!r} (sampling happens on exchange steps)"
        )
    if v["excitation.type"] == "bichromatic" and not v["excitation.components"]:
        raise ScenarioError("excitation.components = []: a bichromatic excitation needs at least one component")
    if v["summary.settle_after_s"] >= v["duration_s"]:
        raise ScenarioError(
            f"summary.settle_after_s = {v['summary.settle_after_s']!r}: must be < duration_s = {v['duration_s']!r}"
        )
    system = systems.get(v["system"])
    ids = system.actuator_ids(v)
    for i, f in enumerate(v["faults"]):
        if f["t_s"] >= v["duration_s"]:
            raise ScenarioError(
                f"faults[{i}].t_s = {f['t_s']!r}: at or after the run's end (duration_s = {v['duration_s']!r})"
            )
        if f["kind"].startswith("position_") and system.tracking(v):
            raise ScenarioError(f"faults[{i}] ({f['kind']}): a tension-tracking run has no estimator to feed")
        modelled = PLANT_KIND_PLANTS.get(f["kind"])
        if modelled is not None and system.plant_type not in modelled:
            raise ScenarioError(
                f"faults[{i}] ({f['kind']}): modelled on the system(s) whose plant is {', '.join(modelled)}, "
                f"not system = {v['system']!r}"
            )
        if f["kind"] == "line_break" and "duration_s" in f:
            raise ScenarioError(f"faults[{i}] (line_break): a parted line stays parted (no duration_s)")
        if f["kind"] == "supply_loss" and v.get("bank.return_volume_m3", 0.0) > 0:
            raise ScenarioError(
                f"faults[{i}] (supply_loss): not with the closed nitrogen loop (bank.return_volume_m3 = "
                f"{v['bank.return_volume_m3']!r}): the gas the cylinders draw at pressure_bar while the bank is "
                "isolated would come from outside the loop, which conserves its gas"
            )
        if f["kind"] == "message_delay":
            steps = f["delay_s"] * v["exchange_rate_hz"]
            if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
                raise ScenarioError(
                    f"faults[{i}].delay_s = {f['delay_s']!r}: must be a whole number (>= 1) of exchange steps "
                    f"(1 / exchange_rate_hz = {1 / v['exchange_rate_hz']:g} s)"
                )
            if f["delay_s"] > f["t_s"]:
                raise ScenarioError(
                    f"faults[{i}].delay_s = {f['delay_s']!r}: at most t_s = {f['t_s']!r} (a message from before the "
                    "run cannot be delivered)"
                )
        if f["kind"] in LINK_KINDS and v["mode"] == "realtime":
            raise ScenarioError(
                f"faults[{i}] ({f['kind']}): a topic's faults are emulated in lockstep (a receiver sampling each "
                "step); in --mode realtime the transport's own delays and losses are what /diagnostics measures"
            )
        if f["kind"] in LINK_KINDS:
            continue  # (its topic, one a node of the graph takes: checked in validate, once the graph is known)
        if f["kind"] in NODE_KINDS:
            if "duration_s" in f:
                raise ScenarioError(f"faults[{i}] ({f['kind']}): lasts to the end of the run (no duration_s)")
            continue  # (its target, a node of the graph: checked in validate, once the graph is known)
        if "target" in f and f["target"] not in ids:
            raise ScenarioError(
                f"faults[{i}].target = {f['target']!r}: not an actuator (valve, load cell) of this run "
                f"(system {v['system']}: {', '.join(ids) if ids else 'none'})"
            )
    if v["estimator.model"] == "wave_force" and not system.actuated:
        raise ScenarioError(
            "estimator.model = wave_force: needs the measured line forces of a line_tension system, not system = "
            f"{v['system']!r}"
        )
    if v["controller.wave_feedforward_gain"] > 0 and v["estimator.model"] != "wave_force":
        raise ScenarioError(
            f"controller.wave_feedforward_gain = {v['controller.wave_feedforward_gain']!r}: needs estimator.model = "
            "wave_force (the wave force is estimated there)"
        )
    if v["duration_s"] * v["exchange_rate_hz"] < 2:
        raise ScenarioError(f"duration_s = {v['duration_s']!r}: shorter than two exchange steps")
    if v["duration_s"] * v["exchange_rate_hz"] > MAX_STEPS:
        raise ScenarioError(
            f"duration_s = {v['duration_s']!r} at exchange_rate_hz = {v['exchange_rate_hz']!r}: more than "
            f"{MAX_STEPS:.0e} exchange steps (split the run)"
        )
    for check in systems.SECTION_CHECKS:
        check(v)
    system.check(v)


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    try:
        raw = safeyaml.load_file(path)
    except safeyaml.SafeYAMLError as e:
        raise ScenarioError(f"{path}: {e}") from None
    if raw is None:
        raise ScenarioError(f"{path}: empty; a scenario is a mapping of keys (at least `system: ...`)")
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping of keys, got {type(raw).__name__}")
    flat = _flatten(raw)
    given = dict(flat)
    for item in overrides:
        key, value = parse_override(item)
        flat[key] = value
    _settle_follows_duration(flat, given)
    return validate(flat, source=str(path), default_name=path.stem)


SETTLE = "summary.settle_after_s"


def _settle_follows_duration(flat: dict[str, Any], given: dict[str, Any]) -> None:
    """A run shortened with --set duration_s (and no --set of its settle window) whose file pins a
    settle window that no longer fits: the window starts at the same fraction of the run as the
    file's (a 300 s scenario settled after 160 s, run for 20 s, settles after 10.67 s)."""
    if "duration_s" not in flat or flat.get("duration_s") == given.get("duration_s"):
        return
    if flat.get(SETTLE) is None or flat.get(SETTLE) != given.get(SETTLE):  # (none pinned, or set too)
        return
    try:
        settle, old, new = (float(x) for x in (flat[SETTLE], given["duration_s"], flat["duration_s"]))
    except (KeyError, TypeError, ValueError, OverflowError):
        return  # (validate names what is wrong with them)
    if settle >= new and 0.0 < settle < old and new > 0.0:
        flat[SETTLE] = settle * new / old
