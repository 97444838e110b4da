"""Kalman-filtered relative-motion estimator (Lee 2012, thesis A.5): noisy relative position in,
position, velocity, acceleration (and, model-based, the wave force) with covariance out.

Two process models, one axis each, both discretised from continuous time exactly (the estimate's
noise does not depend on how often the filter is stepped between samples):

- `constant_acceleration`: [x, v, a] driven by white jerk of spectral density q [m^2/s^5];
  Q = filterpy's Q_continuous_white_noise (the exact discretisation of that model). The earlier
  `Q_discrete_white_noise(var = q / dt)` scaled the effective jerk density with 1 / dt^2, so at
  100 Hz the filter nearly differentiated the samples.
- `wave_force`: the cargo's own equation of motion with the forces that are measured as inputs,
  M x'' = F_lines + F_wave + F_bias - c x', where F_lines = sum of direction x tension over every
  measured line (load cells), F_wave a narrow-band oscillator at the dominant wave frequency
  (f'' = -w0^2 f - 2 zeta w0 f' + white noise) and F_bias a random walk (slow drift, current,
  wind). State [x, v, F_wave, F_wave', F_bias]; F and Q from the matrix exponential (Van Loan), the
  line forces held over the step (zero-order hold). It gives the estimated wave force and its
  prediction a short horizon ahead (the oscillator propagated alone), which a feedforward uses.

Every position sample passes an innovation gate: its normalised innovation squared (NIS,
y^2 / S, chi-square with 1 degree of freedom for a consistent filter) above `gate_nis` is rejected
as an outlier (predict only); after `gate_max_consecutive` rejections in a row the next sample is
taken, so a real jump is not ignored for ever. A missing sample (dropout, or a step between samples
of a slower sensor) is predicted through."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter
from scipy.linalg import expm

MODELS = ("constant_acceleration", "wave_force")
STATE_NAMES = {
    "constant_acceleration": ("x_m", "v_m_s", "a_m_s2"),
    "wave_force": ("x_m", "v_m_s", "wave_force_n", "wave_force_rate_n_s", "bias_force_n"),
}


@dataclass(frozen=True)
class AxisEstimate:
    """One axis: SI values; covariance over the model's state (STATE_NAMES)."""

    x_m: float
    v_m_s: float
    a_m_s2: float
    wave_force_n: float
    wave_force_predicted_n: float
    bias_force_n: float
    covariance: np.ndarray
    measurement_used: bool
    measurement_rejected: bool
    innovation_m: float
    nis: float  # NaN when no sample this step
    rejected_count: int


