"""Plant physics against closed forms (SPEC 2): steady state (B-3), free decay, tension-only lines."""

import numpy as np
import pytest

from hmr.summary import harmonic_amplitude
from sim_nodes.models.excitation import HarmonicExcitation, regular, smooth_ramp
from sim_nodes.models.lines import TensionOnlyLine, standard_lines
from sim_nodes.models.plant import BodyParameters, Plant1Dof, steady_amplitude_m

SWAY = BodyParameters(78.5e6, 80.0e6, 131.4e3)
SURGE = BodyParameters(78.5e6, 7.5e6, 1.0e3)
K_SWAY, K_SURGE = 1.15e6, 4.0e6


def settled_amplitude(body, k, force_n, omega, pretension_n=5e6, ramp_s=100.0, t_end=700.0, t_fit=300.0):
    plant = Plant1Dof(body, regular(force_n, omega, ramp_s), standard_lines(k, pretension_n))
    t, y = plant.simulate(t_end, 0.05)
    m = t >= t_fit
    return harmonic_amplitude(t[m], y[0, m], omega)


@pytest.mark.parametrize("omega", [0.3, 0.45, 0.63, 1.0])
def test_sway_steady_amplitude_equals_closed_form(omega):
    want = steady_amplitude_m(25e6, omega, SWAY.total_mass_kg, SWAY.damping_n_s_m, K_SWAY)
    got = settled_amplitude(SWAY, K_SWAY, 25e6, omega, pretension_n=20e6)
    assert got == pytest.approx(want, rel=0.01)


@pytest.mark.parametrize("omega", [0.4, 0.63, 1.0])
def test_surge_steady_amplitude_equals_closed_form(omega):
    want = steady_amplitude_m(8e6, omega, SURGE.total_mass_kg, SURGE.damping_n_s_m, K_SURGE)
    got = settled_amplitude(SURGE, K_SURGE, 8e6, omega, pretension_n=20e6)
    assert got == pytest.approx(want, rel=0.01)


def test_design_cases_match_spec_numbers():
    # SPEC 2: 0.266 m surge, 0.405 m sway at 0.63 rad/s; 0.267 / 0.407 m at 2 pi / 10 s (given to 3 decimals).
    assert steady_amplitude_m(8e6, 0.63, SURGE.total_mass_kg, SURGE.damping_n_s_m, K_SURGE) == pytest.approx(
        0.266, abs=1e-3
    )
    assert steady_amplitude_m(25e6, 0.63, SWAY.total_mass_kg, SWAY.damping_n_s_m, K_SWAY) == pytest.approx(
        0.405, abs=1e-3
    )
    w10 = 2 * np.pi / 10
    assert steady_amplitude_m(8e6, w10, SURGE.total_mass_kg, SURGE.damping_n_s_m, K_SURGE) == pytest.approx(
        0.267, abs=1e-3
    )
    assert steady_amplitude_m(25e6, w10, SWAY.total_mass_kg, SWAY.damping_n_s_m, K_SWAY) == pytest.approx(
        0.407, abs=1e-3
    )


@pytest.mark.parametrize("body,k", [(SWAY, K_SWAY), (SURGE, K_SURGE)])
def test_free_decay_frequency_is_sqrt_k_over_m(body, k):
    plant = Plant1Dof(body, HarmonicExcitation((0.0,), (1.0,)), standard_lines(k, 5e6), y=np.array([0.1, 0.0]))
    t, y = plant.simulate(2000.0, 0.05)
    x = y[0]
    # Upward zero crossings, interpolated.
    idx = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    omega_d = 2 * np.pi / np.mean(np.diff(tc))
    zeta = body.damping_n_s_m / (2 * np.sqrt(k * body.total_mass_kg))
    omega_n = np.sqrt(k / body.total_mass_kg)
    assert omega_d == pytest.approx(omega_n * np.sqrt(1 - zeta**2), rel=1e-3)
    # and it decays as the damping says: amplitude ratio per cycle exp(-zeta w_n T)
    peaks = [np.max(x[(t >= a) & (t < b)]) for a, b in zip(tc[:-1], tc[1:], strict=True)]
    ratio = peaks[-1] / peaks[0]
    want = np.exp(-zeta * omega_n * (tc[len(peaks) - 1] - tc[0]))  # envelope e^{-zeta w_n t}
    assert ratio == pytest.approx(want, rel=0.02)


