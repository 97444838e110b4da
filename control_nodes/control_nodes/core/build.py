"""Build the control cores from flat SI parameter maps (the nodes' ROS parameters; the in-process
loop passes the same maps). Beside each builder: the parameters it takes, by name and type (plain
Python types; the node declares them as ROS parameters, hmr_runtime.params)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol

from .actuator_controller import FeedforwardPIForceController, ProportionalForceController, ValveFlowModel
from .allocator import ActuatorSlot, PidController, TensionAllocator
from .clamp_valve import ClampValveController
from .demand import TensionDemand
from .lead_controller import LeadForceController
from .supervisor import ClampSupervisor
from .valve import ValveDriver

if TYPE_CHECKING:  # (the estimator's module imports filterpy and scipy, 2 s of a node's start: only the
    from .estimator import RelativeMotionEstimator  # estimator node takes them, estimator_from_params)

ESTIMATOR_PARAMS: dict[str, Any] = {
    "dt_s": float,
    "axis": str,
    "model": str,
    "measurement_sigma_m": float,
    "jerk_psd_m2_s5": float,
    "gate_nis": float,
    "gate_max_consecutive": int,
}
WAVE_PARAMS: dict[str, Any] = {  # model wave_force: the controller's model of its cargo and sea
    "mass_kg": float,
    "damping_n_s_m": float,
    "wave_frequency_rad_s": float,
    "wave_damping_ratio": float,
    "wave_force_sigma_n": float,
    "bias_force_psd_n2_s": float,
    "force_noise_n": float,
    "prediction_horizon_s": float,
}


def estimator_params(p: Mapping[str, Any]) -> dict[str, Any]:
    """The estimator's parameters for its model."""
    return {**ESTIMATOR_PARAMS, **(WAVE_PARAMS if p["model"] == "wave_force" else {})}


def estimator_from_params(p: Mapping[str, Any]) -> RelativeMotionEstimator:
    from .estimator import RelativeMotionEstimator

    model = str(p["model"])
    extra: dict[str, Any] = {k: float(p[k]) for k in WAVE_PARAMS if model == "wave_force"}
    return RelativeMotionEstimator(
        dt_s=float(p["dt_s"]),
        measurement_sigma_m=float(p["measurement_sigma_m"]),
        jerk_psd_m2_s5=float(p["jerk_psd_m2_s5"]),
        model=model,
        axis=str(p["axis"]),
        gate_nis=float(p["gate_nis"]),
        gate_max_consecutive=int(p["gate_max_consecutive"]),
        **extra,
    )


ALLOCATOR_PARAMS: dict[str, Any] = {
    "dt_s": float,
    "axis": str,
    "kp_n_m": float,
    "ki_n_m_s": float,
    "kd_n_s_m": float,
    "integral_limit_n": float,
    "setpoint_m": float,
    "virtual_mass_kg": float,
    "wave_feedforward_gain": float,
    "force_limit_n": float,
    "min_tension_n": float,
    "bias_tension_n": float,
    "max_tension_rate_n_s": float,
    "actuator_ids": list[str],
    "actuator_directions": list[int],
    "actuator_max_tension_n": float,
}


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


class ForceController(Protocol):
    """The force loop of one actuator: tension setpoint and measured tension -> valve command (a
    signed fraction of full opening)."""

    def command(self, tension_setpoint_n: float, tension_measured_n: float) -> float: ...


# What every force loop is given: the loop's rate and gain, and the actuator's data sheet (the
# controller's own model of its valve and cylinder, Table E-1). A controller takes what it needs.
FORCE_LOOP_PARAMS: dict[str, Any] = {
    "controller": str,  # a key of FORCE_CONTROLLERS
    "dt_s": float,
    "kp_per_n": float,
    "medium": str,
    "annulus_area_m2": float,
    "line_stiffness_n_m": float,
    "supply_pa": float,
    "valve_max_area_m2": float,
    "valve_area_law": str,
    "valve_time_constant_s": float,
}


