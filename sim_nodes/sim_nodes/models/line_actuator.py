"""Line tension actuator (thesis ch. 5, App. E; SPEC 4): a cylinder fixed on the HTV whose rod is
pulled by the Dyneema lines to the cargo (first configuration, Figure 5-3). Chamber 2 (the rod-side
annulus) is filled from the supply or vented to the return through a signed 3-way valve; chamber 1
is vented to atmosphere (5-9, 5-16). Pressure in chamber 2 draws the rod in and so tensions the
lines; the line tension pulls the rod out against it.

The piston and rod are massless against the lines and the fluid (their oil-column mode is near
200 Hz, far above the 0.1 Hz physics):
- hydraulic: the chamber force balances line tension and end stops at every instant,
  h(r, m2, x_c) = (P2 - P_atm) A2 - T - F_stop = 0; r follows from differentiating it,
  r' = -(h_m m2' + h_x x_c' + h / tau) / h_r, with a slow pull-back (tau = 0.05 s) of the
  integration drift - no oil-column stiffness left for the solver;
- pneumatic: the piston moves at the speed at which seal friction balances them,
  r' = ((P2 - P_atm) A2 - T - F_stop) / c (the gas spring is soft: mildly stiff).

Coordinates (SI): r is the rod's retraction into the cylinder from full extension (0 .. stroke);
chamber 2 is (dead length + r) long. Line stretch = F_min / k + (r - r0) - direction x_c: the
lines tighten as the rod retracts and as the cargo moves away from the actuator (an actuator of
direction +1 pulls the cargo toward +axis). Tension = k max(0, stretch) (tension-only, 5-6).

Chamber 2 is written for mass (as the clamping damper): the flows carry their upstream density,
so the fluid balance is exact.
- hydraulic (5-7, 5-8, 5-10): state [r, m2, V_sup, E_sup]; P2 from the oil's density law
  rho = rho0 exp((P - P0) / beta); orifice Q = kd A sqrt(2 dP / rho) with a laminar region.
- pneumatic, nitrogen (5-11 .. 5-21): state [r, m2, P2, V_sup, E_sup]; adiabatic chamber
  dP/dt = gamma R / V (m_in T_in - m_out T) - gamma P / V dV/dt (T_in: the supply gas, 293 K; it
  is (5-15) when T_in = T); the standard choked / unchoked orifice mass flow (critical ratio
  (5-17) 0.528; the thesis's inequality conditions are garbled, SPEC 4), laminar near dP = 0.
V_sup and E_sup integrate the volume delivered by the supply (at supply conditions) and its
energy: for oil the thesis's power, supply pressure x supply flow (5.5); for nitrogen the
compressor's isothermal compression work from the return pressure (supply_power_w)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .damper import ATMOSPHERE_PA, orifice_flow_m3_s

MEDIA = ("hydraulic", "pneumatic")


@dataclass(frozen=True)
class ActuatorParameters:
    """Table E-1 and 5.5, plus the choices the thesis does not make (marked)."""

    medium: str = "hydraulic"
    bore_m: float = 0.5
    rod_m: float = 0.1
    stroke_m: float = 2.0
    valve_kd: float = 0.7
    valve_max_diameter_m: float = 0.1  # full opening = a 0.1 m orifice
    # The valve opening (the spool's signed travel, SPEC 4: u_c in metres, the orifice diameter)
    # sets the orifice diameter: area = pi/4 (opening x D_max)^2 ("diameter"); or the area is
    # proportional to the travel ("linear", a rectangular-port spool).
    valve_area_law: str = "diameter"
    supply_pa: float = 300e5
    return_pa: float = ATMOSPHERE_PA
    # hydraulic fluid as the clamping system (Shell Tellus S2 V32)
    density_kg_m3: float = 872.0
    bulk_modulus_pa: float = 2.2e9
    # nitrogen (Table E-2)
    gas_constant_j_kg_k: float = 296.8
    gamma: float = 1.4
    supply_temperature_k: float = 293.0
    # --- not given by the thesis: chosen, documented ----------------------------------------
    dead_length_m: float = 0.05  # chamber 2 length at full rod extension (ports, pipework)
    initial_retraction_m: float = 0.5  # where the piston starts: 0.5 m to give to an approaching cargo, 1.5 m to take
    friction_n_s_m: float = 2e4  # pneumatic: seals, viscous, 10 kN at 0.5 m/s (massless piston, see above)
    constraint_tau_s: float = 0.05  # hydraulic: pull-back time of the force balance's integration drift
    laminar_dp_pa: float = 1e4  # orifice laminar region (numerics)
    vapour_pressure_pa: float = 2e3  # pressure floor (cavitation)
    end_stop_stiffness_n_m: float = 5e9
    end_stop_damping_n_s_m: float = 5e6

    def __post_init__(self) -> None:
        if self.medium not in MEDIA:
            raise ValueError(f"actuator medium {self.medium!r}: must be one of {', '.join(MEDIA)}")
        if self.valve_area_law not in ("diameter", "linear"):
            raise ValueError(f"valve_area_law {self.valve_area_law!r}: must be diameter or linear")
        if not 0.0 <= self.initial_retraction_m < self.stroke_m:
            raise ValueError(
                f"initial_retraction_m {self.initial_retraction_m}: must be in [0, stroke {self.stroke_m})"
            )

    @property
    def annulus_area_m2(self) -> float:
        return math.pi * (self.bore_m**2 - self.rod_m**2) / 4.0

    @property
    def valve_max_area_m2(self) -> float:
        return math.pi * self.valve_max_diameter_m**2 / 4.0

    def valve_area_m2(self, opening: float) -> float:
        o = min(abs(opening), 1.0)
        return self.valve_max_area_m2 * (o * o if self.valve_area_law == "diameter" else o)

    @property
    def max_tension_n(self) -> float:
        """What the supply pressure can hold on the lines."""
        return (self.supply_pa - ATMOSPHERE_PA) * self.annulus_area_m2


def gas_mass_flow_kg_s(
    p_up: float,
    t_up: float,
    p_down: float,
    area_m2: float,
    kd: float,
    r_gas: float,
    gamma: float,
    laminar_dp_pa: float = 0.0,
) -> float:
    """Standard compressible orifice mass flow from p_up to p_down (>= 0 when p_up >= p_down; the
    sign follows p_up - p_down). Choked when p_down / p_up <= (2 / (gamma + 1))^(gamma / (gamma - 1))
    (5-17, 5-18, 5-20), else (5-19, 5-21). Below laminar_dp_pa of pressure difference it is made
    linear in dP (finite slope at dP = 0 for the stiff solver)."""
    if area_m2 <= 0.0 or p_up == p_down:
        return 0.0
    if p_up < p_down:
        return -gas_mass_flow_kg_s(p_down, t_up, p_up, area_m2, kd, r_gas, gamma, laminar_dp_pa)
    dp = p_up - p_down
    if dp < laminar_dp_pa:
        return (
            gas_mass_flow_kg_s(p_down + laminar_dp_pa, t_up, p_down, area_m2, kd, r_gas, gamma, 0.0)
            * dp
            / laminar_dp_pa
        )
    ratio = p_down / p_up
    critical = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    if ratio <= critical:
        psi = math.sqrt(gamma / r_gas * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)))
    else:
        psi = ratio ** (1.0 / gamma) * math.sqrt(
            2.0 * gamma / (r_gas * (gamma - 1.0)) * (1.0 - ratio ** ((gamma - 1.0) / gamma))
        )
    return kd * area_m2 * p_up / math.sqrt(t_up) * psi


@dataclass(frozen=True)
class ActuatorOutputs:
    tension_n: float
    p2_pa: float
    retraction_m: float
    velocity_m_s: float
    supply_flow_m3_s: float  # volumetric, at supply conditions; > 0 into the actuator
    return_flow_m3_s: float  # volumetric, chamber conditions; > 0 out to the return
    power_w: float  # oil: supply pressure x supply flow (thesis 5.5); nitrogen: isothermal compression work; >= 0
    energy_j: float = 0.0  # the supply's energy delivered since the start (integral of power_w)


class LineTensionActuator:
    """Pure physics of one actuator with its lines; the plant (line_tension_plant.py) integrates its state."""

    def __init__(self, p: ActuatorParameters, line_stiffness_n_m: float, min_tension_n: float, direction: int) -> None:
        if line_stiffness_n_m <= 0.0:
            raise ValueError(f"line_stiffness_n_m {line_stiffness_n_m}: must be > 0")
        if min_tension_n < 0.0:
            raise ValueError(f"min_tension_n {min_tension_n}: must be >= 0")
        if direction not in (1, -1):
            raise ValueError(f"direction {direction}: must be +1 or -1")
        self.p = p
        self.k = line_stiffness_n_m
        self.f_min = min_tension_n
        self.direction = direction
        self.parted = False  # its lines have parted (faults.line_break): no tension, never taut again
        self.a2 = p.annulus_area_m2
        self.pneumatic = p.medium == "pneumatic"
        self.n_states = 5 if self.pneumatic else 4
        self.rho_supply = (
            self.density(p.supply_pa)
            if not self.pneumatic
            else p.supply_pa / (p.gas_constant_j_kg_k * p.supply_temperature_k)
        )

    # --- fluid -------------------------------------------------------------------------------
    def density(self, p_pa: float) -> float:
        """Hydraulic oil: rho0 exp((P - P_atm) / beta)."""
        return self.p.density_kg_m3 * math.exp((p_pa - ATMOSPHERE_PA) / self.p.bulk_modulus_pa)

    def volume_m3(self, r: float) -> float:
        return self.a2 * (self.p.dead_length_m + max(r, -0.5 * self.p.dead_length_m))

    def pressure_pa(self, y: np.ndarray) -> float:
        if self.pneumatic:
            return max(float(y[2]), self.p.vapour_pressure_pa)
        rho = y[1] / self.volume_m3(y[0])
        return max(
            ATMOSPHERE_PA + self.p.bulk_modulus_pa * math.log(rho / self.p.density_kg_m3), self.p.vapour_pressure_pa
        )

    # --- state -------------------------------------------------------------------------------
    def stretch_m(self, r: float, x_c: float) -> float:
        if self.parted:
            return -math.inf
        return self.f_min / self.k + (r - self.p.initial_retraction_m) - self.direction * x_c

    def tension_n(self, r: float, x_c: float) -> float:
        return self.k * max(0.0, self.stretch_m(r, x_c))

    def initial_state(self, x_c: float = 0.0) -> np.ndarray:
        """At rest at r0, chamber 2 holding the initial line tension."""
        r0 = self.p.initial_retraction_m
        p2 = ATMOSPHERE_PA + self.tension_n(r0, x_c) / self.a2
        v = self.volume_m3(r0)
        if self.pneumatic:
            m = p2 * v / (self.p.gas_constant_j_kg_k * self.p.supply_temperature_k)
            return np.array([r0, m, p2, 0.0, 0.0])
        return np.array([r0, self.density(p2) * v, 0.0, 0.0])

    # --- flows ---------------------------------------------------------------------------------
    def mass_flows(
        self, y: np.ndarray, opening: float, supply_pa: float, return_pa: float | None = None
    ) -> tuple[float, float, float]:
        """(from supply, to return) mass flows [kg/s] and the chamber pressure, for a valve opening
        in [-1, 1] (> 0: supply -> chamber 2; < 0: chamber 2 -> return; 0: closed, holds)."""
        p = self.p
        p_ret = p.return_pa if return_pa is None else return_pa
        p2 = self.pressure_pa(y)
        area = p.valve_area_m2(opening)
        if area <= 0.0:
            return 0.0, 0.0, p2
        if self.pneumatic:
            t2 = self.gas_temperature_k(y, p2)
            if opening > 0.0:
                t_up = p.supply_temperature_k if supply_pa >= p2 else t2
                return (
                    gas_mass_flow_kg_s(
                        supply_pa, t_up, p2, area, p.valve_kd, p.gas_constant_j_kg_k, p.gamma, p.laminar_dp_pa
                    ),
                    0.0,
                    p2,
                )
            return (
                0.0,
                gas_mass_flow_kg_s(p2, t2, p_ret, area, p.valve_kd, p.gas_constant_j_kg_k, p.gamma, p.laminar_dp_pa),
                p2,
            )
        if opening > 0.0:
            rho_up = self.density(supply_pa) if supply_pa >= p2 else self.density(p2)
            return rho_up * orifice_flow_m3_s(supply_pa - p2, area, p.valve_kd, rho_up, p.laminar_dp_pa), 0.0, p2
        rho_up = self.density(p2) if p2 >= p_ret else self.density(p_ret)
        return 0.0, rho_up * orifice_flow_m3_s(p2 - p_ret, area, p.valve_kd, rho_up, p.laminar_dp_pa), p2

    def gas_temperature_k(self, y: np.ndarray, p2: float) -> float:
        return (
            p2 * self.volume_m3(y[0]) / (y[1] * self.p.gas_constant_j_kg_k) if y[1] > 0 else self.p.supply_temperature_k
        )

    def supply_density(self, supply_pa: float) -> float:
        if self.pneumatic:
            return supply_pa / (self.p.gas_constant_j_kg_k * self.p.supply_temperature_k)
        return self.density(supply_pa)

    # --- dynamics ------------------------------------------------------------------------------
    def _stop_force(self, r: float) -> tuple[float, float]:
        """End-stop force pushing r back into [0, stroke], and its slope d/dr (<= 0)."""
        p = self.p
        if r < 0.0:
            return -p.end_stop_stiffness_n_m * r, -p.end_stop_stiffness_n_m
        if r > p.stroke_m:
            return -p.end_stop_stiffness_n_m * (r - p.stroke_m), -p.end_stop_stiffness_n_m
        return 0.0, 0.0

    def velocity_m_s(
        self,
        y: np.ndarray,
        p2: float,
        tension_n: float,
        x_c: float = 0.0,
        v_c: float = 0.0,
        mass_rate_kg_s: float = 0.0,
    ) -> float:
        """r' of the massless piston (see the module docstring)."""
        p = self.p
        r = float(y[0])
        stop, stop_slope = self._stop_force(r)
        if self.pneumatic:
            return ((p2 - ATMOSPHERE_PA) * self.a2 - tension_n + stop) / p.friction_n_s_m
        m = float(y[1])
        length = p.dead_length_m + r
        p_raw = ATMOSPHERE_PA + p.bulk_modulus_pa * math.log(m / (p.density_kg_m3 * self.a2 * length))
        h = (p_raw - ATMOSPHERE_PA) * self.a2 - tension_n + stop
        taut = self.stretch_m(r, x_c) > 0.0
        h_m = p.bulk_modulus_pa * self.a2 / m
        h_r = -p.bulk_modulus_pa * self.a2 / length - (self.k if taut else 0.0) + stop_slope
        h_x = self.direction * self.k if taut else 0.0
        return -(h_m * mass_rate_kg_s + h_x * v_c + h / p.constraint_tau_s) / h_r

    def derivatives(
        self,
        y: np.ndarray,
        opening: float,
        x_c: float,
        supply_pa: float,
        v_c: float = 0.0,
        return_pa: float | None = None,
    ) -> tuple[np.ndarray, float]:
        """dy/dt, and the tension on the lines (which the cargo feels, pulled toward `direction`)."""
        dy, tension, _, _ = self.rates([float(v) for v in y], opening, x_c, supply_pa, v_c, return_pa)
        return np.array(dy), tension

    def rates(
        self,
        ya: list[float],
        opening: float,
        x_c: float,
        supply_pa: float,
        v_c: float = 0.0,
        return_pa: float | None = None,
    ) -> tuple[list[float], float, float, float]:
        """dy/dt as a list, the line tension, and the mass flows (from the supply, to the return) for
        the state ya as plain floats: the plant's right-hand side calls this ~70 times a step."""
        if self.pneumatic:
            return self._pneumatic_rates(ya[0], ya[1], ya[2], opening, x_c, supply_pa, return_pa)
        m_in, m_out, p2 = self.mass_flows(ya, opening, supply_pa, return_pa)  # type: ignore[arg-type]
        tension = self.tension_n(ya[0], x_c)
        rd = self.velocity_m_s(ya, p2, tension, x_c, v_c, m_in - m_out)  # type: ignore[arg-type]
        q_sup = m_in / self.supply_density(supply_pa)
        return [rd, m_in - m_out, q_sup, self.supply_power_w(m_in, q_sup, supply_pa, return_pa)], tension, m_in, m_out

    def _pneumatic_rates(
        self, r: float, m: float, p_state: float, opening: float, x_c: float, supply_pa: float, return_pa: float | None
    ) -> tuple[list[float], float, float, float]:
        """The nitrogen chamber (module docstring), fused: the same expressions as mass_flows,
        gas_temperature_k, tension_n, velocity_m_s and supply_power_w, each evaluated once."""
        p = self.p
        r_gas, t_sup = p.gas_constant_j_kg_k, p.supply_temperature_k
        p_ret = p.return_pa if return_pa is None else return_pa
        p2 = max(p_state, p.vapour_pressure_pa)
        v = self.a2 * (p.dead_length_m + max(r, -0.5 * p.dead_length_m))
        t2 = p2 * v / (m * r_gas) if m > 0 else t_sup
        area = p.valve_area_m2(opening)
        m_in = m_out = 0.0
        if area > 0.0:
            if opening > 0.0:
                m_in = gas_mass_flow_kg_s(
                    supply_pa, t_sup if supply_pa >= p2 else t2, p2, area, p.valve_kd, r_gas, p.gamma, p.laminar_dp_pa
                )
            else:
                m_out = gas_mass_flow_kg_s(p2, t2, p_ret, area, p.valve_kd, r_gas, p.gamma, p.laminar_dp_pa)
        tension = (
            0.0
            if self.parted
            else self.k * max(0.0, self.f_min / self.k + (r - p.initial_retraction_m) - self.direction * x_c)
        )
        stop = (
            -p.end_stop_stiffness_n_m * r
            if r < 0.0
            else (-p.end_stop_stiffness_n_m * (r - p.stroke_m) if r > p.stroke_m else 0.0)
        )
        rd = ((p2 - ATMOSPHERE_PA) * self.a2 - tension + stop) / p.friction_n_s_m
        q_sup = m_in / (supply_pa / (r_gas * t_sup))
        t_in = t_sup if m_in >= 0.0 else t2
        p_dot = p.gamma * r_gas / v * (m_in * t_in - m_out * t2) - p.gamma * p2 / v * self.a2 * rd
        power = m_in * r_gas * t_sup * math.log(max(supply_pa / max(p_ret, 1.0), 1.0)) if m_in > 0.0 else 0.0
        return [rd, m_in - m_out, p_dot, q_sup, power], tension, m_in, m_out

    def supply_power_w(self, m_in: float, q_sup: float, supply_pa: float, return_pa: float | None = None) -> float:
        """Power the supply spends on what the actuator draws [W], >= 0. Oil: supply pressure x
        supply flow (the thesis's 5.5). Nitrogen: a compressor's work, at least the isothermal
        compression of the drawn mass from the return side (the atmosphere, or the closed loop's
        return tank) to the supply pressure, m R T ln(p_s / p_r) - p_s Q alone would be the
        isothermal work's 1 / ln(p_s / p_r), 1/5.7 at 300 bar from the atmosphere (SPEC 5)."""
        if m_in <= 0.0:
            return 0.0
        if not self.pneumatic:
            return supply_pa * q_sup
        p = self.p
        p_ret = p.return_pa if return_pa is None else return_pa
        return m_in * p.gas_constant_j_kg_k * p.supply_temperature_k * math.log(max(supply_pa / max(p_ret, 1.0), 1.0))

    def outputs(
        self,
        y: np.ndarray,
        opening: float,
        x_c: float,
        supply_pa: float,
        v_c: float = 0.0,
        return_pa: float | None = None,
    ) -> ActuatorOutputs:
        m_in, m_out, p2 = self.mass_flows(y, opening, supply_pa, return_pa)
        q_sup = m_in / self.supply_density(supply_pa)
        rho2 = y[1] / self.volume_m3(float(y[0]))
        tension = self.tension_n(float(y[0]), x_c)
        return ActuatorOutputs(
            tension,
            p2,
            float(y[0]),
            self.velocity_m_s(y, p2, tension, x_c, v_c, m_in - m_out),
            q_sup,
            m_out / rho2 if rho2 > 0 else 0.0,
            self.supply_power_w(m_in, q_sup, supply_pa, return_pa),
            self.supplied_energy_j(y),
        )

    def supplied_volume_m3(self, y: np.ndarray) -> float:
        return float(y[self.n_states - 2])

    def supplied_energy_j(self, y: np.ndarray) -> float:
        return float(y[self.n_states - 1])


