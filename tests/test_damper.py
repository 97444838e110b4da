"""Damping device of the Clamping system (issue 3, pure core): hand calculations and the
qualitative results of thesis 4.3 (asymmetric loop, force offset at zero velocity)."""

import math
from itertools import pairwise

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sim_nodes.models.damper import DamperParameters, DampingDevice, forced_motion, orifice_flow_m3_s, valve_area_m2

P = DamperParameters()
DEV = DampingDevice(P)


def test_geometry_and_prepressure():
    assert P.piston_area_m2 == pytest.approx(math.pi * 0.75**2 / 4)
    assert P.annulus_area_m2 == pytest.approx(math.pi * (0.75**2 - 0.35**2) / 4)
    assert P.stroke_m == pytest.approx(1.0)
    # Pascal (4-10): no net hydraulic force at the pre-pressures
    assert DEV.hydraulic_force_n(P.chamber1_prepressure_pa, P.chamber2_prepressure_pa) == pytest.approx(0.0, abs=1e-6)


def test_orifice_flow_matches_bernoulli_and_is_smooth_at_zero():
    a = valve_area_m2(0.05)
    dp = 20e5
    assert orifice_flow_m3_s(dp, a, 0.7, 872.0, 1e4) == pytest.approx(0.7 * a * math.sqrt(2 * dp / 872.0), rel=1e-4)
    assert orifice_flow_m3_s(-dp, a, 0.7, 872.0, 1e4) == pytest.approx(-0.7 * a * math.sqrt(2 * dp / 872.0), rel=1e-4)
    # finite slope through zero (laminar region), odd function
    q1 = orifice_flow_m3_s(1.0, a, 0.7, 872.0, 1e4)
    assert q1 > 0 and orifice_flow_m3_s(0.0, a, 0.7, 872.0, 1e4) == 0.0
    assert q1 / 1.0 == pytest.approx(0.7 * a * math.sqrt(2 / 872.0) / math.sqrt(1e4), rel=1e-3)


def test_closed_valve_stiffness_equals_hand_calculation():
    """Valve closed, piston pushed in slowly by 1 mm: chamber 1 compresses (beta Ap^2 / V1),
    chamber 2 expands against its accumulator (A2^2 / (V2/beta + C_acc)), plus the fender."""
    du = 1e-3
    ramp = 1.0

    def rhs(t, y):
        u, ud = du * min(t / ramp, 1.0), (du / ramp if t < ramp else 0.0)
        dp1, dp2, _ = DEV.pressure_rates(u, ud, y[0], y[1], 0.0)
        return [dp1, dp2]

    y0 = DEV.initial_state()[2:]
    sol = solve_ivp(rhs, (0, 2 * ramp), y0, method="Radau", rtol=1e-9, atol=1e-3, max_step=0.01)
    p1, p2 = sol.y[:, -1]
    k_num = (DEV.outward_force_n(du, 0.0, p1, p2) - DEV.outward_force_n(0.0, 0.0, *y0)) / du
    v1, v2 = DEV.chamber_volumes_m3(0.0)
    k_hand = (
        P.bulk_modulus_pa * P.piston_area_m2**2 / v1
        + P.annulus_area_m2**2 / (v2 / P.bulk_modulus_pa + DEV.accumulator_compliance_m3_pa(P.chamber2_prepressure_pa))
        + P.fender_stiffness_n_m
    )
    assert k_num == pytest.approx(k_hand, rel=0.01)
    assert 5e8 < k_num < 2e9  # SPEC 3: of order 1e9 N/m per device


def test_open_valve_steady_push_gives_the_orifice_pressure_drop():
    v = 0.05  # m/s, pushed in at constant speed
    d = 0.05

    def rhs(t, y):
        dp1, dp2, _ = DEV.pressure_rates(0.1 + v * t, v, y[0], y[1], d)
        return [dp1, dp2]

    sol = solve_ivp(rhs, (0, 2.0), DEV.initial_state()[2:], method="Radau", rtol=1e-8, atol=1.0)
    p1, p2 = sol.y[:, -1]
    # all of chamber 1's displaced flow goes through the control valve (the one-way valve is shut)
    q = P.piston_area_m2 * v
    dp_hand = 0.5 * P.density_kg_m3 * (q / (P.control_valve_kd * valve_area_m2(d))) ** 2
    assert p1 - p2 == pytest.approx(dp_hand, rel=0.02)


