"""Tension-tracking study (thesis 5.4, 5.5; SPEC 4): one line tension actuator on its lines follows
a demanded tension, open loop in tension (the cargo held or moved along a given motion). Each case
is the tracking scenario (ros_ws/scenarios/line_tension_tracking_<medium>.yaml) with the case's
overrides, run in process (hmr/inprocess.py): the same nodes as
the DDS graph - the tension demand, the actuator node's force loop, the valve node's spool, the
plant - so one case through the graph gives the same numbers (tested).

Demands:
- "sinusoid" (5.4): F_r = F_min + F_amp (1 + sin w t) - our reading of "a sinusoidal force of
  amplitude F_amp with a minimal tension F_min" (the thesis's F_min signs are garbled);
- "thesis" (5.5, actuator 1, Figure 5-15-like): F_r = F_min + max(0, F_peak sin w t).
Errors are taken after `settle_s`; flows and power over the whole run, as the thesis reports them."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from control_nodes.core.demand import TensionDemand
from hmr import inprocess
from hmr.scenario import Scenario, _flatten, validate
from hmr.summary import actuator_metrics

SCENARIOS = Path(__file__).resolve().parents[2] / "ros_ws" / "scenarios"

EA_N = 100e6  # Dyneema, Table 5-1
THESIS_CASE_1 = {"tension_error_kn": 10.0, "piston_stroke_m": 1.3, "peak_flow_m3_s": 0.26, "peak_power_mw": 7.9}
THESIS_CASE_2 = {"peak_flow_m3_s": 0.27, "mean_flow_m3_s": 0.008, "peak_power_mw": 8.2, "mean_power_mw": 0.25}


@dataclass(frozen=True)
class TrackingCase:
    medium: str = "hydraulic"
    controller: str = "p"  # "p" (thesis 5-4) or "ff_pi" (ours)
    kp_m_per_n: float = 1e-5  # thesis units: valve opening [m of the 0.1 m orifice] per N of error
    valve_time_constant_s: float = 0.5
    lines: int = 2
    line_length_m: float = 58.0
    demand: str = "sinusoid"
    f_amp_n: float = 1500e3
    f_min_n: float = 10e3
    f_peak_n: float = 4000e3
    omega_rad_s: float = 0.63
    # cargo surging x_c = -A sin(w t): farthest from the actuator when the demand peaks, as in Lee's
    # required tension = pretension + the stiffness part k x + the control part (SPEC 5)
    cargo_amplitude_m: float = 0.0
    duration_s: float = 60.0
    settle_s: float = 20.0
    rate_hz: float = 100.0
    bank_volume_m3: float = 0.0  # 0: ideal supply at 300 bar
    bank_pump_power_w: float = 5e6
    bank_return_volume_m3: float = 0.0  # pneumatic closed loop (0: vent to atmosphere)

    @property
    def line_stiffness_n_m(self) -> float:
        return self.lines * EA_N / self.line_length_m

    def demand_n(self, t: float) -> float:
        return TensionDemand(self.demand, self.f_min_n, self.f_amp_n, self.f_peak_n, self.omega_rad_s).tension_n(t)

    def scenario(self) -> Scenario:
        """The tracking scenario of this medium with the case's values."""
        sets = {
            "actuators.controller": self.controller,
            "actuators.force_kp_m_per_n": self.kp_m_per_n,
            "valves.time_constant_s": self.valve_time_constant_s,
            "actuators.lines_per_actuator": self.lines,
            "actuators.front_line_length_m": self.line_length_m,
            "tracking.demand": self.demand,
            "tracking.f_amp_kn": self.f_amp_n / 1e3,
            "tracking.f_min_kn": self.f_min_n / 1e3,
            "tracking.f_peak_kn": self.f_peak_n / 1e3,
            "tracking.frequency_rad_s": self.omega_rad_s,
            "tracking.cargo_amplitude_m": self.cargo_amplitude_m,
            "duration_s": self.duration_s,
            "summary.settle_after_s": self.settle_s,
            "exchange_rate_hz": self.rate_hz,
            "bank.volume_m3": self.bank_volume_m3,
            "bank.pump_power_mw": self.bank_pump_power_w / 1e6,
            "bank.return_volume_m3": self.bank_return_volume_m3,
        }
        path = SCENARIOS / f"line_tension_tracking_{self.medium}.yaml"
        flat = _flatten(yaml.safe_load(path.read_text()))
        flat.update(sets)
        return validate(flat, source=str(path), default_name=path.stem)


@dataclass
class TrackingResult:
    case: TrackingCase
    run: inprocess.InProcessResult
    metrics: dict[str, Any]


def run(case: TrackingCase) -> TrackingResult:
    sc = case.scenario()
    r = inprocess.run(sc)
    from sim_nodes.models.line_actuator import ActuatorParameters

    ap = ActuatorParameters(medium=case.medium)
    m = actuator_metrics(
        r.t_s,
        r.setpoints_n[:, 0],
        r.tensions_n[:, 0],
        r.stroke_m[:, 0],
        r.flow_m3_s[:, 0],
        r.power_w[:, 0],
        r.supply_pa,
        sc["summary.settle_after_s"],
        energy_j=r.energy_j[:, 0],
        lines=case.lines,
        annulus_area_m2=ap.annulus_area_m2,
        stroke_limit_m=ap.stroke_m,
    )
    return TrackingResult(case, r, m)


def kp_sweep(base: TrackingCase, kps: list[float]) -> list[dict[str, Any]]:
    return [{"kp_m_per_n": kp, **run(replace(base, kp_m_per_n=kp)).metrics} for kp in kps]
