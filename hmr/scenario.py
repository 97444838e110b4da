"""Scenario files: load YAML, apply --set overrides, validate every key, convert to SI once.

Scenario files speak the thesis's units (kN, t, t/s, kN/m); everything downstream is SI.
Invalid input raises ScenarioError naming the key, the value and what is allowed."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

SYSTEMS = ("standard", "line_tension_ideal", "line_tension", "clamping")
MEDIA = ("hydraulic", "pneumatic")
FORCE_CONTROLLERS = ("p", "ff_pi")
ESTIMATOR_MODELS = ("constant_acceleration", "wave_force")
AXES = ("surge", "sway")
EXCITATIONS = ("regular", "bichromatic", "jonswap")
MODES = ("lockstep", "realtime")

# SPEC section 2 (thesis Tables 2-2, 2-3, section 2.6).
AXIS_DEFAULTS = {
    "surge": {"added_mass_t": 7500.0, "damping_t_s": 1.0, "line_stiffness_kn_m": 4000.0},
    "sway": {"added_mass_t": 80000.0, "damping_t_s": 131.4, "line_stiffness_kn_m": 1150.0},
}


class ScenarioError(ValueError):
    """A scenario key has a value that is not allowed."""


# ----------------------------------------------------------------------------------------------
# Schema: dotted key -> (checker, default, help). A default of None means "derived" (see _derive).
Checker = Callable[[str, Any], Any]


def _num(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{key} = {v!r}: expected a number, got {type(v).__name__}")
    f = float(v)
    if not math.isfinite(f):
        raise ScenarioError(f"{key} = {v!r}: must be a finite number")
    return f


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False) -> Checker:
    def check(key: str, v: Any) -> float:
        f = _num(key, v)
        if lo is not None and (f <= lo if lo_open else f < lo):
            raise ScenarioError(
                f"{key} = {v!r}: must be {'>' if lo_open else '>='} {lo:g}"
                + (f" and <= {hi:g}" if hi is not None else "")
            )
        if hi is not None and f > hi:
            raise ScenarioError(f"{key} = {v!r}: must be <= {hi:g}")
        return f

    return check


def positive() -> Checker:
    return number(0.0, lo_open=True)


def non_negative() -> Checker:
    return number(0.0)


def integer(lo: int | None = None) -> Checker:
    def check(key: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{key} = {v!r}: expected an integer, got {type(v).__name__}")
        if lo is not None and v < lo:
            raise ScenarioError(f"{key} = {v!r}: must be >= {lo}")
        return v

    return check


def choice(options: tuple[str, ...]) -> Checker:
    def check(key: str, v: Any) -> str:
        if not isinstance(v, str) or v not in options:
            raise ScenarioError(f"{key} = {v!r}: must be one of {', '.join(options)}")
        return v

    return check


def text() -> Checker:
    def check(key: str, v: Any) -> str:
        if not isinstance(v, str) or not v.replace("_", "").replace("-", "").isalnum():
            raise ScenarioError(f"{key} = {v!r}: must be a name of letters, digits, '_' or '-'")
        return v

    return check


def components() -> Checker:
    def check(key: str, v: Any) -> list[dict[str, float]]:
        if not isinstance(v, list):
            raise ScenarioError(f"{key} = {v!r}: expected a list of {{amplitude_kn, frequency_rad_s}}")
        out = []
        for i, c in enumerate(v):
            if not isinstance(c, dict) or set(c) != {"amplitude_kn", "frequency_rad_s"}:
                raise ScenarioError(f"{key}[{i}] = {c!r}: expected exactly the keys amplitude_kn, frequency_rad_s")
            out.append(
                {
                    "amplitude_kn": positive()(f"{key}[{i}].amplitude_kn", c["amplitude_kn"]),
                    "frequency_rad_s": positive()(f"{key}[{i}].frequency_rad_s", c["frequency_rad_s"]),
                }
            )
        return out

    return check


SCHEMA: dict[str, tuple[Checker, Any, str]] = {
    "name": (text(), None, "run name (default: the file's stem)"),
    "description": (lambda k, v: str(v), "", "free text"),
    "system": (choice(SYSTEMS), "standard", "which motion reduction system"),
    "axis": (choice(AXES), "sway", "the one degree of freedom"),
    "duration_s": (positive(), 600.0, "simulated time"),
    "seed": (integer(0), 1, "seed of every random draw (sensor noise, dropouts, JONSWAP phases)"),
    "mode": (choice(MODES), "lockstep", "lockstep: deterministic, as fast as it goes; realtime: wall clock"),
    "exchange_rate_hz": (positive(), 50.0, "plant <-> graph exchange rate (internal steps are adaptive)"),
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
    "excitation.hs_m": (positive(), 2.0, "JONSWAP significant wave height"),
    "excitation.tp_s": (positive(), 10.0, "JONSWAP peak period"),
    "excitation.gamma": (number(1.0, 10.0), 3.3, "JONSWAP peak enhancement"),
    "plant.mass_t": (positive(), 78500.0, "cargo mass (Table 2-2)"),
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
        integer(1),
        5,
        "after this many rejections in a row the next sample is taken (a real jump)",
    ),
    "controller.kp_kn_m": (non_negative(), 2000.0, "PID proportional gain"),
    "controller.ki_kn_m_s": (non_negative(), 50.0, "PID integral gain"),
    "controller.kd_kn_s_m": (non_negative(), 100000.0, "PID derivative gain (on estimated velocity)"),
    "controller.integral_limit_kn": (non_negative(), 1000.0, "anti-windup clamp on the integral force"),
    "controller.setpoint_m": (number(-1.0, 1.0), 0.0, "relative position set point"),
    "controller.virtual_mass_t": (
        non_negative(),
        0.0,
        "beyond Lee: acceleration feedback F = -m_v a (a virtual added mass)",
    ),
    "controller.wave_feedforward_gain": (
        number(0.0, 1.0),
        0.0,
        "beyond Lee: feedforward of this fraction of the estimated (predicted) wave force; needs estimator.model = "
        "wave_force",
    ),
    "controller.force_limit_kn": (
        positive(),
        None,
        "output limit of the force demand (default: what the allocator can deliver, front or aft)",
    ),
    "allocator.min_tension_kn": (non_negative(), 100.0, "tension every actuator keeps on its lines (no slack)"),
    "allocator.bias_tension_kn": (
        non_negative(),
        0.0,
        "per actuator at zero demand above the minimum: the smooth front/aft hand-over (0: switch one side on)",
    ),
    "allocator.max_line_tension_kn": (
        positive(),
        1800.0,
        "setpoint ceiling per line (the 2,000 kN SWL less a margin for the force loop's overshoot)",
    ),
    "allocator.max_tension_rate_kn_s": (
        non_negative(),
        0.0,
        "setpoint rate limit per actuator, what valve and cylinder can follow (0: none)",
    ),
    "actuators.front": (integer(1), 2, "actuators pulling toward +axis"),
    "actuators.aft": (integer(1), 2, "actuators pulling toward -axis"),
    "actuators.max_tension_kn": (positive(), 4000.0, "per actuator (2 lines x 2,000 kN safe working load)"),
    "actuators.max_tension_rate_kn_s": (positive(), 20000.0, "ideal stand-in: tension rate at full valve opening"),
    "actuators.force_kp_per_kn": (positive(), 2.5e-4, "force loop P gain: valve fraction per kN of tension error"),
    "actuators.medium": (
        choice(MEDIA),
        "hydraulic",
        "line_tension: cylinder medium (hydraulic: Tellus S2 V32; pneumatic: nitrogen)",
    ),
    "actuators.lines_per_actuator": (integer(1), 2, "line_tension: Dyneema lines per actuator (EA 100,000 kN each)"),
    "actuators.front_line_length_m": (positive(), 58.0, "line_tension: line length of the front actuators (Table 5-2)"),
    "actuators.aft_line_length_m": (positive(), 35.0, "line_tension: line length of the aft actuators (Table 5-2)"),
    "actuators.controller": (
        choice(FORCE_CONTROLLERS),
        "p",
        "line_tension force loop: p (thesis 5-4) or ff_pi (feedforward + PI + spool lead)",
    ),
    "actuators.force_kp_m_per_n": (
        positive(),
        1e-5,
        "line_tension P gain, thesis units: valve opening [m of the 0.1 m orifice] per N",
    ),
    "tracking.demand": (
        choice(("none", "sinusoid", "thesis")),
        "none",
        "line_tension: none (Lee's loop) or a demanded tension for actuator front_1, cargo moved along "
        "tracking.cargo_amplitude_m (5.4, 5.5)",
    ),
    "tracking.f_min_kn": (non_negative(), 10.0, "tracking: minimum demanded tension"),
    "tracking.f_amp_kn": (non_negative(), 1500.0, "tracking sinusoid: F_min + F_amp (1 + sin w t)"),
    "tracking.f_peak_kn": (non_negative(), 4000.0, "tracking thesis-like: F_min + max(0, F_peak sin w t)"),
    "tracking.frequency_rad_s": (positive(), 0.63, "tracking: frequency of the demand and of the cargo motion"),
    "tracking.cargo_amplitude_m": (non_negative(), 0.0, "tracking: cargo surges -A sin(w t) (0: held)"),
    "bank.volume_m3": (non_negative(), 0.0, "line_tension pressure bank volume (0: an ideal 300 bar supply)"),
    "bank.precharge_bar": (positive(), 150.0, "hydraulic pressure bank: gas pre-charge"),
    "bank.pump_power_mw": (positive(), 5.0, "pressure bank pump power (delivers power / pressure)"),
    "bank.pump_max_flow_m3_s": (positive(), 1.0, "pressure bank pump: the most it delivers, whatever the power"),
    "bank.return_volume_m3": (
        non_negative(),
        0.0,
        "pneumatic closed loop: low-pressure return tank the compressor draws from (0: vent to atmosphere)",
    ),
    "bank.return_precharge_bar": (positive(), 2.0, "pneumatic closed loop: return tank starting pressure"),
    "valves.time_constant_s": (
        non_negative(),
        None,
        "spool first-order lag (5-22); default 0.5 s for line_tension (the thesis's), 0.05 s for the stand-in",
    ),
    "valves.rate_limit_per_s": (non_negative(), 0.0, "spool rate limit, fraction of full opening per s (0: none)"),
    "valves.stale_timeout_s": (positive(), 0.5, "realtime mode: a valve closes when its command is older than this"),
    "clamping.devices_per_side": (integer(1), 5, "damping devices on each side of the cargo"),
    "clamping.open_diameter_m": (positive(), 0.05, "control-valve diameter while open (Table D-1)"),
    "clamping.close_start_s": (non_negative(), 100.0, "the control valves start closing (Figure 4-19)"),
    "clamping.close_end_s": (positive(), 700.0, "the control valves are closed (linear in diameter)"),
    "clamping.relief_bar": (positive(), 300.0, "relief valve chamber 1 -> 2 opens at (fully open 50 bar above)"),
    "clamping.fender_precompression_m": (non_negative(), 0.1, "fender pre-compression at installation (4.5)"),
    "clamping.accumulator_precharge_bar": (positive(), 4.0, "accumulator gas pre-charge (not in the thesis)"),
    "clamping.piston_mass_t": (positive(), 5.0, "piston, rod and pad mass (not in the thesis)"),
    "supervisor.fault_at_s": (
        number(-1.0),
        -1.0,
        "clamping: inject a supervisor fault at this sim time, the clamp valves close (-1: none)",
    ),
    "summary.settle_after_s": (
        non_negative(),
        None,
        "start of the settled window (default: ramp + 100 s, at most half the run)",
    ),
    "lockstep.timeout_s": (
        positive(),
        20.0,
        "wall time a node may take to answer one step before it is named as faulty",
    ),
    "lockstep.startup_timeout_s": (positive(), 60.0, "wall time for every node to start and match its peers"),
}


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if not isinstance(k, str):
            raise ScenarioError(f"{prefix}{k!r}: keys must be strings")
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key not in SCHEMA:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def parse_override(item: str) -> tuple[str, Any]:
    """'excitation.amplitude_kn=8000' -> ('excitation.amplitude_kn', 8000.0); values are YAML."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: expected dotted.key=value")
    key, raw = item.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as e:
        raise ScenarioError(f"--set {key}={raw!r}: not a YAML value ({e})") from None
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
    def tracking(self) -> bool:
        return self["system"] == "line_tension" and self["tracking.demand"] != "none"

    @property
    def actuator_ids(self) -> list[str]:
        if not self["system"].startswith("line_tension"):
            return []
        if self.tracking:
            return ["front_1"]
        return [f"front_{i + 1}" for i in range(self["actuators.front"])] + [
            f"aft_{i + 1}" for i in range(self["actuators.aft"])
        ]

    def actuator_direction(self, actuator_id: str) -> int:
        return 1 if actuator_id.startswith("front") else -1

    def to_yaml(self) -> str:
        nested: dict[str, Any] = {}
        for key, v in self.values.items():
            node = nested
            parts = key.split(".")
            for p in parts[:-1]:
                node = node.setdefault(p, {})
            node[parts[-1]] = v
        return yaml.safe_dump(nested, sort_keys=False)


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
    return Scenario(values, source)


