"""Build the simulator cores from flat SI parameter maps (the plant and sensors nodes' ROS
parameters; the in-process runner passes the same maps)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .clamping import ClampingPlant
from .damper import DamperParameters
from .excitation import HarmonicExcitation, bichromatic, jonswap, regular
from .ideal_actuator import IdealTensionActuator
from .line_actuator import ActuatorParameters, LineTensionActuator, SupplyBank
from .line_tension_plant import LineTensionPlant
from .lines import standard_lines
from .plant import BodyParameters, Plant1Dof
from .sensors import SENSORS_PARAMS, PositionSensor, TensionSensor, sensors_from_params  # noqa: F401 (public here too)


def excitation_from_params(p: Mapping[str, Any]) -> HarmonicExcitation:
    kind = p["excitation_type"]
    amps = list(p["excitation_amplitudes_n"])
    freqs = list(p["excitation_frequencies_rad_s"])
    ramp = float(p["excitation_ramp_s"])
    if kind == "regular":
        return regular(amps[0], freqs[0], ramp)
    if kind == "bichromatic":
        return bichromatic(amps, freqs, ramp)
    if kind == "jonswap":
        return jonswap(
            float(p["jonswap_hs_m"]),
            float(p["jonswap_tp_s"]),
            float(p["jonswap_gamma"]),
            float(p["jonswap_force_per_wave_amplitude_n_m"]),
            ramp,
            int(p["seed"]),
        )
    raise ValueError(f"excitation_type {kind!r}: must be regular, bichromatic or jonswap")


def _body(p: Mapping[str, Any]) -> BodyParameters:
    return BodyParameters(mass_kg=float(p["total_mass_kg"]), added_mass_kg=0.0, damping_n_s_m=float(p["damping_n_s_m"]))


def rigid_plant_from_params(p: Mapping[str, Any]) -> Plant1Dof:
    """The standard system: the cargo on its standard lines, nothing else."""
    lines = standard_lines(float(p["line_stiffness_n_m"]), float(p["line_pretension_n"]))
    return Plant1Dof(_body(p), excitation_from_params(p), lines, [], method=str(p["integrator"]))


def ideal_actuators_plant_from_params(p: Mapping[str, Any]) -> Plant1Dof:
    """The standard lines and one idealised tension actuator per actuator id (the stand-in)."""
    lines = standard_lines(float(p["line_stiffness_n_m"]), float(p["line_pretension_n"]))
    actuators = [
        IdealTensionActuator(
            a,
            int(d),
            float(p["actuator_max_tension_n"]),
            float(p["actuator_max_tension_rate_n_s"]),
            float(p["actuator_initial_tension_n"]),
        )
        for a, d in zip(p["actuator_ids"], p["actuator_directions"], strict=True)
    ]
    return Plant1Dof(_body(p), excitation_from_params(p), lines, actuators, method=str(p["integrator"]))


def line_tension_plant_from_params(p: Mapping[str, Any]) -> LineTensionPlant:
    """The thesis's cylinders (ch. 5): one per actuator id, on its own lines, F_min = the
    allocator's minimum tension; an optional pressure bank shared by all."""
    body = _body(p)
    medium = str(p["actuator_model"])
    ap = ActuatorParameters(medium=medium)
    act_ids = list(p["actuator_ids"])
    acts = [
        LineTensionActuator(ap, float(k), float(p["actuator_initial_tension_n"]), int(d))
        for k, d in zip(p["actuator_line_stiffnesses_n_m"], p["actuator_directions"], strict=True)
    ]
    bank = (
        SupplyBank(
            medium,
            float(p["bank_volume_m3"]),
            precharge_pa=float(p["bank_precharge_pa"]),
            pump_power_w=float(p["bank_pump_power_w"]),
            pump_max_flow_m3_s=float(p["bank_pump_max_flow_m3_s"]),
            return_volume_m3=float(p["bank_return_volume_m3"]),
            return_precharge_pa=float(p["bank_return_precharge_pa"]),
        )
        if float(p["bank_volume_m3"]) > 0
        else None
    )
    motion = velocity = None
    if p["tracking"]:
        amp, w = float(p["tracking_cargo_amplitude_m"]), float(p["tracking_frequency_rad_s"])
        motion, velocity = (lambda t: -amp * math.sin(w * t)), (lambda t: -amp * w * math.cos(w * t))
    return LineTensionPlant(
        body,
        excitation_from_params(p),
        standard_lines(float(p["line_stiffness_n_m"]), float(p["line_pretension_n"])),
        acts,
        act_ids,
        bank,
        cargo_motion=motion,
        cargo_velocity=velocity,
    )