def test_tension_only_line_never_pushes():
    line = TensionOnlyLine("a", +1, 1e6, 2e5)
    assert line.tension_n(0.0) == pytest.approx(2e5)
    assert line.tension_n(0.1) == pytest.approx(1e5)  # slackens as the cargo moves toward its fairlead side
    assert line.tension_n(0.2) == 0.0
    assert line.tension_n(0.5) == 0.0  # slack, not negative
    assert line.force_n(-0.1) == pytest.approx(3e5)


def test_standard_lines_stiffness_halves_when_one_goes_slack():
    k, t0 = 1.15e6, 2e5
    pos, neg = standard_lines(k, t0)

    def net(x):
        return pos.force_n(x) + neg.force_n(x)

    limit = 2 * t0 / k
    x1 = 0.5 * limit
    assert net(x1) == pytest.approx(-k * x1)
    x2, x3 = 2 * limit, 3 * limit
    assert (net(x3) - net(x2)) / (x3 - x2) == pytest.approx(-k / 2)
    assert pos.tension_n(x2) == 0.0


def test_low_pretension_makes_response_nonlinear_and_lines_go_slack():
    # Sway design case with a pretension that cannot hold 0.4 m: a line goes slack every cycle,
    # the system is softer than the linear closed form assumes.
    k = K_SWAY
    plant = Plant1Dof(SWAY, regular(25e6, 0.63, 100.0), standard_lines(k, 100e3))
    t, y = plant.simulate(500.0, 0.05)
    m = t > 300
    tensions = np.array([[line.tension_n(x) for line in plant.lines] for x in y[0, m]])
    assert (tensions == 0.0).any(axis=0).all()  # both lines go slack at some point
    assert (tensions >= 0.0).all()


def test_smooth_ramp():
    assert smooth_ramp(0.0, 10.0) == 0.0
    assert smooth_ramp(5.0, 10.0) == pytest.approx(0.5)
    assert smooth_ramp(20.0, 10.0) == 1.0
    assert smooth_ramp(3.0, 0.0) == 1.0


def test_step_by_step_equals_batch():
    exc = regular(25e6, 0.63, 50.0)
    a = Plant1Dof(SWAY, exc, standard_lines(K_SWAY, 5e6))
    b = Plant1Dof(SWAY, exc, standard_lines(K_SWAY, 5e6))
    t, y = a.simulate(60.0, 0.02)
    for _ in range(3000):
        b.step(0.02)
    assert b.position_m == pytest.approx(y[0, -1], abs=1e-6)


def test_ideal_actuators_driven_into_their_bounds_integrate_without_a_stall():
    """Regression (realtime mode, late commands held): openings driving several stand-in tensions
    to 0 within one step made the rate jump at the bound and RK45 fail ("step size less than
    spacing"; 83 of 200 such draws). Tensions end within [0, T_max]."""
    from sim_nodes.models.excitation import regular
    from sim_nodes.models.ideal_actuator import IdealTensionActuator
    from sim_nodes.models.lines import standard_lines
    from sim_nodes.models.plant import BodyParameters, Plant1Dof

    rng = np.random.default_rng(3)
    for _ in range(40):
        t0 = rng.uniform(5e4, 3e5, 4)
        acts = [
            IdealTensionActuator(f"a{i}", d, 4e6, 2e7, t)
            for i, (d, t) in enumerate(zip((1, 1, -1, -1), t0, strict=True))
        ]
        p = Plant1Dof(BodyParameters(8.6e7, 0.0, 1e3), regular(8e6, 0.63, 2.0), standard_lines(4e6, 1e6), acts)
        p.t = 5.55
        for _ in range(6):
            p.step(0.05, list(rng.uniform(-0.25, 0.1, 4)))
        assert np.all(p.y[2:] >= 0.0) and np.all(p.y[2:] <= 4e6)