@dataclass
class SupplyBank:
    """Pressure bank (the thesis recommends it, 5.6; not simulated there): a finite supply whose
    pressure falls as the actuators draw from it and recovers as the pump refills it.

    hydraulic: a gas-charged accumulator bank of total volume V (gas pre-charge p0 at V), oil
    volume V_oil, gas polytropic p V_gas^n = p0 V^n; pneumatic: a nitrogen tank of volume V at the
    supply temperature (isothermal), p = m R T / V. The pump delivers up to `pump_power_w / p` (the
    thesis's power = pressure x flow; for nitrogen the compression work, pump_flow_m3_s), at most
    `pump_max_flow_m3_s`, while p is below the set
    pressure (a 1 % band above it, no overshoot). The return side is the atmosphere - for oil a
    vented reservoir; for nitrogen, with `return_volume_m3` > 0, the closed loop the thesis proposes
    (E.3): a low-pressure tank the actuators vent into (isothermal, starting at
    `return_precharge_pa`) and the compressor draws from, so its pressure rises as it fills."""

    medium: str
    volume_m3: float
    set_pressure_pa: float = 300e5
    precharge_pa: float = 150e5  # hydraulic: gas pre-charge
    polytropic_n: float = 1.4
    pump_power_w: float = 5e6
    pump_max_flow_m3_s: float = 1.0
    gas_constant_j_kg_k: float = 296.8
    temperature_k: float = 293.0
    return_volume_m3: float = 0.0  # pneumatic closed loop: low-pressure tank (0: vent to atmosphere)
    return_precharge_pa: float = 2e5

    def __post_init__(self) -> None:
        if self.medium not in MEDIA:
            raise ValueError(f"pressure bank medium {self.medium!r}: must be one of {', '.join(MEDIA)}")
        if self.return_volume_m3 < 0 or (self.return_volume_m3 > 0 and self.medium != "pneumatic"):
            raise ValueError(
                f"pressure bank return_volume_m3 = {self.return_volume_m3}: a closed return tank is for the "
                f"pneumatic medium (oil returns to a vented reservoir)"
            )
        for name in ("volume_m3", "set_pressure_pa", "precharge_pa", "pump_power_w", "pump_max_flow_m3_s"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"pressure bank {name} = {getattr(self, name)}: must be > 0")
        if self.medium == "hydraulic" and self.precharge_pa >= self.set_pressure_pa:
            raise ValueError(
                f"pressure bank precharge_pa {self.precharge_pa}: must be below set_pressure_pa {self.set_pressure_pa}"
            )

    def initial_state(self) -> float:
        """The stored quantity at the set pressure: oil volume [m3] or gas mass [kg]."""
        if self.medium == "hydraulic":
            v_gas = self.volume_m3 * (self.precharge_pa / self.set_pressure_pa) ** (1.0 / self.polytropic_n)
            return self.volume_m3 - v_gas
        return self.set_pressure_pa * self.volume_m3 / (self.gas_constant_j_kg_k * self.temperature_k)

    def pressure_pa(self, stored: float) -> float:
        if self.medium == "hydraulic":
            v_gas = max(self.volume_m3 - stored, 1e-6 * self.volume_m3)
            return (
                self.precharge_pa * (self.volume_m3 / v_gas) ** self.polytropic_n
                if stored > 0
                else self.precharge_pa * max(0.0, 1.0 + stored / self.volume_m3)
            )
        return max(stored, 0.0) * self.gas_constant_j_kg_k * self.temperature_k / self.volume_m3

    def pump_flow_m3_s(self, p_pa: float, inlet_pa: float = 1e5) -> float:
        """Volumetric pump delivery at the bank pressure. Oil: power / p. Nitrogen: the compressor's
        power is its (isothermal, at least) compression work from the inlet pressure (atmosphere or
        the return tank), p Q ln(p / p_in), so it delivers power / (p ln(p / p_in))."""
        band = 0.01 * self.set_pressure_pa
        throttle = min(1.0, max(0.0, (self.set_pressure_pa + band - p_pa) / band))
        work_per_volume = max(p_pa, 1e5)
        if self.medium == "pneumatic":
            work_per_volume *= max(math.log(max(p_pa, 1e5) / max(inlet_pa, 1e3)), 1e-3)
        return throttle * min(self.pump_max_flow_m3_s, self.pump_power_w / work_per_volume)

    @property
    def closed_return(self) -> bool:
        return self.return_volume_m3 > 0.0

    def initial_return_state(self) -> float:
        """Gas mass in the return tank [kg]."""
        return self.return_precharge_pa * self.return_volume_m3 / (self.gas_constant_j_kg_k * self.temperature_k)

    def return_pressure_pa(self, stored_return: float) -> float:
        return max(stored_return, 0.0) * self.gas_constant_j_kg_k * self.temperature_k / self.return_volume_m3

    def derivative(
        self,
        stored: float,
        drawn_mass_kg_s: float,
        density_kg_m3: float,
        stored_return: float | None = None,
        vented_mass_kg_s: float = 0.0,
    ) -> tuple[float, float, float]:
        """d(stored)/dt, d(stored_return)/dt and the pump's volumetric flow, for the actuators
        drawing drawn_mass_kg_s from the supply and venting vented_mass_kg_s to the return."""
        p = self.pressure_pa(stored)
        inlet = self.return_pressure_pa(stored_return) if self.closed_return and stored_return is not None else 1e5
        q_pump = self.pump_flow_m3_s(p, inlet)
        if self.medium == "hydraulic":
            return q_pump - drawn_mass_kg_s / density_kg_m3, 0.0, q_pump
        if self.closed_return and stored_return is not None:
            # the compressor can only draw what the return tank holds (throttled below 1 bar)
            q_pump *= min(1.0, max(0.0, (self.return_pressure_pa(stored_return) - 0.5e5) / 0.5e5))
            m_pump = q_pump * density_kg_m3
            return m_pump - drawn_mass_kg_s, vented_mass_kg_s - m_pump, q_pump
        return q_pump * density_kg_m3 - drawn_mass_kg_s, 0.0, q_pump