def clamping_plant_from_params(p: Mapping[str, Any]) -> ClampingPlant:
    body = _body(p)
    relief = float(p["relief_pa"])
    damper = DamperParameters(
        relief_crack_pa=relief,
        relief_full_pa=relief + 5e6,
        fender_precompression_m=float(p["fender_precompression_m"]),
        accumulator_precharge_pa=float(p["accumulator_precharge_pa"]),
        piston_mass_kg=float(p["piston_mass_kg"]),
    )
    return ClampingPlant(
        body,
        excitation_from_params(p),
        standard_lines(float(p["line_stiffness_n_m"]), float(p["line_pretension_n"])),
        int(p["devices_per_side"]),
        damper,
    )


AnyPlant = Plant1Dof | ClampingPlant | LineTensionPlant

# The parameters every plant takes (besides plant_type), by name and type.
COMMON_PARAMS: dict[str, Any] = {
    "dt_s": float,
    "n_steps": int,
    "mode": str,
    "axis": str,
    "seed": int,
    "total_mass_kg": float,
    "damping_n_s_m": float,
    "line_stiffness_n_m": float,
    "line_pretension_n": float,
    "integrator": str,
    "excitation_type": str,
    "excitation_amplitudes_n": list[float],
    "excitation_frequencies_rad_s": list[float],
    "excitation_ramp_s": float,
}
JONSWAP_PARAMS: dict[str, Any] = {
    "jonswap_hs_m": float,
    "jonswap_tp_s": float,
    "jonswap_gamma": float,
    "jonswap_force_per_wave_amplitude_n_m": float,
}
ACTUATOR_PARAMS: dict[str, Any] = {
    "actuator_ids": list[str],
    "actuator_directions": list[int],
    "actuator_model": str,  # 'ideal', or the cylinders' medium
    "actuator_max_tension_n": float,
    "actuator_max_tension_rate_n_s": float,
    "actuator_initial_tension_n": float,
}


@dataclass(frozen=True)
class PlantType:
    """One kind of plant the plant node can run: its factory and the parameters it takes beyond
    COMMON_PARAMS (JONSWAP_PARAMS join when excitation_type is jonswap)."""

    factory: Callable[[Mapping[str, Any]], AnyPlant]
    params: Mapping[str, Any]


# plant_type -> PlantType. A new kind of plant: its model module, and one entry here.
PLANTS: dict[str, PlantType] = {
    "rigid": PlantType(rigid_plant_from_params, {}),
    "ideal_actuators": PlantType(ideal_actuators_plant_from_params, ACTUATOR_PARAMS),
    "line_tension": PlantType(
        line_tension_plant_from_params,
        {
            **ACTUATOR_PARAMS,
            "actuator_line_stiffnesses_n_m": list[float],
            "bank_volume_m3": float,
            "bank_precharge_pa": float,
            "bank_pump_power_w": float,
            "bank_pump_max_flow_m3_s": float,
            "bank_return_volume_m3": float,
            "bank_return_precharge_pa": float,
            "tracking": bool,
            "tracking_cargo_amplitude_m": float,
            "tracking_frequency_rad_s": float,
        },
    ),
    "clamping": PlantType(
        clamping_plant_from_params,
        {
            "devices_per_side": int,
            "relief_pa": float,
            "fender_precompression_m": float,
            "accumulator_precharge_pa": float,
            "piston_mass_kg": float,
            "stale_timeout_s": float,
        },
    ),
}


def plant_type(name: str) -> PlantType:
    try:
        return PLANTS[name]
    except KeyError:
        raise ValueError(f"plant_type {name!r}: must be one of {', '.join(PLANTS)}") from None


def plant_params(p: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter (name -> type) a plant of p's plant_type and excitation_type takes."""
    return {
        **COMMON_PARAMS,
        **(JONSWAP_PARAMS if p["excitation_type"] == "jonswap" else {}),
        **plant_type(p["plant_type"]).params,
    }


def plant_from_params(p: Mapping[str, Any]) -> AnyPlant:
    return plant_type(str(p["plant_type"])).factory(p)
