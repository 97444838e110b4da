"""Estimator, PID + tension allocation, force controller and valve driver."""

import math

import numpy as np
import pytest

from control_nodes.core.actuator_controller import ProportionalForceController
from control_nodes.core.allocator import ActuatorSlot, PidController, TensionAllocator
from control_nodes.core.estimator import RelativeMotionEstimator
from control_nodes.core.valve import ValveDriver


def test_estimator_tracks_wave_motion_with_small_velocity_error():
    rng = np.random.default_rng(0)
    dt, w, amp = 0.02, 0.63, 0.2
    est = RelativeMotionEstimator(dt_s=dt, measurement_sigma_m=0.002, jerk_psd_m2_s5=1e-3)  # the scenario default
    t = np.arange(0, 200, dt)
    xe, ve = [], []
    for k, tk in enumerate(t):
        z = (amp * np.sin(w * tk) + rng.normal(0, 0.002), 0.0) if k % 5 == 0 else None
        e = est.step(z)
        xe.append(e.x_m)
        ve.append(e.vx_m_s)
    m = t > 50
    x_err = np.sqrt(np.mean((np.array(xe) - amp * np.sin(w * t))[m] ** 2))
    v_err = np.sqrt(np.mean((np.array(ve) - amp * w * np.cos(w * t))[m] ** 2))
    assert x_err < 0.003  # 2 % of the 0.15 m limit, with a 2 mm sensor at 10 Hz
    assert v_err < 0.1 * amp * w  # velocity within 10 % of its amplitude


def test_estimator_covariance_grows_without_measurements():
    est = RelativeMotionEstimator(dt_s=0.02, measurement_sigma_m=0.01, jerk_psd_m2_s5=1e-3)
    for _ in range(200):
        e = est.step((0.0, 0.0))
    p0 = e.axis.covariance[0, 0]
    for _ in range(50):
        e = est.step(None)
    assert e.axis.covariance[0, 0] > p0


@pytest.mark.parametrize("bad", [{"dt_s": 0.0}, {"measurement_sigma_m": -1.0}, {"jerk_psd_m2_s5": 0.0}])
def test_estimator_rejects_bad_parameters(bad):
    args = {"dt_s": 0.02, "measurement_sigma_m": 0.01, "jerk_psd_m2_s5": 1e-3, **bad}
    with pytest.raises(ValueError, match=next(iter(bad))):
        RelativeMotionEstimator(**args)


def slots():
    return [
        ActuatorSlot("front_1", 1, 4e6),
        ActuatorSlot("front_2", 1, 4e6),
        ActuatorSlot("aft_1", -1, 4e6),
        ActuatorSlot("aft_2", -1, 4e6),
    ]


def test_allocation_produces_the_demand_on_top_of_min_tension():
    a = TensionAllocator(slots(), 1e5)
    r = a.allocate(3e6)
    assert list(r.tensions_n) == pytest.approx([1.6e6, 1.6e6, 1e5, 1e5])
    assert r.force_allocated_n == pytest.approx(3e6) and not r.saturated
    r = a.allocate(-2e6)
    assert list(r.tensions_n) == pytest.approx([1e5, 1e5, 1.1e6, 1.1e6])
    r = a.allocate(0.0)
    assert list(r.tensions_n) == pytest.approx([1e5] * 4) and r.force_allocated_n == pytest.approx(0.0)


def test_allocation_saturates_and_says_so():
    r = TensionAllocator(slots(), 1e5).allocate(20e6)
    assert r.saturated
    assert max(r.tensions_n) == pytest.approx(4e6)
    assert r.force_allocated_n == pytest.approx(2 * 4e6 - 2 * 1e5)


def test_allocator_needs_both_directions():
    with pytest.raises(ValueError, match="both ways"):
        TensionAllocator([ActuatorSlot("front_1", 1, 4e6)], 1e5)


def test_pid_signs_and_anti_windup():
    pid = PidController(kp_n_m=1e6, ki_n_m_s=1e5, kd_n_s_m=1e7, integral_limit_n=5e5)
    assert pid.force_n(0.1, 0.0, 0.02, False) < 0  # pulls back toward the set point
    assert pid.force_n(0.0, -0.1, 0.02, False) > 0  # opposes the velocity
    for _ in range(100000):
        f = pid.force_n(1.0, 0.0, 0.02, False)
    assert f == pytest.approx(-(1e6 + 5e5))  # integral clamped at its limit
    pid2 = PidController(0.0, 1e5, 0.0, 1e9)
    for _ in range(100):
        pid2.force_n(1.0, 0.0, 0.02, True)  # saturated: integral frozen
    assert pid2.force_n(0.0, 0.0, 0.02, True) == 0.0


def test_force_controller_saturates():
    c = ProportionalForceController(1e-5)
    assert c.command(10e3, 5e3) == pytest.approx(0.05)
    assert c.command(1e6, 0.0) == 1.0 and c.command(0.0, 1e6) == -1.0


def test_valve_first_order_lag_and_exact_mean():
    v = ValveDriver(time_constant_s=0.5)
    v.set_command(1.0)
    dt = 0.02
    means, t = [], 0.0
    for _ in range(50):
        means.append(v.advance(dt))
        t += dt
    assert v.opening == pytest.approx(1 - math.exp(-1.0 / 0.5), rel=1e-9)
    # the means integrate the spool exactly: int_0^T (1 - e^{-t/tau}) dt
    assert sum(means) * dt == pytest.approx(1.0 - 0.5 * (1 - math.exp(-2.0)), rel=1e-9)


def test_valve_rate_limit_saturation_and_fail_safe():
    v = ValveDriver(time_constant_s=0.0, max_opening=1.0, rate_limit_per_s=2.0)
    v.set_command(5.0)
    assert v.command == 1.0
    v.advance(0.1)
    assert v.opening == pytest.approx(0.2)
    v.trip()
    for _ in range(100):
        v.advance(0.1)
    assert v.fail_safe and v.opening == 0.0 and v.command == 0.0
