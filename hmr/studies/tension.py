"""Tension-tracking study (thesis 5.4, 5.5; SPEC 4): one line tension actuator on its lines follows
a demanded tension, open loop in tension (the cargo held or moved along a given motion), with the
same cores the graph runs: the force controller (actuator node), the valve driver (valve node) and
the actuator physics (plant), stepped in the graph's order at the exchange rate.

Demands:
- "sinusoid" (5.4): F_r = F_min + F_amp (1 + sin w t) - our reading of "a sinusoidal force of
  amplitude F_amp with a minimal tension F_min" (the thesis's F_min signs are garbled);
- "thesis" (5.5, actuator 1, Figure 5-15-like): F_r = F_min + max(0, F_peak sin w t).
Errors are taken after `settle_s`; flows and power over the whole run, as the thesis reports them."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from control_nodes.core.actuator_controller import FeedforwardPIForceController, ProportionalForceController, ValveFlowModel
from control_nodes.core.demand import TensionDemand
from control_nodes.core.valve import ValveDriver
from sim_nodes.models.line_actuator import ActuatorParameters, LineTensionActuator, SupplyBank, TensionRig

EA_N = 100e6                 # Dyneema, Table 5-1
THESIS_CASE_1 = {"tension_error_kn": 10.0, "piston_stroke_m": 1.3, "peak_flow_m3_s": 0.26, "peak_power_mw": 7.9}
THESIS_CASE_2 = {"peak_flow_m3_s": 0.27, "mean_flow_m3_s": 0.008, "peak_power_mw": 8.2, "mean_power_mw": 0.25}


@dataclass(frozen=True)
class TrackingCase:
    medium: str = "hydraulic"
    controller: str = "p"                 # "p" (thesis 5-4) or "ff_pi" (ours)
    kp_m_per_n: float = 1e-5              # thesis units: valve opening [m of the 0.1 m orifice] per N of error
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
    bank_volume_m3: float = 0.0           # 0: ideal supply at 300 bar
    bank_pump_power_w: float = 5e6

    @property
    def line_stiffness_n_m(self) -> float:
        return self.lines * EA_N / self.line_length_m

    def demand_n(self, t: float) -> float:
        return TensionDemand(self.demand, self.f_min_n, self.f_amp_n, self.f_peak_n, self.omega_rad_s).tension_n(t)

    def cargo_m(self, t: float) -> float:
        return -self.cargo_amplitude_m * math.sin(self.omega_rad_s * t)

    def cargo_m_s(self, t: float) -> float:
        return -self.cargo_amplitude_m * self.omega_rad_s * math.cos(self.omega_rad_s * t)


@dataclass
class TrackingResult:
    case: TrackingCase
    t_s: np.ndarray
    demand_n: np.ndarray
    tension_n: np.ndarray
    opening: np.ndarray
    retraction_m: np.ndarray
    p2_pa: np.ndarray
    supply_pa: np.ndarray
    flow_m3_s: np.ndarray
    power_w: np.ndarray
    metrics: dict[str, Any] = field(default_factory=dict)


def build(case: TrackingCase) -> tuple[TensionRig, Any, ValveDriver]:
    p = ActuatorParameters(medium=case.medium)
    act = LineTensionActuator(p, case.line_stiffness_n_m, case.f_min_n, 1)
    bank = SupplyBank(case.medium, case.bank_volume_m3, pump_power_w=case.bank_pump_power_w) if case.bank_volume_m3 > 0 else None
    rig = TensionRig(act, case.cargo_m, bank, case.cargo_m_s)
    dt = 1.0 / case.rate_hz
    if case.controller == "p":
        ctrl: Any = ProportionalForceController(case.kp_m_per_n / p.valve_max_diameter_m)
    elif case.controller == "ff_pi":
        model = ValveFlowModel(case.medium, p.annulus_area_m2, case.line_stiffness_n_m, p.supply_pa, p.return_pa, p.valve_kd,
                               p.valve_max_area_m2, p.valve_area_law, p.density_kg_m3, p.gas_constant_j_kg_k, p.gamma,
                               p.supply_temperature_k)
        ctrl = FeedforwardPIForceController(model, dt, valve_time_constant_s=case.valve_time_constant_s)
    else:
        raise ValueError(f"controller {case.controller!r}: must be p or ff_pi")
    return rig, ctrl, ValveDriver(case.valve_time_constant_s)


def run(case: TrackingCase) -> TrackingResult:
    rig, ctrl, valve = build(case)
    dt = 1.0 / case.rate_hz
    n = int(round(case.duration_s * case.rate_hz))
    cols = {k: np.zeros(n + 1) for k in ("t", "fr", "f", "o", "r", "p2", "ps", "q", "pw")}
    opening = 0.0
    for k in range(n + 1):
        t = k * dt
        out = rig.outputs()
        fr = case.demand_n(t)
        for key, v in (("t", t), ("fr", fr), ("f", out.tension_n), ("o", opening), ("r", out.retraction_m), ("p2", out.p2_pa),
                       ("ps", rig.supply_pa()), ("q", out.supply_flow_m3_s), ("pw", out.power_w)):
            cols[key][k] = v
        if k == n:
            break
        valve.set_command(ctrl.command(fr, out.tension_n))       # actuator node -> valve node
        opening = valve.advance(dt)                               # valve node -> plant
        rig.step(dt, opening)
    res = TrackingResult(case, cols["t"], cols["fr"], cols["f"], cols["o"], cols["r"], cols["p2"], cols["ps"], cols["q"], cols["pw"])
    res.metrics = metrics(res, rig)
    return res


def metrics(res: TrackingResult, rig: TensionRig) -> dict[str, Any]:
    c = res.case
    w = res.t_s >= c.settle_s
    e = res.demand_n - res.tension_n
    falling = w & (np.gradient(res.demand_n) < 0)
    rising = w & (np.gradient(res.demand_n) > 0)
    a = rig.actuator
    return {
        "tension_error_rms_kn": float(np.sqrt(np.mean(e[w] ** 2)) / 1e3),
        "tension_error_max_kn": float(np.abs(e[w]).max() / 1e3),
        "tension_error_rms_falling_kn": float(np.sqrt(np.mean(e[falling] ** 2)) / 1e3) if falling.any() else None,
        "tension_error_rms_rising_kn": float(np.sqrt(np.mean(e[rising] ** 2)) / 1e3) if rising.any() else None,
        "piston_stroke_m": float(res.retraction_m.max() - res.retraction_m.min()),
        "peak_flow_m3_s": float(res.flow_m3_s.max()),
        "mean_flow_m3_s": float(a.supplied_volume_m3(rig.y[: a.n_states]) / c.duration_s),
        "peak_power_mw": float(res.power_w.max() / 1e6),
        "mean_power_mw": float(a.supplied_energy_j(rig.y[: a.n_states]) / c.duration_s / 1e6),
        "min_supply_pressure_bar": float(res.supply_pa.min() / 1e5),
        "demand_met": bool(np.abs(e[w]).max() < 0.1 * max(np.abs(res.demand_n[w]).max(), 1.0)),
    }


def kp_sweep(base: TrackingCase, kps: list[float]) -> list[dict[str, Any]]:
    return [{"kp_m_per_n": kp, **run(replace(base, kp_m_per_n=kp)).metrics} for kp in kps]
