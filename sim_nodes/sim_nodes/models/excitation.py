"""External (wave) force on the cargo along one axis: regular, bichromatic and JONSWAP, with ramp-up."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


def smooth_ramp(t: float | np.ndarray, ramp_s: float) -> float | np.ndarray:
    """Half-cosine ramp from 0 at t = 0 to 1 at t = ramp_s (continuous slope, so it excites
    the lightly damped natural mode far less than a linear or step start)."""
    if ramp_s <= 0.0:
        return np.ones_like(t) if isinstance(t, np.ndarray) else 1.0
    if (
        not isinstance(t, np.ndarray) and t >= ramp_s
    ):  # after the ramp: exactly 1 (0.5 - 0.5 cos(pi)), without numpy's scalar cost
        return 1.0
    s = np.clip(np.asarray(t, dtype=float) / ramp_s, 0.0, 1.0)
    r = 0.5 - 0.5 * np.cos(np.pi * s)
    return r if isinstance(t, np.ndarray) else float(r)


@dataclass(frozen=True)
class HarmonicExcitation:
    """Sum of sines F(t) = ramp(t) * sum_i A_i sin(w_i t + phi_i). Regular = one component."""

    amplitudes_n: tuple[float, ...]
    frequencies_rad_s: tuple[float, ...]
    phases_rad: tuple[float, ...] = ()
    ramp_s: float = 0.0
    _a: np.ndarray = field(init=False, repr=False, compare=False)
    _w: np.ndarray = field(init=False, repr=False, compare=False)
    _p: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        phases = self.phases_rad or (0.0,) * len(self.amplitudes_n)
        if not (len(self.amplitudes_n) == len(self.frequencies_rad_s) == len(phases)):
            raise ValueError("amplitudes, frequencies and phases must have the same length")
        object.__setattr__(self, "_a", np.asarray(self.amplitudes_n, dtype=float))
        object.__setattr__(self, "_w", np.asarray(self.frequencies_rad_s, dtype=float))
        object.__setattr__(self, "_p", np.asarray(phases, dtype=float))

    def force_n(self, t: float) -> float:
        return float(smooth_ramp(t, self.ramp_s) * np.dot(self._a, np.sin(self._w * t + self._p)))

    def force_array_n(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s = np.sin(np.outer(t, self._w) + self._p) @ self._a
        return smooth_ramp(t, self.ramp_s) * s


def regular(amplitude_n: float, frequency_rad_s: float, ramp_s: float) -> HarmonicExcitation:
    """F0 sin(w t) (B-13) with a ramp-up (section 4.5)."""
    return HarmonicExcitation((amplitude_n,), (frequency_rad_s,), (0.0,), ramp_s)


def bichromatic(amplitudes_n: Sequence[float], frequencies_rad_s: Sequence[float], ramp_s: float) -> HarmonicExcitation:
    """Sum of regular components, all starting in phase (section 4.5, 'Irregular')."""
    return HarmonicExcitation(tuple(amplitudes_n), tuple(frequencies_rad_s), (0.0,) * len(amplitudes_n), ramp_s)


def jonswap_spectrum(w: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """JONSWAP wave elevation spectrum S(w) [m^2 s/rad] (DNV-RP-C205 3.5.5), normalised so that
    4 sqrt(m0) = Hs exactly on the given frequency grid's support."""
    wp = 2.0 * np.pi / tp_s
    sigma = np.where(w <= wp, 0.07, 0.09)
    a_gamma = 1.0 - 0.287 * np.log(gamma)
    pm = (5.0 / 16.0) * hs_m**2 * wp**4 * w ** (-5.0) * np.exp(-1.25 * (w / wp) ** (-4.0))
    return a_gamma * pm * gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)