def valve_flow_model(p: Mapping[str, Any]) -> ValveFlowModel:
    return ValveFlowModel(
        str(p["medium"]),
        float(p["annulus_area_m2"]),
        float(p["line_stiffness_n_m"]),
        float(p["supply_pa"]),
        valve_max_area_m2=float(p["valve_max_area_m2"]),
        area_law=str(p["valve_area_law"]),
    )


def _ff_pi(p: Mapping[str, Any]) -> FeedforwardPIForceController:
    return FeedforwardPIForceController(
        valve_flow_model(p), float(p["dt_s"]), valve_time_constant_s=float(p["valve_time_constant_s"])
    )


# The force controllers (scenario key actuators.controller): name -> builder from FORCE_LOOP_PARAMS.
# A new one: its module in core/, and one entry here.
FORCE_CONTROLLERS: dict[str, Callable[[Mapping[str, Any]], ForceController]] = {
    "p": lambda p: ProportionalForceController(float(p["kp_per_n"])),  # thesis 5-3, 5-4
    "ff_pi": _ff_pi,  # feedforward through the valve model + PI + spool lead
    "lead": lambda p: LeadForceController(
        float(p["kp_per_n"]), float(p["valve_time_constant_s"]), float(p["dt_s"])
    ),  # an example: P with a lead that cancels the spool lag
}


def force_controller_from_params(p: Mapping[str, Any]) -> ForceController:
    kind = str(p["controller"])
    if kind not in FORCE_CONTROLLERS:
        raise ValueError(f"controller {kind!r}: must be one of {', '.join(FORCE_CONTROLLERS)}")
    return FORCE_CONTROLLERS[kind](p)


VALVE_PARAMS: dict[str, Any] = {"time_constant_s": float, "rate_limit_per_s": float}


def valve_from_params(p: Mapping[str, Any]) -> ValveDriver:
    return ValveDriver(float(p["time_constant_s"]), 1.0, float(p["rate_limit_per_s"]))


DEMAND_PARAMS: dict[str, Any] = {
    "demand": str,
    "f_min_n": float,
    "f_amp_n": float,
    "f_peak_n": float,
    "omega_rad_s": float,
}


def demand_from_params(p: Mapping[str, Any]) -> TensionDemand:
    return TensionDemand(
        str(p["demand"]), float(p["f_min_n"]), float(p["f_amp_n"]), float(p["f_peak_n"]), float(p["omega_rad_s"])
    )


CLAMP_VALVE_PARAMS: dict[str, Any] = {"open_diameter_m": float, "close_start_s": float, "close_end_s": float}


def clamp_valve_from_params(p: Mapping[str, Any]) -> ClampValveController:
    return ClampValveController(float(p["open_diameter_m"]), float(p["close_start_s"]), float(p["close_end_s"]))


SUPERVISOR_PARAMS: dict[str, Any] = {
    "fault_at_s": float,
    "relief_pa": float,
    "recover_s": float,
    "watched_nodes": list[str],  # the graph's other nodes it watches (deadlines in real time, lifecycle)
    "watched_loss_tolerated": list[str],  # ... those whose loss is a designed fail-safe
}


def supervisor_from_params(
    p: Mapping[str, Any], input_topics: tuple[str, ...] = (), max_input_age_s: float = 0.0
) -> ClampSupervisor:
    """The clamp supervisor of the node's parameters; the node adds the topics it watches for age."""
    return ClampSupervisor(
        fault_at_s=float(p["fault_at_s"]),
        relief_pa=float(p["relief_pa"]),
        recover_s=float(p["recover_s"]),
        input_topics=input_topics,
        max_input_age_s=max_input_age_s,
        watched_nodes=tuple(p.get("watched_nodes", ())),
        watched_loss_tolerated=tuple(p.get("watched_loss_tolerated", ())),
    )
