"""Clamping-system studies (thesis 4.3-4.4): the damper characteristic and the free-decay fit.

Free-decay protocol (ours; the thesis does not state one): the cargo (158,000 t) sits between the
two device groups at the installed equilibrium with the control valves at the diameter under test;
it is displaced by `x0_m` - less than the fender pre-compression, so both sides stay in contact -
by a slowly ramped static force (ramp `hold_s`, then held until the pressures settle), and
released at once. The peaks of the free motion give the decrement; following the thesis (4-11 ..
4-14): the relative decrease of successive peak amplitudes, plotted against their mean, is fitted
with a line y = a + b x; c1 = 2 a m / T, c2 = 3/8 b m, and k_eq = m (2 pi / T)^2 with T the mean
period of the free motion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_nodes.models.clamping import ClampingPlant
from sim_nodes.models.damper import DamperParameters
from sim_nodes.models.excitation import HarmonicExcitation
from sim_nodes.models.lines import standard_lines
from sim_nodes.models.plant import BodyParameters

THESIS_TABLE_4_1 = {  # D [m]: (c1 [kNs/m], c2 [kNs/m as printed], k_eq [kN/m])
    0.05: (0.89e3, 44.3e3, 14.28e3),
    0.04: (1.42e3, 99.7e3, 18.83e3),
    0.03: (2.09e3, 314.2e3, 36.63e3),
    0.02: (5.14e3, 1429.3e3, 128.29e3),
    0.01: (18.54e3, 5296.1e3, 917.15e3),
}


@dataclass(frozen=True)
class FreeDecayResult:
    diameter_m: float
    t_s: np.ndarray
    x_m: np.ndarray
    peaks_m: np.ndarray
    period_s: float
    c1_n_s_m: float
    c2_n_s2_m2: float
    k_eq_n_m: float


def free_decay(
    diameter_m: float,
    *,
    devices_per_side: int = 5,
    mass_kg: float = 158e6,
    x0_m: float = 0.05,
    line_stiffness_n_m: float = 1.15e6,
    hold_s: float = 60.0,
    record_s: float = 300.0,
    dt_s: float = 0.05,
    damper: DamperParameters | None = None,
) -> FreeDecayResult:
    body = BodyParameters(mass_kg, 0.0, 0.0)  # no hydrodynamic damping: the devices' own
    plant = ClampingPlant(
        body,
        HarmonicExcitation((0.0,), (1.0,)),
        standard_lines(line_stiffness_n_m, 1e6),
        devices_per_side,
        damper or DamperParameters(),
    )
    # Displace: a force that moves the cargo to x0 slowly (position-controlled by a stiff spring
    # on the cargo, ramped), then release. The spring is applied through the excitation hook.
    k_hold = 5e9

    def target(t: float) -> float:
        return x0_m * min(1.0, t / (0.5 * hold_s))

    plant.excitation = _Spring(plant, k_hold, target)  # type: ignore[assignment]
    d = [diameter_m, diameter_m]
    while plant.t < hold_s - 1e-9:
        plant.step(dt_s, d)
    plant.excitation = HarmonicExcitation((0.0,), (1.0,))
    t0 = plant.t
    ts, xs = [], []
    while plant.t < t0 + record_s - 1e-9:
        plant.step(dt_s, d)
        ts.append(plant.t - t0)
        xs.append(plant.position_m)
    t, x = np.array(ts), np.array(xs)
    return _fit(diameter_m, t, x, mass_kg)


class _Spring:
    """Stand-in excitation that pulls the cargo to a target position (for the hold phase only)."""

    def __init__(self, plant: ClampingPlant, k: float, target) -> None:
        self.plant, self.k, self.target = plant, k, target

    def force_n(self, t: float) -> float:
        # uses the plant's state at the start of the step: a stiff but explicit hold, enough for a slow ramp
        return (
            self.k * (self.target(t) - self.plant.position_m)
            - 2.0 * np.sqrt(self.k * self.plant.body.total_mass_kg) * self.plant.velocity_m_s
        )


def _fit(diameter_m: float, t: np.ndarray, x: np.ndarray, m: float) -> FreeDecayResult:
    """Extremes of the free motion -> half peak-to-peak amplitudes h_i = |x_e,i - x_e,i+1| / 2
    (free of where the cargo finally rests), successive ones half a cycle apart; the decrease per
    full cycle 2 (h_i - h_i+1) over their mean, against the mean, fitted with y = a + b x."""
    ext = [i for i in range(1, len(x) - 1) if (x[i] - x[i - 1]) * (x[i + 1] - x[i]) < 0]
    h = np.abs(np.diff(x[ext])) / 2.0 if len(ext) > 1 else np.array([])
    keep = h > 1e-5
    h, te = h[keep], t[ext][1:][keep]
    nan = float("nan")
    if len(h) < 4:
        return FreeDecayResult(diameter_m, t, x, h, nan, nan, nan, nan)
    period = 2.0 * float(np.mean(np.diff(te)))
    mean = 0.5 * (h[:-1] + h[1:])
    y = 2.0 * (h[:-1] - h[1:]) / mean  # per full cycle (two half cycles)
    b, a = np.polyfit(mean, y, 1)
    c1 = 2.0 * a * m / period  # (4-12)
    c2 = 3.0 / 8.0 * b * m  # (4-13)
    k_eq = m * (2.0 * np.pi / period) ** 2  # (4-14)
    return FreeDecayResult(diameter_m, t, x, h, period, float(c1), float(c2), float(k_eq))


def characteristic_table(diameters_m: list[float], amplitude_m: float = 0.15, omega_rad_s: float = 0.63) -> list[dict]:
    """Forced sinusoid on one device (thesis Figures 4-6 .. 4-9): peak compression and extension force,
    the force at zero velocity (the accumulator's offset), peak chamber pressures, per valve diameter."""
    from sim_nodes.models.damper import DampingDevice, forced_motion

    dev = DampingDevice()
    rows = []
    for d in diameters_m:
        r = forced_motion(dev, amplitude_m=amplitude_m, omega_rad_s=omega_rad_s, control_diameter_m=d)
        last = r.t_s > r.t_s[-1] / 3
        turning = last & (np.abs(r.u_dot_m_s) < 0.02 * amplitude_m * omega_rad_s)
        rows.append(
            {
                "diameter_m": d,
                "result": r,
                "peak_compression_kn": float(r.hydraulic_force_n[last & (r.u_dot_m_s > 0)].max() / 1e3),
                "peak_extension_kn": float(r.hydraulic_force_n[last & (r.u_dot_m_s < 0)].min() / 1e3),
                "force_at_zero_velocity_kn": float(np.mean(r.hydraulic_force_n[turning]) / 1e3)
                if turning.any()
                else float("nan"),
                "p1_max_bar": float(r.p1_pa[last].max() / 1e5),
                "p2_range_bar": (float(r.p2_pa[last].min() / 1e5), float(r.p2_pa[last].max() / 1e5)),
            }
        )
    return rows


def frequency_response(
    diameter_m: float,
    omega_rad_s: float,
    *,
    force_n: float = 1e6,
    devices_per_side: int = 5,
    mass_kg: float = 158e6,
    ramp_s: float = 60.0,
    run_s: float = 300.0,
    fit_s: float = 100.0,
    dt_s: float = 0.05,
) -> float:
    """Steady amplitude at the excitation frequency with the control valve held at `diameter_m`
    (thesis 4.4, Figure 4-15: the numerical method, one long run per frequency). At low frequencies
    the run and the fit window are stretched to at least 6 and 3 excitation periods."""
    from hmr.summary import harmonic_amplitude

    period = 2 * np.pi / omega_rad_s
    run_s = max(run_s, ramp_s + 6 * period)
    fit_s = max(fit_s, 3 * period)
    from sim_nodes.models.excitation import regular

    plant = ClampingPlant(
        BodyParameters(mass_kg, 0.0, 131.4e3),
        regular(force_n, omega_rad_s, ramp_s),
        standard_lines(1.15e6, 1e6),
        devices_per_side,
    )
    ts, xs = [], []
    while plant.t < run_s - 1e-9:
        plant.step(dt_s, [diameter_m, diameter_m])
        if plant.t >= run_s - fit_s:
            ts.append(plant.t)
            xs.append(plant.position_m)
    return harmonic_amplitude(np.array(ts), np.array(xs), omega_rad_s)
