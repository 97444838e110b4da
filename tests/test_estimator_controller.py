"""Issue 8: the Kalman estimator (noise independent of the exchange rate, the Riccati gain, gating,
dropouts, NIS), the beyond-Lee controller against its linear closed form, the biased allocator."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.stats import chi2

from control_nodes.core.allocator import ActuatorSlot, PidController, TensionAllocator, closed_form_response
from control_nodes.core.estimator import AxisFilter

M, K, C, F0, W = 8.6e7, 4e6, 1e3, 8e6, 0.63  # the surge base case (SPEC 2, 5)
WAVE = dict(
    mass_kg=M,
    damping_n_s_m=C,
    wave_frequency_rad_s=W,
    wave_force_sigma_n=1e6,
    wave_damping_ratio=0.05,
    force_noise_n=1e3,
)  # the shipped closed-loop scenarios' filter


def truth(t):
    """Steady state of the standard system under F0 sin(w t): x, v, wave force."""
    x = F0 / (K - M * W**2 + 1j * C * W)
    e = np.exp(1j * W * t)
    return (x * e).imag, (1j * W * x * e).imag, F0 * np.sin(W * t)


def run_filter(model, rate_hz, *, seconds=200.0, sample_hz=10.0, outliers=(), missing=(), dropout=None, **kw):
    """Feed a filter 2 mm samples at sample_hz of the standard system's steady motion (and its
    line force -k x); returns times, estimates at every step, the filter."""
    dt = 1.0 / rate_hz
    f = AxisFilter(model=model, dt_s=dt, measurement_sigma_m=0.002, **kw)
    dec = int(round(rate_hz / sample_hz))
    rng = np.random.default_rng(7)
    ts, est = [], []
    for k in range(int(round(seconds * rate_hz))):
        t = k * dt
        x, _, _ = truth(t)
        z = None
        if k % dec == 0:
            n = rng.normal(0.0, 0.002)
            z = x + n
            if (k // dec) in outliers:
                z = x + 0.5
            if (k // dec) in missing:
                z = None
            if dropout is not None and dropout[0] <= t < dropout[1]:
                z = None
        ts.append(t)
        est.append(f.step(z, -K * x))
    return np.array(ts), est, f


@pytest.mark.parametrize("model,kw", [("constant_acceleration", {"jerk_psd_m2_s5": 1e-3}), ("wave_force", WAVE)])
def test_estimate_and_its_noise_do_not_depend_on_the_exchange_rate(model, kw):
    """The same 10 Hz samples through the filter stepped at 20, 50 and 100 Hz: at the sample instants
    the estimates agree, and so does the velocity noise (the old psd / dt discretisation gave a
    filter 25x more nervous at 100 Hz than at 20 Hz)."""
    out = {}
    for hz in (20, 50, 100):
        t, est, _ = run_filter(model, hz, **kw)
        dec = hz // 10
        sel = slice(0, None, dec)
        v = np.array([e.v_m_s for e in est])[sel]
        tt = t[sel]
        out[hz] = (v, np.std(v - truth(tt)[1]))
    v20, s20 = out[20]
    for hz in (50, 100):
        v, s = out[hz]
        assert abs(s / s20 - 1.0) < 0.02, f"{model}: velocity error std {s:.5f} at {hz} Hz vs {s20:.5f} at 20 Hz"
        assert np.max(np.abs(v - v20)) < 0.05 * np.max(np.abs(v20))


def test_steady_state_gain_of_the_simple_model_is_the_riccati_solution():
    """The filter's gain after it settles equals the discrete Riccati solution of the continuous
    white-jerk model discretised here by hand (the integral of e^{A s} G q G^T e^{A^T s}), not by
    the filter's own matrices - the old psd / dt noise fails this."""
    dt, q, r = 0.05, 1e-3, 0.002**2
    f = AxisFilter(model="constant_acceleration", dt_s=dt, measurement_sigma_m=math.sqrt(r), jerk_psd_m2_s5=q)
    rng = np.random.default_rng(1)
    for _ in range(3000):
        f.step(float(rng.normal(0.0, 0.002)))
    phi = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    qd = q * np.array(
        [[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2], [dt**3 / 6, dt**2 / 2, dt]]
    )
    h = np.array([[1.0, 0.0, 0.0]])
    p = solve_discrete_are(phi.T, h.T, qd, np.array([[r]]))  # a-priori covariance
    k_riccati = p @ h.T / (h @ p @ h.T + r)
    assert np.allclose(f.kf.K, k_riccati, rtol=1e-6, atol=1e-12)


