"""Build the control cores from flat SI parameter maps (the nodes' ROS parameters)."""
from __future__ import annotations

from typing import Any, Mapping

from .actuator_controller import FeedforwardPIForceController, ProportionalForceController, ValveFlowModel
from .allocator import ActuatorSlot, PidController, TensionAllocator
from .demand import TensionDemand
from .estimator import RelativeMotionEstimator
from .valve import ValveDriver


def ids(value: str) -> list[str]:
    return [s for s in (part.strip() for part in value.split(",")) if s]


def estimator_from_params(p: Mapping[str, Any]) -> RelativeMotionEstimator:
    return RelativeMotionEstimator(dt_s=float(p["dt_s"]), measurement_sigma_m=float(p["measurement_sigma_m"]),
                                   jerk_psd_m2_s5=float(p["jerk_psd_m2_s5"]))


def allocator_from_params(p: Mapping[str, Any]) -> tuple[PidController, TensionAllocator]:
    pid = PidController(float(p["kp_n_m"]), float(p["ki_n_m_s"]), float(p["kd_n_s_m"]), float(p["integral_limit_n"]),
                        float(p["setpoint_m"]))
    slots = [ActuatorSlot(a, int(d), float(p["actuator_max_tension_n"]))
             for a, d in zip(ids(p["actuator_ids"]), p["actuator_directions"])]
    return pid, TensionAllocator(slots, float(p["min_tension_n"]))


def force_controller_from_params(p: Mapping[str, Any]) -> ProportionalForceController | FeedforwardPIForceController:
    kind = p.get("controller", "p")
    if kind == "p":
        return ProportionalForceController(float(p["kp_per_n"]))
    if kind == "ff_pi":
        model = ValveFlowModel(str(p["medium"]), float(p["annulus_area_m2"]), float(p["line_stiffness_n_m"]), float(p["supply_pa"]),
                               valve_max_area_m2=float(p["valve_max_area_m2"]), area_law=str(p["valve_area_law"]))
        return FeedforwardPIForceController(model, float(p["dt_s"]), valve_time_constant_s=float(p["valve_time_constant_s"]))
    raise ValueError(f"controller {kind!r}: must be p or ff_pi")


def valve_from_params(p: Mapping[str, Any]) -> ValveDriver:
    return ValveDriver(float(p["time_constant_s"]), 1.0, float(p["rate_limit_per_s"]))


def demand_from_params(p: Mapping[str, Any]) -> TensionDemand:
    return TensionDemand(str(p["demand"]), float(p["f_min_n"]), float(p["f_amp_n"]), float(p["f_peak_n"]), float(p["omega_rad_s"]))