def jonswap(
    hs_m: float,
    tp_s: float,
    gamma: float,
    force_per_wave_amplitude_n_per_m: float,
    ramp_s: float,
    seed: int,
    n_components: int = 200,
    w_min: float = 0.2,
    w_max: float = 2.0,
) -> HarmonicExcitation:
    """Irregular force from a JONSWAP sea: random-phase wave components of amplitude
    a_i = sqrt(2 S(w_i) dw), each giving force = force_per_wave_amplitude * a_i.

    The thesis gives no force transfer function for the irregular sea. We take a constant
    (frequency-independent) force per metre of wave amplitude, the hull's transfer calibrated once
    at the design sea state (jonswap_force_per_wave_amplitude: the standard system's most probable
    3-hour maximum equals the design response). Frequencies are jittered within their bins
    (seeded) so the record does not repeat within the run."""
    rng = np.random.default_rng(seed)
    edges = np.linspace(w_min, w_max, n_components + 1)
    dw = edges[1] - edges[0]
    w = edges[:-1] + dw * rng.uniform(0.0, 1.0, n_components)
    s = jonswap_spectrum(w, hs_m, tp_s, gamma)
    # Renormalise so the discrete spectrum has exactly the requested Hs.
    m0 = float(np.sum(s) * dw)
    s *= (hs_m / 4.0) ** 2 / m0
    wave_amp = np.sqrt(2.0 * s * dw)
    phases = rng.uniform(0.0, 2.0 * np.pi, n_components)
    return HarmonicExcitation(tuple(force_per_wave_amplitude_n_per_m * wave_amp), tuple(w), tuple(phases), ramp_s)


DESIGN_DURATION_S = 3.0 * 3600.0  # the offshore convention for a design sea state's maximum
DESIGN_SEA = (2.0, 10.0, 3.3)  # Hs [m], Tp [s], gamma: the thesis's design sea state (2.1, 2.4)


def jonswap_force_per_wave_amplitude(
    design_force_n: float,
    hs_m: float,
    tp_s: float,
    gamma: float,
    mass_kg: float,
    damping_n_s_m: float,
    stiffness_n_m: float,
    *,
    duration_s: float = DESIGN_DURATION_S,
    w_min: float = 0.3,
    w_max: float = 2.0,
) -> float:
    """The force per metre of wave amplitude [N/m] (frequency-independent) for which the irregular
    sea gives the response the design force was taken from (thesis 2.4, B.3): the design force F0
    was back-calculated with (B-3) from the maximum relative motion AQWA found in the JONSWAP sea,
    X_d = F0 / |k - m w_p^2 + i c w_p|. So the transfer is scaled until the most probable maximum of
    the standard system's linear response over `duration_s` (3 h), sigma_x sqrt(2 ln N) with
    N = duration / Tz (Rayleigh peaks), equals X_d. (Scaling the significant force amplitude to F0
    instead would make the irregular case ~1.9x harsher than the thesis's basis.) The band
    [w_min, w_max] holds the spectrum's energy; the simulated sea (jonswap) starts at 0.2 rad/s,
    just below the lines' surge resonance (0.216 rad/s), where the design spectrum is ~e^-89 of
    its peak: what the calibration leaves out is nil. The transfer is the hull's: calibrate it
    once, at the design sea state (DESIGN_SEA), and other sea states then give their own forces
    through it."""
    w = np.linspace(w_min, w_max, 4000)
    z = np.abs(stiffness_n_m - mass_kg * w**2 + 1j * damping_n_s_m * w)
    s_x = jonswap_spectrum(w, hs_m, tp_s, gamma) / z**2  # response per (N/m of transfer)^2
    m0, m2 = np.trapezoid(s_x, w), np.trapezoid(s_x * w**2, w)
    tz = 2.0 * np.pi * np.sqrt(m0 / m2)
    n_peaks = max(duration_s / tz, 2.0)
    wp = 2.0 * np.pi / tp_s
    x_design = design_force_n / abs(stiffness_n_m - mass_kg * wp**2 + 1j * damping_n_s_m * wp)
    return float(x_design / (np.sqrt(m0) * np.sqrt(2.0 * np.log(n_peaks))))
