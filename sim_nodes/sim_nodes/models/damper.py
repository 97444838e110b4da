"""Semi-active hydraulic damping device of the Clamping system (thesis 4.2-4.3, App. D; SPEC 3).

One device: a cylinder whose rod end (with a pad) pushes against the cargo; chamber 1 (full bore)
on the cap side, chamber 2 (annulus) on the rod side; a control valve and a one-way valve (2 -> 1
only) between them; a pressure relief valve 1 -> 2; a gas-charged accumulator on chamber 2; a
rubber cone fender between rod end and housing, pushing the rod out.

Coordinates (SI): u is the inward displacement of the piston from its installed position
(u > 0: pushed into the cylinder; the thesis's x = -u). Chamber lengths are L1 - u and L2 + u,
so u runs from -L2 (fully extended, fender free when installed with pre-compression L2) to L1.
State of one device: [u, u_dot, P1, P2] (absolute pressures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ATMOSPHERE_PA = 1.0e5


@dataclass(frozen=True)
class DamperParameters:
    """Table D-1, D-2 and section 4.4, plus the choices the thesis does not make (marked)."""

    bore_m: float = 0.75
    rod_m: float = 0.35
    chamber1_length_m: float = 0.9
    chamber2_length_m: float = 0.1
    density_kg_m3: float = 872.0  # Shell Tellus S2 V32
    bulk_modulus_pa: float = 2.2e9  # isentropic
    control_valve_kd: float = 0.7
    one_way_valve_kd: float = 0.7
    one_way_valve_diameter_m: float = 0.05
    relief_valve_kd: float = 0.7
    relief_valve_diameter_m: float = 0.05
    relief_crack_pa: float = 30e6  # opens at 30 MPa ...
    relief_full_pa: float = 35e6  # ... fully open 5 MPa above
    chamber1_prepressure_pa: float = 5e5  # 5 bar (4.4); chamber 2 from Pascal (4-10)
    fender_stiffness_n_m: float = 1.75e6  # SCN1200 F0.6
    fender_precompression_m: float = 0.1
    # --- not given by the thesis: chosen, documented, sensitivity-tested ---------------------
    accumulator_precharge_pa: float = 4e5  # gas pre-charge, below the chamber-2 pre-pressure
    accumulator_polytropic_n: float = 1.4  # adiabatic gas at wave-period rates
    piston_mass_kg: float = 5000.0  # piston, rod and pad
    laminar_dp_pa: float = 1e4  # orifice laminar region (numerics, SPEC 3)
    vapour_pressure_pa: float = 2e3  # pressure floor (cavitation)
    vapour_band_pa: float = 1e3  # e-folding scale of the floor: a falling rate x (1 - exp(-(P-Pv)/band))
    end_stop_stiffness_n_m: float = 5e9
    end_stop_damping_n_s_m: float = 5e6

    @property
    def piston_area_m2(self) -> float:
        return math.pi * self.bore_m**2 / 4.0

    @property
    def annulus_area_m2(self) -> float:
        return self.piston_area_m2 - math.pi * self.rod_m**2 / 4.0

    @property
    def stroke_m(self) -> float:
        return self.chamber1_length_m + self.chamber2_length_m

    @property
    def accumulator_volume_m3(self) -> float:
        """Total accumulator volume = the cylinder's fluid volume (thesis 4.4)."""
        return self.piston_area_m2 * self.chamber1_length_m + self.annulus_area_m2 * self.chamber2_length_m

    @property
    def chamber2_prepressure_pa(self) -> float:
        """Pascal (4-10): P1 A1 = P2 A2 with the valves closed."""
        return self.chamber1_prepressure_pa * self.piston_area_m2 / self.annulus_area_m2