def test_outliers_are_rejected_and_counted():
    bad = (300, 500, 501, 900)
    _, lost, _ = run_filter("wave_force", 20, missing=bad, **WAVE)
    _, dirty, f = run_filter("wave_force", 20, outliers=bad, **WAVE)
    assert f.rejected_count == len(bad)
    dx = max(abs(a.x_m - b.x_m) for a, b in zip(lost, dirty, strict=True))
    assert dx < 1e-12  # a rejected sample leaves the estimate as if it had been lost
    assert sum(e.measurement_rejected for e in dirty) == len(bad)


def test_a_real_jump_is_taken_after_the_gate_max():
    f = AxisFilter(
        model="constant_acceleration", dt_s=0.1, measurement_sigma_m=0.002, jerk_psd_m2_s5=1e-3, gate_max_consecutive=5
    )
    for _ in range(300):
        f.step(0.0)
    for _ in range(30):
        e = f.step(0.3)
    assert f.rejected_count == 5 and abs(e.x_m - 0.3) < 0.01


def test_dropouts_are_bridged_by_prediction():
    """1 s without samples (10 lost): the wave_force model predicts the oscillation through it to
    within 1 cm of a 0.27 m motion, far closer than the constant-acceleration model does."""
    err = {}
    for model, kw in (("wave_force", WAVE), ("constant_acceleration", {"jerk_psd_m2_s5": 1e-3})):
        t, est, _ = run_filter(model, 20, dropout=(150.0, 151.0), **kw)
        gap = (t >= 150.0) & (t < 151.0)
        err[model] = np.max(np.abs(np.array([e.x_m for e in est])[gap] - truth(t[gap])[0]))
        assert all(not e.measurement_used for e, g in zip(est, gap, strict=True) if g)
        cov = np.array([e.covariance[0, 0] for e in est])
        assert cov[gap].max() > cov[t < 150.0][-1]  # the filter knows it is less sure
    assert err["wave_force"] < 0.01 and err["wave_force"] < 0.5 * err["constant_acceleration"]


def test_nis_in_its_chi_square_band_on_a_nominal_run():
    t, est, _ = run_filter("wave_force", 20, seconds=400.0, **WAVE)
    nis = np.array([e.nis for e in est if e.measurement_used and e.nis == e.nis])[200:]
    n = len(nis)
    assert chi2.ppf(0.025, n) / n <= nis.mean() <= chi2.ppf(0.975, n) / n


def test_wave_force_estimate_follows_the_wave_force():
    t, est, _ = run_filter("wave_force", 20, **WAVE)
    sel = t > 100
    fw = np.array([e.wave_force_n for e in est])[sel]
    err = fw - truth(t[sel])[2]
    assert np.sqrt(np.mean(err**2)) < 0.1 * F0


def test_closed_form_of_the_controllers():
    """Lee's damping needs ~6,600 kN for 0.15 m; the feedforward (or virtual mass) in phase with the
    inertia about half (SPEC 5: F0 - |Z0| X = 3,480 kN); a positive Kp makes it worse."""
    x0, _ = closed_form_response(F0, W, M, C, K, PidController(0, 0, 0, 0))
    assert x0 == pytest.approx(0.2655, abs=5e-4)
    x_d, f_d = closed_form_response(F0, W, M, C, K, PidController(0, 0, 7.0e7, 0))
    x_ff, f_ff = closed_form_response(F0, W, M, C, K, PidController(0, 0, 0, 0, wave_feedforward_gain=1 - 0.15 / x0))
    x_vm, f_vm = closed_form_response(F0, W, M, C, K, PidController(0, 0, 0, 0, virtual_mass_kg=58.5e6))
    assert x_ff == pytest.approx(0.15, rel=1e-6) and f_ff == pytest.approx(F0 - 30.13e6 * 0.15, rel=2e-3)
    assert x_vm == pytest.approx(0.15, rel=5e-3) and f_vm == pytest.approx(f_ff, rel=5e-3)
    assert x_d < 0.15 and f_d > 1.8 * f_ff
    assert closed_form_response(F0, W, M, C, K, PidController(2e6, 0, 0, 0))[0] > x0


