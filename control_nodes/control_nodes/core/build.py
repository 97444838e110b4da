"""Build the control cores from flat SI parameter maps (the nodes' ROS parameters)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .actuator_controller import FeedforwardPIForceController, ProportionalForceController, ValveFlowModel
from .allocator import ActuatorSlot, PidController, TensionAllocator
from .demand import TensionDemand
from .estimator import RelativeMotionEstimator
from .valve import ValveDriver

WAVE_KEYS = (
    "mass_kg",
    "damping_n_s_m",
    "wave_frequency_rad_s",
    "wave_damping_ratio",
    "wave_force_sigma_n",
    "bias_force_psd_n2_s",
    "force_noise_n",
    "prediction_horizon_s",
)


def estimator_from_params(p: Mapping[str, Any]) -> RelativeMotionEstimator:
    model = str(p["model"])
    extra: dict[str, Any] = {k: float(p[k]) for k in WAVE_KEYS if model == "wave_force"}
    for k, cast in (("gate_nis", float), ("gate_max_consecutive", int)):
        if k in p:
            extra[k] = cast(p[k])
    return RelativeMotionEstimator(
        dt_s=float(p["dt_s"]),
        measurement_sigma_m=float(p["measurement_sigma_m"]),
        jerk_psd_m2_s5=float(p["jerk_psd_m2_s5"]),
        model=model,
        axis=str(p["axis"]),
        **extra,
    )


def allocator_from_params(p: Mapping[str, Any]) -> tuple[PidController, TensionAllocator]:
    pid = PidController(
        float(p["kp_n_m"]),
        float(p["ki_n_m_s"]),
        float(p["kd_n_s_m"]),
        float(p["integral_limit_n"]),
        float(p["setpoint_m"]),
        virtual_mass_kg=float(p["virtual_mass_kg"]),
        wave_feedforward_gain=float(p["wave_feedforward_gain"]),
        force_limit_n=float(p["force_limit_n"]),
    )
    slots = [
        ActuatorSlot(a, int(d), float(p["actuator_max_tension_n"]))
        for a, d in zip(p["actuator_ids"], p["actuator_directions"], strict=True)
    ]
    return pid, TensionAllocator(
        slots,
        float(p["min_tension_n"]),
        bias_tension_n=float(p["bias_tension_n"]),
        max_rate_n_s=float(p["max_tension_rate_n_s"]),
    )


def force_controller_from_params(p: Mapping[str, Any]) -> ProportionalForceController | FeedforwardPIForceController:
    kind = p["controller"]
    if kind == "p":
        return ProportionalForceController(float(p["kp_per_n"]))
    if kind == "ff_pi":
        model = ValveFlowModel(
            str(p["medium"]),
            float(p["annulus_area_m2"]),
            float(p["line_stiffness_n_m"]),
            float(p["supply_pa"]),
            valve_max_area_m2=float(p["valve_max_area_m2"]),
            area_law=str(p["valve_area_law"]),
        )
        return FeedforwardPIForceController(
            model, float(p["dt_s"]), valve_time_constant_s=float(p["valve_time_constant_s"])
        )
    raise ValueError(f"controller {kind!r}: must be p or ff_pi")


def valve_from_params(p: Mapping[str, Any]) -> ValveDriver:
    return ValveDriver(float(p["time_constant_s"]), 1.0, float(p["rate_limit_per_s"]))


def demand_from_params(p: Mapping[str, Any]) -> TensionDemand:
    return TensionDemand(
        str(p["demand"]), float(p["f_min_n"]), float(p["f_amp_n"]), float(p["f_peak_n"]), float(p["omega_rad_s"])
    )
