"""The Line tension actuator system (thesis ch. 5): Lee's loop on the thesis's hydraulic or
pneumatic cylinders with 3-way valves, an optional pressure bank, and the tension-tracking mode
(5.4, 5.5: a demanded tension on actuator front_1 while the cargo is moved along a given motion)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from control_nodes.core import build as core_build
from hmr_runtime.topics import PLANT_STATE, SETPOINTS
from sim_nodes.models.line_actuator import ActuatorParameters

from ..schema import Entry, ScenarioError, choice, integer, non_negative, positive
from .base import NodeSpec
from .line_tension_ideal import LineTensionIdeal

if TYPE_CHECKING:
    from ..scenario import Scenario

MEDIA = ("hydraulic", "pneumatic")
FORCE_CONTROLLERS = tuple(core_build.FORCE_CONTROLLERS)  # the registry of force loops
DEMANDS = ("none", "sinusoid", "thesis")

SCHEMA: dict[str, Entry] = {
    "actuators.medium": (
        choice(MEDIA),
        "hydraulic",
        "line_tension: cylinder medium (hydraulic: Tellus S2 V32; pneumatic: nitrogen)",
    ),
    "actuators.lines_per_actuator": (integer(1, 8), 2, "line_tension: Dyneema lines per actuator (EA 100,000 kN each)"),
    "actuators.front_line_length_m": (positive(), 58.0, "line_tension: line length of the front actuators (Table 5-2)"),
    "actuators.aft_line_length_m": (positive(), 35.0, "line_tension: line length of the aft actuators (Table 5-2)"),
    "actuators.controller": (
        choice(FORCE_CONTROLLERS),
        "p",
        "line_tension force loop (control_nodes.core.build.FORCE_CONTROLLERS): p (thesis 5-4), ff_pi (feedforward "
        "+ PI + spool lead)",
    ),
    "actuators.force_kp_m_per_n": (
        positive(),
        1e-5,
        "line_tension P gain, thesis units: valve opening [m of the 0.1 m orifice] per N",
    ),
    "tracking.demand": (
        choice(DEMANDS),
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
}


def check_sections(v: Mapping[str, Any]) -> None:
    """The bank's and the tracking mode's keys, whatever the system (as every key is always present)."""
    if v["bank.return_volume_m3"] > 0 and (v["actuators.medium"] != "pneumatic" or v["bank.volume_m3"] <= 0):
        raise ScenarioError(
            f"bank.return_volume_m3 = {v['bank.return_volume_m3']!r}: a closed return tank needs actuators.medium = "
            "pneumatic and a pressure bank (bank.volume_m3 > 0); oil returns to a vented reservoir"
        )
    if v["bank.volume_m3"] > 0 and v["actuators.medium"] == "hydraulic" and v["bank.precharge_bar"] >= 300.0:
        raise ScenarioError(f"bank.precharge_bar = {v['bank.precharge_bar']!r}: must be below the 300 bar set pressure")
    if v["tracking.demand"] != "none" and v["system"] != LineTension.name:
        raise ScenarioError(
            f"tracking.demand = {v['tracking.demand']!r}: a tension-tracking run needs system = line_tension, not "
            f"{v['system']!r}"
        )
    if v["tracking.demand"] != "none" and v["axis"] != "surge":
        raise ScenarioError(
            f"tracking.demand = {v['tracking.demand']!r}: the line tension actuators act in surge, not {v['axis']!r}"
        )


class LineTension(LineTensionIdeal):
    name = "line_tension"
    help = "Lee's loop on the thesis's hydraulic or pneumatic cylinders (ch. 5); or tension tracking"
    schema = SCHEMA
    defaults = {"valves.time_constant_s": 0.5}  # the thesis's spool (5-22)
    plant_type = "line_tension"
    cylinders = True
    valve_fail_safe = True  # a lost valve driver: its valve closes, a closed 3-way valve holds the tension

    def tracking(self, v: Mapping[str, Any]) -> bool:
        return v["tracking.demand"] != "none"

    def actuator_ids(self, v: Mapping[str, Any]) -> list[str]:
        return ["front_1"] if self.tracking(v) else super().actuator_ids(v)

    def plant_params(self, sc: Scenario) -> dict[str, Any]:
        v, act = sc.values, sc.actuator_ids
        return {
            **super().plant_params(sc),
            "actuator_model": v["actuators.medium"],
            "actuator_line_stiffnesses_n_m": [self.line_stiffness_n_m(sc, a) for a in act],
            "bank_volume_m3": v["bank.volume_m3"],
            "bank_precharge_pa": v["bank.precharge_bar"] * 1e5,
            "bank_pump_power_w": v["bank.pump_power_mw"] * 1e6,
            "bank_pump_max_flow_m3_s": v["bank.pump_max_flow_m3_s"],
            "bank_return_volume_m3": v["bank.return_volume_m3"],
            "bank_return_precharge_pa": v["bank.return_precharge_bar"] * 1e5,
            # tracking: the cargo is moved along x = -A sin(w t) instead of integrated (A = 0: held)
            "tracking": sc.tracking,
            "tracking_cargo_amplitude_m": v["tracking.cargo_amplitude_m"],
            "tracking_frequency_rad_s": v["tracking.frequency_rad_s"],
        }

    def force_loop_params(self, sc: Scenario, a: str) -> dict[str, Any]:
        ap = ActuatorParameters(medium=sc["actuators.medium"])
        return {
            **super().force_loop_params(sc, a),
            "controller": sc["actuators.controller"],
            "kp_per_n": sc["actuators.force_kp_m_per_n"] / ap.valve_max_diameter_m,
        }

    def controller_node(self, sc: Scenario) -> NodeSpec:
        if not sc.tracking:
            return super().controller_node(sc)
        v = sc.values
        return NodeSpec(
            "tension_demand",
            "control_nodes.demand_node",
            {
                "axis": v["axis"],
                "actuator_ids": sc.actuator_ids,
                "demand": v["tracking.demand"],
                "f_min_n": v["tracking.f_min_kn"] * 1e3,
                "f_amp_n": v["tracking.f_amp_kn"] * 1e3,
                "f_peak_n": v["tracking.f_peak_kn"] * 1e3,
                "omega_rad_s": v["tracking.frequency_rad_s"],
            },
            [SETPOINTS],
            [PLANT_STATE],
            answer=SETPOINTS,
        )

    # --- results ----------------------------------------------------------------------------
    def lines_per_actuator(self, sc: Scenario) -> int:
        return int(sc["actuators.lines_per_actuator"])

    def summarize(self, bag_dir: Path, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        from ..summary import physical_actuators

        super().summarize(bag_dir, sc, out, t, x)
        out["actuators"], out["actuator_system"] = physical_actuators(
            bag_dir, sc, out["actuators"], sc["summary.settle_after_s"]
        )

    def report_after(self, bag_dir, sc, out_dir, written) -> None:
        from ..report import flow_power_figure

        super().report_after(bag_dir, sc, out_dir, written)
        flow_power_figure(bag_dir, sc, out_dir, written)

    def step_cost_s(self, sc: Scenario) -> float:
        return {"hydraulic": 1.05e-3, "pneumatic": 2.1e-3}[
            sc["actuators.medium"]
        ]  # the in-memory graph, two runs at once


SYSTEM = LineTension()