def test_controller_terms_and_output_limit():
    c = PidController(0, 0, 0, 0, virtual_mass_kg=1e7, wave_feedforward_gain=0.5, force_limit_n=3e6)
    assert c.force_n(0, 0, 0.05, False, a_m_s2=0.1) == pytest.approx(-1e6)
    assert c.force_n(0, 0, 0.05, False, wave_force_n=4e6) == pytest.approx(-2e6)
    assert c.force_n(0, 0, 0.05, False, wave_force_n=1e8) == pytest.approx(-3e6)


def allocator(**kw):
    slots = [
        ActuatorSlot("front_1", 1, 3.6e6),
        ActuatorSlot("front_2", 1, 3.6e6),
        ActuatorSlot("aft_1", -1, 3.6e6),
        ActuatorSlot("aft_2", -1, 3.6e6),
    ]
    return TensionAllocator(slots, 1e5, **kw)


def test_biased_allocation_gives_the_demand_within_limits_and_hands_over_smoothly():
    a = allocator(bias_tension_n=4e5)
    demands = np.linspace(-20e6, 20e6, 4001)
    prev = None
    for d in demands:
        r = a.allocate(float(d))
        t = r.tensions_n
        assert np.all(t >= 1e5 - 1e-6) and np.all(t <= 3.6e6 + 1e-6)  # never slack, never beyond the limit
        if not r.saturated:
            assert r.force_allocated_n == pytest.approx(d, abs=1.0)  # the demand where no limit binds
        if prev is not None:
            assert (
                np.max(np.abs(t - prev)) <= 0.5 * (demands[1] - demands[0]) * 1.0001
            )  # continuous, slope <= 1/2 per side
        prev = t
    r0 = a.allocate(0.0)
    assert list(r0.tensions_n) == pytest.approx([5e5] * 4)  # minimum + bias at zero demand
    r = a.allocate(15e6)  # beyond what the lines can give:
    assert r.saturated and list(r.tensions_n) == pytest.approx(
        [3.6e6, 3.6e6, 1e5, 1e5]
    )  # the aft side gives up its bias
    assert r.force_allocated_n == pytest.approx(2 * (3.6e6 - 1e5))


def test_allocation_with_unequal_counts_reaches_the_most_the_lines_can_give():
    slots = [ActuatorSlot(f"front_{i}", 1, 3.6e6) for i in range(3)] + [ActuatorSlot("aft_1", -1, 3.6e6)]
    a = TensionAllocator(slots, 1e5, bias_tension_n=4e5)
    assert a.allocate(0.0).force_allocated_n == pytest.approx(0.0, abs=1e-3)
    for d in np.linspace(-3.3e6, 10.5e6, 500):
        r = a.allocate(float(d))
        assert not r.saturated and r.force_allocated_n == pytest.approx(d, abs=1.0)
        assert r.tensions_n.min() >= 1e5 - 1e-6 and r.tensions_n.max() <= 3.6e6 + 1e-6
    r = a.allocate(-5e6)
    assert r.saturated and r.force_allocated_n == pytest.approx(3 * 1e5 - 3.6e6)


def test_allocation_rate_limit_holds_every_step():
    a = allocator(max_rate_n_s=2e6)
    a.allocate(0.0, 0.05)
    last = a.allocate(0.0, 0.05).tensions_n
    for d in (6e6, 6e6, -6e6, 0.0, 3e6):
        t = a.allocate(d, 0.05).tensions_n
        assert np.max(np.abs(t - last)) <= 2e6 * 0.05 + 1e-6
        last = t