def _derive(values: dict[str, Any], default_name: str) -> None:
    if values["name"] is None:
        values["name"] = default_name
    for key, v in AXIS_DEFAULTS[values["axis"]].items():
        if values[f"plant.{key}"] is None:
            values[f"plant.{key}"] = v
    if values["estimator.measurement_sigma_m"] is None:
        values["estimator.measurement_sigma_m"] = max(values["sensors.position_noise_m"], 0.001)
    if values["valves.time_constant_s"] is None:
        values["valves.time_constant_s"] = 0.5 if values["system"] == "line_tension" else 0.05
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
    if v["bank.return_volume_m3"] > 0 and (v["actuators.medium"] != "pneumatic" or v["bank.volume_m3"] <= 0):
        raise ScenarioError(
            f"bank.return_volume_m3 = {v['bank.return_volume_m3']!r}: a closed return tank needs actuators.medium = "
            "pneumatic "
            f"and a pressure bank (bank.volume_m3 > 0); oil returns to a vented reservoir"
        )
    if v["tracking.demand"] != "none" and v["system"] != "line_tension":
        raise ScenarioError(
            f"tracking.demand = {v['tracking.demand']!r}: a tension-tracking run needs system = line_tension, not "
            f"{v['system']!r}"
        )
    if v["tracking.demand"] != "none" and v["axis"] != "surge":
        raise ScenarioError(
            f"tracking.demand = {v['tracking.demand']!r}: the line tension actuators act in surge, not {v['axis']!r}"
        )
    if v["bank.volume_m3"] > 0 and v["actuators.medium"] == "hydraulic" and v["bank.precharge_bar"] >= 300.0:
        raise ScenarioError(f"bank.precharge_bar = {v['bank.precharge_bar']!r}: must be below the 300 bar set pressure")
    if v["system"] != "standard" and v["allocator.min_tension_kn"] >= v["actuators.max_tension_kn"]:
        raise ScenarioError(
            f"allocator.min_tension_kn = {v['allocator.min_tension_kn']!r}: must be < actuators.max_tension_kn = "
            f"{v['actuators.max_tension_kn']!r}"
        )
    if v["estimator.model"] == "wave_force" and not v["system"].startswith("line_tension"):
        raise ScenarioError(
            "estimator.model = wave_force: needs the measured line forces of a line_tension system, not system = "
            f"{v['system']!r}"
        )
    if v["controller.wave_feedforward_gain"] > 0 and v["estimator.model"] != "wave_force":
        raise ScenarioError(
            f"controller.wave_feedforward_gain = {v['controller.wave_feedforward_gain']!r}: needs estimator.model = "
            "wave_force (the wave force is estimated there)"
        )
    if (
        v["system"].startswith("line_tension")
        and v["allocator.min_tension_kn"] >= v["actuators.lines_per_actuator"] * v["allocator.max_line_tension_kn"]
    ):
        raise ScenarioError(
            f"allocator.min_tension_kn = {v['allocator.min_tension_kn']!r}: must be below actuators.lines_per_actuator "
            "x allocator.max_line_tension_kn"
        )
    if v["clamping.close_end_s"] <= v["clamping.close_start_s"]:
        raise ScenarioError(
            f"clamping.close_end_s = {v['clamping.close_end_s']!r}: must be > clamping.close_start_s = "
            f"{v['clamping.close_start_s']!r}"
        )
    if v["duration_s"] * v["exchange_rate_hz"] < 2:
        raise ScenarioError(f"duration_s = {v['duration_s']!r}: shorter than two exchange steps")


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping of keys, got {type(raw).__name__}")
    flat = _flatten(raw)
    for item in overrides:
        key, value = parse_override(item)
        flat[key] = value
    return validate(flat, source=str(path), default_name=path.stem)