def test_forced_sinusoid_loop_is_asymmetric_with_offset_at_zero_velocity():
    r = forced_motion(DEV, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=0.025)
    last = r.t_s > r.t_s[-1] / 3
    comp = r.hydraulic_force_n[last & (r.u_dot_m_s > 0)].max()
    ext = np.abs(r.hydraulic_force_n[last & (r.u_dot_m_s < 0)]).max()
    assert comp > 10 * ext  # compression force much larger than extension
    # hand value of the peak: orifice drop at the peak flow Ap * A w
    q = P.piston_area_m2 * 0.15 * 0.63
    dp = 0.5 * P.density_kg_m3 * (q / (0.7 * valve_area_m2(0.025))) ** 2
    assert comp == pytest.approx(dp * P.piston_area_m2, rel=0.05)
    # at the turning points (velocity ~ 0) the force is not zero: the accumulator's offset
    turning = last & (np.abs(r.u_dot_m_s) < 0.02 * 0.15 * 0.63)
    assert turning.any()
    assert np.all(np.abs(r.hydraulic_force_n[turning]) > 1e3)
    assert np.all(r.p1_pa > 0) and np.all(r.p2_pa > 0)


@pytest.mark.parametrize("d", [0.05, 0.025])
def test_fluid_is_conserved_across_chambers_and_accumulator(d):
    r = forced_motion(DEV, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=d)
    mass = np.array([DEV.fluid_mass_kg(u, a, b) for u, a, b in zip(r.u_m, r.p1_pa, r.p2_pa, strict=True)])
    swept_mass = P.density_kg_m3 * P.piston_area_m2 * 0.3
    # the flows move mass from chamber to chamber; none is made or lost (to the integrator's tolerance)
    assert np.max(np.abs(mass - mass[0])) < 1e-5 * swept_mass


def test_peak_force_rises_as_the_control_valve_closes():
    peaks = [
        forced_motion(DEV, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=d).hydraulic_force_n.max()
        for d in (0.05, 0.04, 0.03, 0.02)
    ]
    assert all(b > a for a, b in pairwise(peaks))


def test_relief_valve_caps_chamber_pressure():
    r = forced_motion(DEV, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=0.005)
    assert r.p1_pa.max() - r.p2_pa.max() < P.relief_full_pa
    assert r.p1_pa.max() > P.relief_crack_pa


@pytest.mark.parametrize("precharge_bar", [2.0, 6.0])
def test_sensitivity_to_the_accumulator_precharge_is_small(precharge_bar):
    """The pre-charge is our choice (4 bar): the characteristic's peak force moves little with it."""
    base = forced_motion(DEV, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=0.025).hydraulic_force_n.max()
    other = DampingDevice(DamperParameters(accumulator_precharge_pa=precharge_bar * 1e5))
    peak = forced_motion(other, amplitude_m=0.15, omega_rad_s=0.63, control_diameter_m=0.025).hydraulic_force_n.max()
    assert peak == pytest.approx(base, rel=0.05)


def test_vapour_floor_is_continuous_and_never_crossed():
    """The cavitation floor: a falling pressure's rate goes to 0 continuously at Pv (no switch
    in the right-hand side: the grid checks, which the old hard floor fails), is untouched 40 bands
    above it, and a chamber that keeps emptying settles onto Pv (within the solver's tolerance; the
    hard floor did that too - the stall it caused is tests/test_clamping_stall.py's)."""
    pv, band = P.vapour_pressure_pa, P.vapour_band_pa
    assert DEV.vapour_factor(pv) == 0.0 and DEV.vapour_factor(pv - 1.0) == 0.0
    assert DEV.vapour_factor(pv + 40 * band) == 1.0 and DEV.vapour_factor(P.chamber1_prepressure_pa) == 1.0
    grid = np.linspace(pv - band, pv + 5 * band, 601)
    f = np.array([DEV.vapour_factor(x) for x in grid])
    assert (np.diff(f) >= 0).all() and np.abs(np.diff(f)).max() < 0.02  # monotone, no jump
    # chamber 1 expanding (rod pulled out at 1 m/s, valve closed) faster than the one-way valve
    # can fill it from chamber 2 (held at 20 bar): P1 falls onto the floor and stays above it
    sol = solve_ivp(
        lambda t, y: [DEV.pressure_rates(-1.0 * t, -1.0, y[0], y[1], 0.0)[0], 0.0],
        (0.0, 0.1),
        [5e5, 20e5],
        method="LSODA",
        rtol=1e-6,
        atol=1.0,
    )
    assert sol.success and sol.nfev < 20_000
    assert sol.y[0].min() >= pv - 1.0 and sol.y[0][-1] < pv + band  # (1 Pa: the integration's atol)
