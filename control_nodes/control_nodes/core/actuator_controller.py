"""Force loop of one line tension actuator: tension setpoint and measured tension -> valve command."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ProportionalForceController:
    """u_c = Kp (F_r - F_p) (thesis 5-3, 5-4), as a signed fraction of full valve opening,
    saturating at +-1. kp is in 1/N: full opening at an error of 1/kp newtons."""

    kp_per_n: float

    def command(self, tension_setpoint_n: float, tension_measured_n: float) -> float:
        u = self.kp_per_n * (tension_setpoint_n - tension_measured_n)
        return max(-1.0, min(1.0, u))


ATMOSPHERE_PA = 1.0e5


@dataclass(frozen=True)
class ValveFlowModel:
    """The force controller's own model of its valve and cylinder, to turn a wanted tension rate
    into a valve opening (an inverted orifice law; the plant's physics is not imported: this is
    what a controller on the real actuator would know from its data sheet)."""

    medium: str
    annulus_area_m2: float
    line_stiffness_n_m: float
    supply_pa: float = 300e5
    return_pa: float = ATMOSPHERE_PA
    valve_kd: float = 0.7
    valve_max_area_m2: float = 7.853981633974483e-3
    area_law: str = "diameter"
    density_kg_m3: float = 872.0
    gas_constant_j_kg_k: float = 296.8
    gamma: float = 1.4
    supply_temperature_k: float = 293.0
    chamber_length_m: float = 0.6  # nominal, for the gas's compressibility

    def _flow_per_area(self, p_up: float, p_down: float, p2: float) -> float:
        """Volumetric flow at chamber conditions per m2 of orifice."""
        dp = max(p_up - p_down, 1e4)
        if self.medium == "hydraulic":
            return self.valve_kd * math.sqrt(2.0 * dp / self.density_kg_m3)
        g, r = self.gamma, self.gas_constant_j_kg_k
        ratio = max(p_down, 1.0) / max(p_up, 1.0)
        crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
        if ratio <= crit:
            psi = math.sqrt(g / r * (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0)))
        else:
            psi = ratio ** (1.0 / g) * math.sqrt(2.0 * g / (r * (g - 1.0)) * max(0.0, 1.0 - ratio ** ((g - 1.0) / g)))
        m_per_area = self.valve_kd * p_up / math.sqrt(self.supply_temperature_k) * psi
        return m_per_area / (p2 / (r * self.supply_temperature_k))

    def opening(self, tension_rate_n_s: float, tension_n: float) -> float:
        """Signed valve opening (fraction) that makes the line tension change at tension_rate_n_s."""
        a2, k = self.annulus_area_m2, self.line_stiffness_n_m
        p2 = ATMOSPHERE_PA + max(tension_n, 0.0) / a2
        q = a2 * tension_rate_n_s / k  # the rod's swept volume
        if self.medium == "pneumatic":  # plus the gas's compression
            q += a2 * self.chamber_length_m * (tension_rate_n_s / a2) / (self.gamma * p2)
        if q == 0.0:
            return 0.0
        per_area = self._flow_per_area(self.supply_pa, p2, p2) if q > 0 else self._flow_per_area(p2, self.return_pa, p2)
        if per_area <= 0.0:  # no pressure difference to drive it
            return math.copysign(1.0, q)
        frac = min(1.0, abs(q) / (per_area * self.valve_max_area_m2))
        o = math.sqrt(frac) if self.area_law == "diameter" else frac
        return math.copysign(o, q)


@dataclass
class FeedforwardPIForceController:
    """The improved force loop the thesis recommends (5.6, Figure 5-36): feedforward of the
    demanded tension rate through the inverted valve model, PI feedback on the tension error
    (in tension-rate terms, so the valve's nonlinearity is inverted for it too) with anti-windup,
    and a lead that cancels the spool lag (5-22) of the valve: u = o + T do/dt.
    The setpoint rate is taken from successive setpoints (one per step), as the node sees them."""

    model: ValveFlowModel
    dt_s: float
    rate_gain_per_s: float = 20.0  # tension-rate feedback per N of error [1/s]
    integral_gain_per_s2: float = 5.0  # [1/s^2]
    valve_time_constant_s: float = 0.5  # the lead's T (0: no lead)
    integral_n_s: float = 0.0
    _last_setpoint: float | None = None
    _last_opening: float | None = None

    def command(self, tension_setpoint_n: float, tension_measured_n: float) -> float:
        e = tension_setpoint_n - tension_measured_n
        rate = 0.0 if self._last_setpoint is None else (tension_setpoint_n - self._last_setpoint) / self.dt_s
        self._last_setpoint = tension_setpoint_n
        want = rate + self.rate_gain_per_s * e + self.integral_gain_per_s2 * self.integral_n_s
        o = self.model.opening(want, tension_measured_n)
        lead = 0.0 if self._last_opening is None else self.valve_time_constant_s * (o - self._last_opening) / self.dt_s
        self._last_opening = o
        u = o + lead
        if abs(u) < 1.0 or (u > 0) != (e > 0):  # anti-windup: hold I while saturated
            self.integral_n_s += e * self.dt_s
        return max(-1.0, min(1.0, u))
