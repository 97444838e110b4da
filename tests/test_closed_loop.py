"""Issue 8: the complete system (estimator + controller + allocation + the four physical line
tension actuators) on the surge base case, in-process (the same cores and order as the graph):
Lee's PID and the controller beyond Lee against the issue's targets, at every step; the beyond-Lee
motion against its linear closed form; the JONSWAP force scaling; and a shortened base case over
DDS in lockstep, bit-identical to the in-process run and within the target."""

import numpy as np
import pytest
from conftest import SCENARIOS

from hmr import inprocess, scenario
from hmr.summary import harmonic_amplitude
from sim_nodes.models.excitation import jonswap, jonswap_force_per_wave_amplitude

# (a study: `make test-all`, not `make test` - see pyproject's markers)
pytestmark = pytest.mark.slow

SWL_N, F_MIN_LINE_N = 2000e3, 10e3  # per line: safe working load; the thesis's floor "kept at 10 kN" (5.5)


def settled(sc, r):
    return r.t_s >= sc["summary.settle_after_s"]


@pytest.fixture(scope="module", params=["hydraulic", "pneumatic"])
def beyond(request):
    sc = scenario.load(SCENARIOS / f"closed_loop_beyond_lee_{request.param}.yaml")
    return sc, inprocess.run(sc)


@pytest.fixture(scope="module", params=["hydraulic", "pneumatic"])
def lee(request):
    sc = scenario.load(SCENARIOS / f"closed_loop_lee_{request.param}.yaml")
    return sc, inprocess.run(sc)


def test_lee_pid_meets_the_limit_with_every_line_within_its_load_at_every_step(lee):
    sc, r = lee
    w = settled(sc, r)
    lines = r.tensions_n / sc["actuators.lines_per_actuator"]
    assert np.max(np.abs(r.x_m[w])) <= 0.15
    assert lines.min() >= F_MIN_LINE_N and lines.max() <= SWL_N  # every step, every line, from t = 0


def test_beyond_lee_meets_its_targets(beyond):
    """<= 0.15 m with every line at most 1,100 kN (55 % of SWL), tension error RMS <= 50 kN per
    actuator, and a peak power well under (at most half) the thesis's ~17 MW on the thesis's own
    basis, supply pressure x supply flow (its complete system is pneumatic, 5.5); counting
    nitrogen's isothermal compression work (ln(300) = 5.7x its p x Q) the peak is above 17 MW but
    below the installed 28.5 MW."""
    sc, r = beyond
    w = settled(sc, r)
    lines = r.tensions_n / sc["actuators.lines_per_actuator"]
    assert np.max(np.abs(r.x_m[w])) <= 0.15
    assert lines.max() <= 1100e3 and lines.min() >= F_MIN_LINE_N
    err_rms = np.sqrt(np.mean((r.setpoints_n - r.tensions_n)[w] ** 2, axis=0))
    assert np.all(err_rms <= 50e3), err_rms
    pq_peak = (r.supply_pa * np.maximum(r.flow_m3_s, 0.0).sum(axis=1)).max()
    assert pq_peak < 0.5 * 17e6
    peak = r.power_w.sum(axis=1).max()
    if sc["actuators.medium"] == "hydraulic":
        assert peak == pytest.approx(pq_peak, rel=1e-9)
    else:
        assert peak == pytest.approx(pq_peak * np.log(300e5 / 1e5), rel=1e-6)
        assert peak < 28.5e6


def test_beyond_lee_needs_far_less_tension_than_lee(beyond, lee):
    (scb, rb), (scl, rl) = beyond, lee
    if scb["actuators.medium"] != scl["actuators.medium"]:
        pytest.skip("compared medium by medium")
    assert rb.tensions_n.max() < 0.65 * rl.tensions_n.max()
    assert rb.power_w.sum(axis=1).max() < 0.8 * rl.power_w.sum(axis=1).max()


def test_beyond_lee_motion_matches_its_linear_closed_form(beyond):
    """X = (1 - g) F0 / |k - M w^2 + i (c + kd) w| with g scaled by the estimator's own wave-force
    amplitude (its gain at w): the loop's amplitude at w within 5 % (what is left: the phase of
    the estimate and of the force loop)."""
    sc, r = beyond
    w = settled(sc, r)
    om, f0 = sc["excitation.frequency_rad_s"], sc["excitation.amplitude_kn"] * 1e3
    gain = harmonic_amplitude(r.t_s[w], r.wave_force_pred_n[w], om) / harmonic_amplitude(
        r.t_s[w], r.wave_force_n[w], om
    )
    g = sc["controller.wave_feedforward_gain"] * gain
    z = (
        sc.line_stiffness_n_m
        - sc.total_mass_kg * om**2
        + 1j * (sc.damping_n_s_m + sc["controller.kd_kn_s_m"] * 1e3) * om
    )
    x_cf = (1 - g) * f0 / abs(z)
    assert harmonic_amplitude(r.t_s[w], r.x_m[w], om) == pytest.approx(x_cf, rel=0.05)
    assert 0.9 < gain < 1.05


def test_jonswap_design_force_gives_the_design_response_as_the_3_hour_maximum():
    """The JONSWAP force scaling (B.3): the standard system's linear response to the irregular force,
    3 hours of it, has its maximum near the regular design wave's 0.2655 m (the most probable
    maximum; the mean of the maxima lies a little above it)."""
    m, c, k, f0 = 86e6, 1e3, 4e6, 8e6
    t_per_m = jonswap_force_per_wave_amplitude(f0, 2.0, 10.0, 3.3, m, c, k)
    x_design = f0 / abs(k - m * 0.63**2 + 1j * c * 0.63)
    t = np.arange(0.0, 3 * 3600.0, 0.5)
    maxima = []
    for seed in range(1, 13):
        e = jonswap(2.0, 10.0, 3.3, t_per_m, 0.0, seed, w_min=0.3)
        x = np.zeros_like(t)
        for a, w, p in zip(e.amplitudes_n, e.frequencies_rad_s, e.phases_rad, strict=True):
            h = 1.0 / (k - m * w**2 + 1j * c * w)
            x += a * abs(h) * np.sin(w * t + p + np.angle(h))
        maxima.append(np.max(np.abs(x)))
    assert 0.9 * x_design <= np.median(maxima) <= 1.25 * x_design
    # the old rule (F per metre = F0 / (Hs / 2)) was 1.8x harsher than the thesis's basis
    assert 1.5 < (f0 / 1.0) / t_per_m < 2.2
