"""Lee's active tension control on idealised actuators (thesis ch. 5 with a stand-in cylinder):
the estimator's state -> a PID force demand -> tension allocation over front and aft actuators ->
a force loop per actuator -> a valve driver per actuator. The stand-in's tension follows its valve
opening at a rate (sim_nodes.models.ideal_actuator). The thesis's cylinders (line_tension) reuse
this loop and this module's keys."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from control_nodes.core.valve import VALVE_KINDS
from hmr_runtime.topics import (
    ACTUATOR_STATES,
    DIAGNOSTICS,
    ESTIMATOR_STATE,
    MEAS_POSITION,
    MEAS_TENSIONS,
    SETPOINTS,
    SUPERVISOR_STATUS,
    Topic,
    valve_command,
    valve_state,
)
from sim_nodes.models.line_actuator import ActuatorParameters

from ..faults import faults_json
from ..schema import Entry, ScenarioError, integer, non_negative, number, positive
from .base import NodeSpec, System

if TYPE_CHECKING:
    from ..scenario import Scenario

EA_DYNEEMA_N = 100e6  # Table 5-1

MAX_ACTUATORS_PER_SIDE = 8
SCHEMA: dict[str, Entry] = {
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
    # (each actuator is two processes: its controller and its valve driver)
    "actuators.front": (integer(1, MAX_ACTUATORS_PER_SIDE), 2, "actuators pulling toward +axis"),
    "actuators.aft": (integer(1, MAX_ACTUATORS_PER_SIDE), 2, "actuators pulling toward -axis"),
    "actuators.max_tension_kn": (positive(), 4000.0, "per actuator (2 lines x 2,000 kN safe working load)"),
    "actuators.max_tension_rate_kn_s": (positive(), 20000.0, "ideal stand-in: tension rate at full valve opening"),
    "actuators.force_kp_per_kn": (positive(), 2.5e-4, "force loop P gain: valve fraction per kN of tension error"),
    "valves.time_constant_s": (
        non_negative(),
        None,
        "spool first-order lag (5-22); default 0.5 s for line_tension (the thesis's), 0.05 s for the stand-in",
    ),
    "valves.rate_limit_per_s": (non_negative(), 0.0, "spool rate limit, fraction of full opening per s (0: none)"),
    "valves.stale_timeout_s": (positive(), 0.5, "realtime mode: a valve closes when its command is older than this"),
    # the line tension supervisor (control_nodes.system_supervisor_node; docs/supervisor.md)
    "supervisor.line_swl_kn": (
        positive(),
        2000.0,
        "line tension supervisor: SWL of one line (past it: degraded)",
    ),
    "supervisor.line_fault_factor": (
        number(1.0, 10.0),
        1.5,
        "line tension supervisor: a line past this x its SWL fails safe (a choice, not the thesis's)",
    ),
    "supervisor.motion_limit_m": (
        positive(),
        0.15,
        "the supervisor (line tension, standard): |estimated motion| past it degrades (the requirement; never "
        "fails safe)",
    ),
    "supervisor.valve_residual": (
        number(0.0, 2.0, lo_open=True),
        0.05,
        "line tension supervisor: a valve's opening off the supervisor's model of it by more than this (of full "
        "opening) warns, and fails safe once it lasts supervisor.valve_residual_s",
    ),
    "supervisor.valve_residual_s": (non_negative(), 0.1, "line tension supervisor: see supervisor.valve_residual"),
    "supervisor.position_timeout_s": (
        positive(),
        None,
        "the supervisor (line tension, standard): no position sample (used or refused) for this long fails safe "
        "(default: 0.5 s, at least 5 of the sensor's sample periods)",
    ),
    "supervisor.load_cell_timeout_s": (
        positive(),
        0.5,
        "line tension supervisor: no load cell reading for this long fails safe",
    ),
    "supervisor.recover_s": (
        non_negative(),
        2.0,
        "the supervisor (every system's): degraded -> normal once every warning is clear this long",
    ),
    "supervisor.parted_fraction": (
        number(0.0, 1.0),
        0.25,
        "line tension supervisor: a load cell below this x allocator.min_tension_kn fails safe - the actuator's "
        "lines parted (0: not watched); the cylinders', whose lines go slack in service: while its rod and the "
        "cargo's estimated position stretch the line by more than supervisor.parted_stretch_m",
    ),
    "supervisor.parted_stretch_m": (
        non_negative(),
        0.05,
        "line tension supervisor (the cylinders): see supervisor.parted_fraction - the stretch a line that reads "
        "nothing may have by its rod and the estimated position (covers the estimate's error; 0: not watched)",
    ),
    "supervisor.frozen_repeats": (
        integer(0, 1000),
        2,
        "the supervisor (line tension, standard): the position sensor or a load cell giving exactly its last "
        "reading this many more times in a row is frozen and fails safe (0: not watched; not where the sensor "
        "is noiseless, sensors.*_noise = 0: a stand-in repeats; nor for a sensor that quantises coarser than "
        "its noise: set 0)",
    ),
    "supervisor.position_residual_m": (
        non_negative(),
        0.05,
        "line tension supervisor: the position sample off the position the standard lines' load cells give (while "
        "they are taut) by more than this warns, and fails safe once three samples in a row are (a drifting or "
        "biased position sensor, outliers; 0: not watched). Must cover the lines' stiffness uncertainty and "
        "pretension difference on a rig",
    ),
    "supervisor.relief_bar": (
        positive(),
        330.0,
        "line tension supervisor (cylinders): chamber pressure warns at 95 % of it, fails safe at it",
    ),
    "supervisor.supply_min_bar": (
        positive(),
        100.0,
        "line tension supervisor (cylinders): supply pressure warns below 110 % of it, fails safe below it",
    ),
}


def direction(actuator_id: str) -> int:
    """+1 for a front actuator (pulls toward +axis), -1 for an aft one."""
    return 1 if actuator_id.startswith("front") else -1


def frozen_repeats(sc: Scenario) -> dict[str, int]:
    """The frozen-sensor monitors' repeats (core/system_supervisor.frozen_limits), each 0 (off) where
    the sensor is noiseless: a noiseless stand-in repeats its reading in service."""
    n = sc["supervisor.frozen_repeats"]
    return {
        "position_frozen_repeats": n if sc["sensors.position_noise_m"] > 0 else 0,
        "load_cell_frozen_repeats": n if sc["sensors.tension_noise_kn"] > 0 else 0,
    }


class LineTensionIdeal(System):
    name = "line_tension_ideal"
    help = "Lee's loop (Kalman filter + PID + tension allocation) on idealised actuators"
    schema = SCHEMA
    plant_type = "ideal_actuators"
    actuated = True
    valve_fail_safe = False  # the stand-in has no designed fail-safe for a lost valve driver
    step_cost = 0.55e-3

    def actuator_ids(self, v: Mapping[str, Any]) -> list[str]:
        return [f"front_{i + 1}" for i in range(v["actuators.front"])] + [
            f"aft_{i + 1}" for i in range(v["actuators.aft"])
        ]

    def check(self, v: Mapping[str, Any]) -> None:
        if v["allocator.min_tension_kn"] >= v["actuators.max_tension_kn"]:
            raise ScenarioError(
                f"allocator.min_tension_kn = {v['allocator.min_tension_kn']!r}: must be < actuators.max_tension_kn = "
                f"{v['actuators.max_tension_kn']!r}"
            )
        if v["allocator.min_tension_kn"] >= v["actuators.lines_per_actuator"] * v["allocator.max_line_tension_kn"]:
            raise ScenarioError(
                f"allocator.min_tension_kn = {v['allocator.min_tension_kn']!r}: must be below "
                "actuators.lines_per_actuator x allocator.max_line_tension_kn"
            )

    def line_stiffness_n_m(self, sc: Scenario, a: str) -> float:
        v = sc.values
        length = v["actuators.front_line_length_m"] if a.startswith("front") else v["actuators.aft_line_length_m"]
        return v["actuators.lines_per_actuator"] * EA_DYNEEMA_N / length

    # --- graph ------------------------------------------------------------------------------
    def plant_params(self, sc: Scenario) -> dict[str, Any]:
        v, act = sc.values, sc.actuator_ids
        initial_kn = v["tracking.f_min_kn"] if sc.tracking else v["allocator.min_tension_kn"]
        return {
            "actuator_ids": act,
            "actuator_directions": [direction(a) for a in act],
            "actuator_model": "ideal",
            "actuator_max_tension_n": v["actuators.max_tension_kn"] * 1e3,
            "actuator_max_tension_rate_n_s": v["actuators.max_tension_rate_kn_s"] * 1e3,
            "actuator_initial_tension_n": initial_kn * 1e3,
        }

    def plant_subscribes(self, sc: Scenario) -> list[Topic]:
        return [valve_state(a) for a in sc.actuator_ids]

    def force_loop_params(self, sc: Scenario, a: str) -> dict[str, Any]:
        """The actuator node's force loop: the stand-in's P gain per N (line_tension adds to these)."""
        return {"controller": "p", "kp_per_n": sc["actuators.force_kp_per_kn"] / 1e3}

    def controller_node(self, sc: Scenario) -> NodeSpec:
        """Lee's PID and tension allocator (the tension-tracking mode replaces it)."""
        v, act = sc.values, sc.actuator_ids
        max_act_n = (
            min(v["actuators.max_tension_kn"], v["actuators.lines_per_actuator"] * v["allocator.max_line_tension_kn"])
            * 1e3
        )
        return NodeSpec(
            "allocator",
            "control_nodes.allocator_node",
            {
                "dt_s": sc.dt_s,
                "axis": v["axis"],
                "kp_n_m": v["controller.kp_kn_m"] * 1e3,
                "ki_n_m_s": v["controller.ki_kn_m_s"] * 1e3,
                "kd_n_s_m": v["controller.kd_kn_s_m"] * 1e3,
                "integral_limit_n": v["controller.integral_limit_kn"] * 1e3,
                "setpoint_m": v["controller.setpoint_m"],
                "virtual_mass_kg": v["controller.virtual_mass_t"] * 1e3,
                "wave_feedforward_gain": v["controller.wave_feedforward_gain"],
                "force_limit_n": v["controller.force_limit_kn"] * 1e3,
                "min_tension_n": v["allocator.min_tension_kn"] * 1e3,
                "bias_tension_n": v["allocator.bias_tension_kn"] * 1e3,
                "max_tension_rate_n_s": v["allocator.max_tension_rate_kn_s"] * 1e3,
                "actuator_ids": act,
                "actuator_directions": [direction(a) for a in act],
                "actuator_max_tension_n": max_act_n,
                "supervised": True,  # (holds the pretension on the supervisor's fail-safe)
                "mode": v["mode"],
            },
            [SETPOINTS],
            [ESTIMATOR_STATE, SUPERVISOR_STATUS],
            answer=SETPOINTS,
        )

    cylinders = False  # the thesis's cylinders (line_tension): pressures, strokes and a supply to watch

    def supervisor_node(self, sc: Scenario) -> NodeSpec:
        """The line tension supervisor (Lee's loop; a tension-tracking run has none)."""
        v, act = sc.values, sc.actuator_ids
        ap = ActuatorParameters(medium=v["actuators.medium"])
        return NodeSpec(
            "supervisor",
            "control_nodes.system_supervisor_node",
            {
                "dt_s": sc.dt_s,
                "mode": v["mode"],
                "actuator_ids": act,
                "cylinders": self.cylinders,
                "swl_per_line_n": v["supervisor.line_swl_kn"] * 1e3,
                "lines_per_actuator": v["actuators.lines_per_actuator"],
                "line_fault_factor": v["supervisor.line_fault_factor"],
                "stroke_m": ap.stroke_m,
                "relief_pa": v["supervisor.relief_bar"] * 1e5,
                "supply_min_pa": v["supervisor.supply_min_bar"] * 1e5,
                "motion_limit_m": v["supervisor.motion_limit_m"],
                "valve_residual": v["supervisor.valve_residual"],
                "valve_residual_s": v["supervisor.valve_residual_s"],
                "refusals_in_a_row": v["estimator.gate_max_consecutive"],
                "position_timeout_s": v["supervisor.position_timeout_s"],
                "load_cell_timeout_s": v["supervisor.load_cell_timeout_s"],
                "parted_below_n": self.parted_below_n(sc),
                # (the cylinders': their geometry's tolerance, while a load cell's threshold is set)
                "parted_stretch_m": v["supervisor.parted_stretch_m"]
                if self.cylinders and self.parted_below_n(sc) > 0
                else 0.0,
                "line_initial_stretch_m": [
                    self.plant_params(sc)["actuator_initial_tension_n"] / self.line_stiffness_n_m(sc, a) for a in act
                ],  # fmt: skip
                "initial_retraction_m": ap.initial_retraction_m,
                "actuator_directions": [direction(a) for a in act],
                **frozen_repeats(sc),
                "axis": v["axis"],
                "position_residual_m": v["supervisor.position_residual_m"],
                "position_residual_samples": 3,
                # (a slack line's cell reads its noise, clamped at 0: taut only well above it)
                "lines_taut_above_n": 5.0 * v["sensors.tension_noise_kn"] * 1e3,
                "recover_s": v["supervisor.recover_s"],
                "valve_time_constant_s": v["valves.time_constant_s"],
                "valve_rate_limit_per_s": v["valves.rate_limit_per_s"],
            },
            [SUPERVISOR_STATUS, DIAGNOSTICS],
            [MEAS_TENSIONS, MEAS_POSITION, ESTIMATOR_STATE, ACTUATOR_STATES, *[valve_state(a) for a in act]],
            answer=SUPERVISOR_STATUS,
            fail_safe_on_loss=True,  # (lost: the valves close and hold, the allocator holds the pretension)
        )

    def parted_below_n(self, sc: Scenario) -> float:
        """The parted-line monitor's load-cell threshold (0: off): supervisor.parted_fraction x the
        minimum tension, and never within 5 sigma of the load cell's noise (a taut line's noisy
        reading is not a parted one). The cylinders' lines go slack in service: for them a reading
        below it is parted only while the rod and the cargo's position stretch the line by more
        than supervisor.parted_stretch_m."""
        v = sc.values
        if v["supervisor.parted_fraction"] <= 0 or (self.cylinders and v["supervisor.parted_stretch_m"] <= 0):
            return 0.0
        return (
            max(v["supervisor.parted_fraction"] * v["allocator.min_tension_kn"], 5.0 * v["sensors.tension_noise_kn"])
            * 1e3
        )

    def nodes(self, sc: Scenario) -> list[NodeSpec]:
        v, act = sc.values, sc.actuator_ids
        supervised = not sc.tracking
        specs = [self.controller_node(sc)]
        if supervised:
            specs.append(self.supervisor_node(sc))
        ap = ActuatorParameters(medium=v["actuators.medium"])
        for a in act:
            specs.append(
                NodeSpec(
                    f"actuator_{a}",
                    "control_nodes.actuator_node",
                    {
                        "dt_s": sc.dt_s,
                        "actuator_id": a,
                        **self.force_loop_params(sc, a),
                        # the controller's own model of its valve and cylinder (ff_pi), from the data sheet (Table E-1)
                        "medium": v["actuators.medium"],
                        "annulus_area_m2": ap.annulus_area_m2,
                        "line_stiffness_n_m": self.line_stiffness_n_m(sc, a),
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
                        "dt_s": sc.dt_s,
                        "valve_id": a,
                        "mode": v["mode"],
                        "time_constant_s": v["valves.time_constant_s"],
                        "rate_limit_per_s": v["valves.rate_limit_per_s"],
                        "stale_timeout_s": v["valves.stale_timeout_s"],
                        "faults_json": faults_json(v["faults"], VALVE_KINDS, target=a),
                        "supervised": supervised,
                    },
                    [valve_state(a)],
                    [valve_command(a), *([SUPERVISOR_STATUS] if supervised else [])],
                    answer=valve_state(a),
                    fail_safe_on_loss=self.valve_fail_safe,
                )
            )
        return specs

    # --- results ----------------------------------------------------------------------------
    def summarize(self, bag_dir: Any, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        from ..summary import supervision

        if not sc.tracking:
            out["supervisor"] = supervision(bag_dir, sc.dt_s, sc.n_steps)

    def report_after(self, bag_dir, sc, out_dir, written) -> None:
        from ..report import tension_figure

        tension_figure(bag_dir, sc, out_dir, written)


SYSTEM = LineTensionIdeal()