def orifice_flow_m3_s(dp_pa: float, area_m2: float, kd: float, density: float, laminar_dp_pa: float) -> float:
    """(4-2) Q = kd A sqrt(2 dP / rho), signed, with a laminar region for |dP| << laminar_dp_pa:
    Q = kd A sqrt(2/rho) dP / (dP^2 + dp_cr^2)^(1/4) (finite slope at dP = 0, so stiff solvers
    do not stall; within 0.5 % of the turbulent law for |dP| > 10 dp_cr)."""
    if area_m2 <= 0.0:
        return 0.0
    return kd * area_m2 * math.sqrt(2.0 / density) * dp_pa / (dp_pa * dp_pa + laminar_dp_pa * laminar_dp_pa) ** 0.25


def valve_area_m2(diameter_m: float) -> float:
    return math.pi * max(diameter_m, 0.0) ** 2 / 4.0


@dataclass(frozen=True)
class DamperFlows:
    control_m3_s: float  # 1 -> 2 (signed)
    one_way_m3_s: float  # 2 -> 1 (>= 0)
    relief_m3_s: float  # 1 -> 2 (>= 0)
    relief_opening: float  # 0 .. 1


class DampingDevice:
    """Pure physics of one device; the plant integrates its state with the cargo's."""

    def __init__(self, p: DamperParameters = DamperParameters()) -> None:
        self.p = p
        self.ap = p.piston_area_m2
        self.a2 = p.annulus_area_m2

    # --- initial state -------------------------------------------------------------------
    def initial_state(self) -> list[float]:
        """Installed (u = 0, fender pre-compressed) and settled. Pre-pressurised with the valves
        closed, the chambers stand at their Pascal pressures (4-10), P2 > P1; once the valves open,
        the one-way valve lets chamber 2 feed chamber 1 until both hold the same pressure - the
        state a device waits in. That pressure conserves the liquid's mass."""
        from scipy.optimize import brentq

        p = self.p
        m0 = self.fluid_mass_kg(0.0, p.chamber1_prepressure_pa, p.chamber2_prepressure_pa)
        p_eq = brentq(
            lambda x: self.fluid_mass_kg(0.0, x, x) - m0,
            p.chamber1_prepressure_pa * 0.5,
            p.chamber2_prepressure_pa * 2.0,
            xtol=1e-3,
        )
        return [0.0, 0.0, p_eq, p_eq]

    # --- constitutive parts ----------------------------------------------------------------
    def chamber_volumes_m3(self, u: float) -> tuple[float, float]:
        p = self.p
        return (max(p.chamber1_length_m - u, 1e-3) * self.ap, max(p.chamber2_length_m + u, 1e-3) * self.a2)

    def gas_volume_m3(self, p2: float) -> float:
        """Gas volume of the accumulator at chamber-2 pressure p2 (polytropic from the pre-charge;
        below the pre-charge the accumulator holds no fluid and the gas fills it)."""
        p = self.p
        return p.accumulator_volume_m3 * min(
            1.0, (p.accumulator_precharge_pa / max(p2, 1.0)) ** (1.0 / p.accumulator_polytropic_n)
        )

    def accumulator_compliance_m3_pa(self, p2: float) -> float:
        """-dV_gas/dP: fluid volume the accumulator takes per pascal (0 while empty of fluid)."""
        p = self.p
        if p2 <= p.accumulator_precharge_pa:
            return 0.0
        return self.gas_volume_m3(p2) / (p.accumulator_polytropic_n * p2)

    def flows(self, p1: float, p2: float, control_diameter_m: float) -> DamperFlows:
        p = self.p
        dp = p1 - p2
        q_cv = orifice_flow_m3_s(
            dp, valve_area_m2(control_diameter_m), p.control_valve_kd, p.density_kg_m3, p.laminar_dp_pa
        )
        q_ow = max(
            0.0,
            orifice_flow_m3_s(
                -dp, valve_area_m2(p.one_way_valve_diameter_m), p.one_way_valve_kd, p.density_kg_m3, p.laminar_dp_pa
            ),
        )
        opening = min(1.0, max(0.0, (dp - p.relief_crack_pa) / (p.relief_full_pa - p.relief_crack_pa)))
        q_rv = (
            orifice_flow_m3_s(
                dp,
                opening * valve_area_m2(p.relief_valve_diameter_m),
                p.relief_valve_kd,
                p.density_kg_m3,
                p.laminar_dp_pa,
            )
            if opening > 0.0
            else 0.0
        )
        return DamperFlows(q_cv, q_ow, q_rv, opening)

    def hydraulic_force_n(self, p1: float, p2: float) -> float:
        """(4-9) Fd = P1 Ap - P2 (Ap - Ar): pushes the rod out (against the cargo)."""
        return p1 * self.ap - p2 * self.a2

    def fender_force_n(self, u: float) -> float:
        """Fender between rod end and housing: compressed by precompression + u, pushes the rod out."""
        return self.p.fender_stiffness_n_m * max(0.0, self.p.fender_precompression_m + u)

    def end_stop_force_n(self, u: float, u_dot: float) -> float:
        """Outward force of the end stops (stiff, damped, only while engaged)."""
        p = self.p
        if u > p.chamber1_length_m:  # bottomed out: pushes the rod back out
            return p.end_stop_stiffness_n_m * (u - p.chamber1_length_m) + p.end_stop_damping_n_s_m * max(u_dot, 0.0)
        if u < -p.chamber2_length_m:  # fully extended: holds it in
            return -(
                p.end_stop_stiffness_n_m * (-p.chamber2_length_m - u) + p.end_stop_damping_n_s_m * max(-u_dot, 0.0)
            )
        return 0.0

    def outward_force_n(self, u: float, u_dot: float, p1: float, p2: float) -> float:
        """Everything in the device pushing the rod end outward (toward the cargo)."""
        return self.hydraulic_force_n(p1, p2) + self.fender_force_n(u) + self.end_stop_force_n(u, u_dot)

    # --- dynamics --------------------------------------------------------------------------
    def density_kg_m3(self, pressure_pa: float) -> float:
        """rho(P) = rho0 exp((P - P_atm) / beta): the constant-bulk-modulus liquid."""
        return self.p.density_kg_m3 * math.exp((pressure_pa - ATMOSPHERE_PA) / self.p.bulk_modulus_pa)

    def pressure_rates(
        self, u: float, u_dot: float, p1: float, p2: float, control_diameter_m: float
    ) -> tuple[float, float, DamperFlows]:
        """(4-1) per chamber, dV/dt + V/beta dP/dt = Q_in, written for mass: the orifice flows (4-2)
        carry the upstream density, so the liquid's mass is conserved exactly (the volumetric form
        leaks by the loop's P dV / beta every cycle). Chamber 2 shares its pressure with the
        accumulator: the gas compliance adds to the liquid's."""
        p = self.p
        v1, v2 = self.chamber_volumes_m3(u)
        f = self.flows(p1, p2, control_diameter_m)
        q12 = f.control_m3_s + f.relief_m3_s - f.one_way_m3_s  # net volumetric flow 1 -> 2
        rho1, rho2 = self.density_kg_m3(p1), self.density_kg_m3(p2)
        m12 = q12 * (rho1 if q12 > 0.0 else rho2)  # mass flow 1 -> 2
        v_acc_fluid = p.accumulator_volume_m3 - self.gas_volume_m3(p2)
        # chamber 1 shrinks by Ap u_dot, chamber 2 grows by A2 u_dot
        dp1 = p.bulk_modulus_pa / v1 * (self.ap * u_dot - m12 / rho1)
        dp2 = (m12 / rho2 - self.a2 * u_dot) / (
            (v2 + v_acc_fluid) / p.bulk_modulus_pa + self.accumulator_compliance_m3_pa(p2)
        )
        # cavitation: the liquid does not go below its vapour pressure (vapour fills the volume)
        if dp1 < 0.0:
            dp1 *= self.vapour_factor(p1)
        if dp2 < 0.0:
            dp2 *= self.vapour_factor(p2)
        return dp1, dp2, f

    def vapour_factor(self, pressure_pa: float) -> float:
        """What is left of a falling pressure's rate near the vapour pressure: 1 - exp(-(P - Pv) /
        band), 0 at and below the floor. A hard floor (rate set to 0 at Pv) is a switch in the
        right-hand side: with the chamber emptying faster than the valves fill it, the state sits on
        the switch and an adaptive integrator chatters there (tests/test_clamping_stall.py). This
        floor is continuous, the pressure approaches Pv without crossing it, and 40 bands above
        the floor the factor is 1.0 exactly in floating point (exp(-40) < 2^-53). No vapour volume
        is tracked (nor was it by the hard floor): a cavitating chamber gains liquid mass."""
        x = (pressure_pa - self.p.vapour_pressure_pa) / self.p.vapour_band_pa
        if x >= 40.0:
            return 1.0
        return -math.expm1(-x) if x > 0.0 else 0.0

    def fluid_mass_kg(self, u: float, p1: float, p2: float) -> float:
        """Liquid in chamber 1, chamber 2 and the accumulator: constant in a sealed device."""
        p = self.p
        v1, v2 = self.chamber_volumes_m3(u)
        v_acc_fluid = p.accumulator_volume_m3 - self.gas_volume_m3(p2)
        return self.density_kg_m3(p1) * v1 + self.density_kg_m3(p2) * (v2 + v_acc_fluid)