def van_loan(a: np.ndarray, g_qc_gt: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = A x + w, E[w w^T] = Qc delta: (Phi, Qd) from one matrix exponential."""
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = g_qc_gt
    m[n:, n:] = a.T
    e = expm(m * dt)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, 0.5 * (qd + qd.T)


class AxisFilter:
    """The gated Kalman filter of one axis (filterpy inside: Joseph-form covariance update)."""

    def __init__(
        self,
        *,
        model: str,
        dt_s: float,
        measurement_sigma_m: float,
        jerk_psd_m2_s5: float = 1e-3,
        mass_kg: float = 0.0,
        damping_n_s_m: float = 0.0,
        wave_frequency_rad_s: float = 0.63,
        wave_damping_ratio: float = 0.1,
        wave_force_sigma_n: float = 5e6,
        bias_force_psd_n2_s: float = 1e8,
        force_noise_n: float = 0.0,
        prediction_horizon_s: float = 0.5,
        gate_nis: float = 25.0,
        gate_max_consecutive: int = 5,
        initial_sigma_m: float = 1.0,
    ) -> None:
        checks = {"dt_s": dt_s, "measurement_sigma_m": measurement_sigma_m, "gate_nis": gate_nis}
        if model == "constant_acceleration":
            checks["jerk_psd_m2_s5"] = jerk_psd_m2_s5
        elif model == "wave_force":
            checks.update(
                mass_kg=mass_kg,
                wave_frequency_rad_s=wave_frequency_rad_s,
                wave_damping_ratio=wave_damping_ratio,
                wave_force_sigma_n=wave_force_sigma_n,
                bias_force_psd_n2_s=bias_force_psd_n2_s,
            )
        else:
            raise ValueError(f"model {model!r}: must be one of {', '.join(MODELS)}")
        for name, value in checks.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        if damping_n_s_m < 0.0 or force_noise_n < 0.0 or prediction_horizon_s < 0.0 or gate_max_consecutive < 1:
            raise ValueError(
                "damping_n_s_m, force_noise_n and prediction_horizon_s must be >= 0, gate_max_consecutive >= 1"
            )
        self.model, self.dt_s = model, dt_s
        self.gate_nis, self.gate_max_consecutive = gate_nis, gate_max_consecutive
        if model == "constant_acceleration":
            n = 3
            f = np.array([[1.0, dt_s, 0.5 * dt_s**2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
            q = Q_continuous_white_noise(dim=3, dt=dt_s, spectral_density=jerk_psd_m2_s5)
            b = np.zeros((n, 1))
            p0 = [initial_sigma_m**2, 0.5**2, 0.5**2]
            self._pred_phi = np.eye(n)
        else:
            n = 5
            w0, z = wave_frequency_rad_s, wave_damping_ratio
            a = np.zeros((n, n))
            a[0, 1] = 1.0
            a[1, 1] = -damping_n_s_m / mass_kg
            a[1, 2] = a[1, 4] = 1.0 / mass_kg
            a[2, 3] = 1.0
            a[3, 2], a[3, 3] = -(w0**2), -2.0 * z * w0
            qc = np.zeros((n, n))
            # stationary variance of the oscillator: q / (4 zeta w0^3) = wave_force_sigma^2
            qc[3, 3] = wave_force_sigma_n**2 * 4.0 * z * w0**3
            qc[4, 4] = bias_force_psd_n2_s
            # noise of the measured line forces (held over a step) acts as a white force of psd sigma^2 dt
            qc[1, 1] = (force_noise_n / mass_kg) ** 2 * dt_s
            f, q = van_loan(a, qc, dt_s)
            # input matrix of the zero-order-held line force: int_0^dt expm(A s) ds e_v / M
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n] = a
            aug[1, n] = 1.0 / mass_kg
            b = expm(aug * dt_s)[:n, n:]
            p0 = [
                initial_sigma_m**2,
                0.5**2,
                (2.0 * wave_force_sigma_n) ** 2,
                (2.0 * wave_force_sigma_n * w0) ** 2,
                (1e6) ** 2,
            ]
            self._pred_phi = expm(a[2:4, 2:4] * prediction_horizon_s)
            self._mass, self._damping = mass_kg, damping_n_s_m
        kf = KalmanFilter(dim_x=n, dim_z=1, dim_u=1)
        kf.F, kf.Q, kf.B = f, q, b
        kf.H = np.zeros((1, n))
        kf.H[0, 0] = 1.0
        kf.R = np.array([[measurement_sigma_m**2]])
        kf.x = np.zeros((n, 1))
        kf.P = np.diag(p0)
        self.kf = kf
        self.rejected_count = 0
        self._consecutive = 0
        self._last_force_n = 0.0

    def step(self, z_m: float | None, line_force_n: float = 0.0) -> AxisEstimate:
        """One exchange step: predict over dt with the line force held (wave_force model), then take
        the sample z_m if there is one and it passes the gate."""
        kf = self.kf
        kf.predict(u=np.array([[line_force_n]]))
        self._last_force_n = line_force_n
        used = rejected = False
        innovation = nis = math.nan
        if z_m is not None:
            y = z_m - float(kf.x[0, 0])
            s = float(kf.P[0, 0] + kf.R[0, 0])
            nis, innovation = y * y / s, y
            if nis > self.gate_nis and self._consecutive < self.gate_max_consecutive:
                rejected = True
                self.rejected_count += 1
                self._consecutive += 1
            else:
                if nis > self.gate_nis:  # taken after gate_max_consecutive rejections: a real jump; reopen the
                    kf.P[0, 0] += y * y  # position variance so the filter moves to it now, not sample by sample
                kf.update(np.array([[z_m]]))
                used = True
                self._consecutive = 0
        return self.estimate(used, rejected, innovation, nis)

    def estimate(
        self, used: bool = False, rejected: bool = False, innovation: float = math.nan, nis: float = math.nan
    ) -> AxisEstimate:
        x = self.kf.x[:, 0]
        if self.model == "constant_acceleration":
            a, fw, fwp, fb = float(x[2]), 0.0, 0.0, 0.0
        else:
            fw, fb = float(x[2]), float(x[4])
            a = (self._last_force_n + fw + fb - self._damping * float(x[1])) / self._mass
            fwp = float((self._pred_phi @ x[2:4])[0])
        return AxisEstimate(
            float(x[0]),
            float(x[1]),
            a,
            fw,
            fwp,
            fb,
            self.kf.P.copy(),
            used,
            rejected,
            innovation,
            nis,
            self.rejected_count,
        )


@dataclass(frozen=True)
class Estimate:
    """Both horizontal axes (the node's output); `axis` is the controlled one."""

    x_m: float
    y_m: float
    vx_m_s: float
    vy_m_s: float
    ax_m_s2: float
    ay_m_s2: float
    axis: AxisEstimate  # the controlled axis in full (wave force, NIS, covariance)
    other: AxisEstimate


class RelativeMotionEstimator:
    """A filter per horizontal axis: the controlled axis (`axis`) with the chosen model, the other
    one constant-acceleration (nothing acts on it but the standard lines). One call to step() per
    exchange step; step(None) only predicts."""

    def __init__(
        self,
        *,
        dt_s: float,
        measurement_sigma_m: float,
        jerk_psd_m2_s5: float,
        model: str = "constant_acceleration",
        axis: str = "surge",
        **wave: float,
    ) -> None:
        if axis not in ("surge", "sway"):
            raise ValueError(f"axis {axis!r}: must be surge or sway")
        self.sway = axis == "sway"
        common = {"dt_s": dt_s, "measurement_sigma_m": measurement_sigma_m, "jerk_psd_m2_s5": jerk_psd_m2_s5}
        gate = {k: wave[k] for k in ("gate_nis", "gate_max_consecutive") if k in wave}
        self.controlled = AxisFilter(model=model, **common, **wave)  # type: ignore[arg-type]
        self.other_axis = AxisFilter(model="constant_acceleration", **common, **gate)  # type: ignore[arg-type]

    @property
    def model(self) -> str:
        return self.controlled.model

    def step(self, z_m: tuple[float, float] | None, line_force_n: float = 0.0) -> Estimate:
        zc = zo = None
        if z_m is not None:
            zc, zo = (z_m[1], z_m[0]) if self.sway else (z_m[0], z_m[1])
        c = self.controlled.step(zc, line_force_n)
        o = self.other_axis.step(zo)
        (ex, ey) = (o, c) if self.sway else (c, o)
        return Estimate(ex.x_m, ey.x_m, ex.v_m_s, ey.v_m_s, ex.a_m_s2, ey.a_m_s2, c, o)
