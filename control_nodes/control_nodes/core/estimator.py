"""Kalman-filtered relative-motion estimator (Lee 2012, thesis A.5): noisy relative position in,
position, velocity and acceleration estimates with covariance out."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

# State layout: [x, vx, ax, y, vy, ay] (SI).
IX, IVX, IAX, IY, IVY, IAY = range(6)


@dataclass(frozen=True)
class Estimate:
    x_m: float
    y_m: float
    vx_m_s: float
    vy_m_s: float
    ax_m_s2: float
    ay_m_s2: float
    covariance: np.ndarray  # 6x6 over [x, vx, ax, y, vy, ay]


class RelativeMotionEstimator:
    """Constant-acceleration Kalman filter per horizontal axis, state [x, vx, ax, y, vy, ay].

    Process noise: white jerk of spectral density `jerk_psd_m2_s5` (filterpy's
    Q_discrete_white_noise(dim=3) with var = psd / dt, the discrete white-noise-jerk model).
    Why constant acceleration: wave-frequency motion is smooth (a 0.2 m oscillation at 0.63 rad/s
    has a jerk of only ~0.05 m/s^3), so this model follows it with a small q and gives a velocity
    estimate with far less noise and lag than a constant-velocity model on the same samples.
    One call to step() per exchange step: step(None) only predicts (a dropout, or a step between
    samples of a slower sensor)."""

    def __init__(self, *, dt_s: float, measurement_sigma_m: float, jerk_psd_m2_s5: float,
                 initial_sigma_m: float = 1.0, initial_sigma_m_s: float = 0.5, initial_sigma_m_s2: float = 0.5) -> None:
        for name, value in (("dt_s", dt_s), ("measurement_sigma_m", measurement_sigma_m), ("jerk_psd_m2_s5", jerk_psd_m2_s5)):
            if not value > 0.0:
                raise ValueError(f"{name} must be > 0, got {value}")
        kf = KalmanFilter(dim_x=6, dim_z=2)
        f1 = np.array([[1.0, dt_s, 0.5 * dt_s**2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
        z3 = np.zeros((3, 3))
        kf.F = np.block([[f1, z3], [z3, f1]])
        kf.H = np.zeros((2, 6))
        kf.H[0, IX] = kf.H[1, IY] = 1.0
        kf.Q = Q_discrete_white_noise(dim=3, dt=dt_s, var=jerk_psd_m2_s5 / dt_s, block_size=2)
        kf.R = np.eye(2) * measurement_sigma_m**2
        kf.x = np.zeros((6, 1))
        kf.P = np.diag([initial_sigma_m**2, initial_sigma_m_s**2, initial_sigma_m_s2**2] * 2)
        self._kf = kf

    def step(self, z_m: tuple[float, float] | None) -> Estimate:
        kf = self._kf
        kf.predict()
        if z_m is not None:
            kf.update(np.array([[z_m[0]], [z_m[1]]]))  # filterpy: Joseph-form covariance update
        x = kf.x[:, 0]
        return Estimate(float(x[IX]), float(x[IY]), float(x[IVX]), float(x[IVY]), float(x[IAX]), float(x[IAY]), kf.P.copy())