@dataclass(frozen=True)
class ForcedMotionResult:
    t_s: np.ndarray
    u_m: np.ndarray
    u_dot_m_s: np.ndarray
    p1_pa: np.ndarray
    p2_pa: np.ndarray
    force_n: np.ndarray  # outward force of the device on whatever pushes it (hydraulic + fender + stops)
    hydraulic_force_n: np.ndarray


def forced_motion(
    device: DampingDevice,
    *,
    amplitude_m: float,
    omega_rad_s: float,
    control_diameter_m: float,
    centre_m: float | None = None,
    periods: float = 3.0,
    samples_per_period: int = 400,
) -> ForcedMotionResult:
    """The thesis's damper characteristic test (Figures 4-6 .. 4-9): the piston is driven along
    u(t) = centre + A sin(w t) - here centred at u = A, so the rod is pushed in from its installed
    position and back, as the cargo does - and the chamber pressures follow (stiff: Radau)."""
    from scipy.integrate import solve_ivp

    centre = amplitude_m if centre_m is None else centre_m

    def kin(t: float) -> tuple[float, float]:
        return centre + amplitude_m * math.sin(omega_rad_s * t), amplitude_m * omega_rad_s * math.cos(omega_rad_s * t)

    def rhs(t: float, y: np.ndarray) -> list[float]:
        u, ud = kin(t)
        dp1, dp2, _ = device.pressure_rates(u, ud, y[0], y[1], control_diameter_m)
        return [dp1, dp2]

    # Start at rest pressures with the piston at the centre (pressures equilibrate within the first cycle).
    t_end = periods * 2.0 * math.pi / omega_rad_s
    t_eval = np.linspace(0.0, t_end, int(periods * samples_per_period) + 1)
    y0 = device.initial_state()[2:]
    sol = solve_ivp(
        rhs, (0.0, t_end), y0, method="Radau", t_eval=t_eval, rtol=1e-7, atol=1.0, max_step=t_end / (periods * 200)
    )
    if not sol.success:
        raise RuntimeError(f"forced motion integration failed: {sol.message}")
    u = np.array([kin(t)[0] for t in sol.t])
    ud = np.array([kin(t)[1] for t in sol.t])
    p1, p2 = sol.y
    fh = np.array([device.hydraulic_force_n(a, b) for a, b in zip(p1, p2, strict=True)])
    f = np.array([device.outward_force_n(a, b, c, d) for a, b, c, d in zip(u, ud, p1, p2, strict=True)])
    return ForcedMotionResult(sol.t, u, ud, p1, p2, f, fh)
