"""Tension-tracking study (issue 4; thesis 5.4, 5.5): one actuator on its lines following a
demanded tension with the cores the graph runs (force controller, valve driver, actuator physics)
at 100 Hz. Each case is one run; the thesis's numbers are compared in the README."""

from dataclasses import replace

import pytest

from hmr.studies.tension import THESIS_CASE_1, TrackingCase, run

# (a study: `make test-all`, not `make test` - see pyproject's markers)
pytestmark = pytest.mark.slow

BASE = TrackingCase(duration_s=40.0, settle_s=20.0)  # two 10 s periods after settling
KPS = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(**kw):
        key = tuple(sorted(kw.items()))
        if key not in cache:
            cache[key] = run(replace(BASE, **kw)).metrics
        return cache[key]

    return get


def test_p_gain_lag_regime_and_flat_optimum(runs):
    """Too low a gain lags (error x5 or more); from there on the error is flat - the valve works
    like on/off - and the thesis's Kp = 1e-5 is within 1.5x of the best of the sweep."""
    rms = {kp: runs(kp_m_per_n=kp)["tension_error_rms_kn"] for kp in KPS}
    print({kp: round(v, 1) for kp, v in rms.items()})
    assert rms[1e-7] >= 5 * rms[1e-5]
    assert rms[1e-5] <= 1.5 * min(rms.values())


def test_pneumatic_error_is_larger_than_hydraulic_on_decreasing_tension(runs):
    hyd, pneu = runs(kp_m_per_n=1e-5), runs(kp_m_per_n=1e-5, medium="pneumatic")
    assert pneu["tension_error_rms_falling_kn"] > hyd["tension_error_rms_falling_kn"]


def test_actuator_1_under_a_thesis_like_demand_needs_the_thesis_flow_and_power():
    """F_min + max(0, 4,000 kN sin 0.63 t), cargo surging 0.3 m, 2 x 58 m lines, hydraulic, P 1e-5:
    peak flow and peak power within a factor 2 of the thesis's 0.26 m3/s and 7.9 MW (5.5, case 1)."""
    m = run(replace(BASE, demand="thesis", cargo_amplitude_m=0.3, duration_s=30.0, settle_s=10.0)).metrics
    print(m)
    assert THESIS_CASE_1["peak_flow_m3_s"] / 2 <= m["peak_flow_m3_s"] <= 2 * THESIS_CASE_1["peak_flow_m3_s"]
    assert THESIS_CASE_1["peak_power_mw"] / 2 <= m["peak_power_mw"] <= 2 * THESIS_CASE_1["peak_power_mw"]
    assert m["mean_power_mw"] < m["peak_power_mw"] and m["mean_flow_m3_s"] > 0.0


@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_improved_controller_beats_the_p_baseline(runs, medium):
    p = runs(kp_m_per_n=1e-5, medium=medium)
    ff = runs(controller="ff_pi", medium=medium)
    assert ff["tension_error_rms_kn"] < p["tension_error_rms_kn"]
