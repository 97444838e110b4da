"""The 1-DOF HTV-cargo plant (thesis section 2.3, B.2, B.3): m x'' + c x' + F_lines(x) = F_ext(t) + F_act.

State vector (SI): y = [x_m, v_m_s, T_1 .. T_n] - relative position and velocity of the cargo
along the axis (HTV a fixed reference), then the tension of each actuator [N]. Inputs held over
one exchange step (zero-order hold): the valve opening of each actuator."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .excitation import HarmonicExcitation
from .ideal_actuator import IdealTensionActuator
from .lines import TensionOnlyLine


@dataclass(frozen=True)
class BodyParameters:
    mass_kg: float
    added_mass_kg: float
    damping_n_s_m: float

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg + self.added_mass_kg


def steady_amplitude_m(
    force_n: float, omega_rad_s: float, total_mass_kg: float, damping_n_s_m: float, stiffness_n_per_m: float
) -> float:
    """Closed-form steady-state amplitude of the linear 1-DOF system (B-3)."""
    return force_n / float(np.hypot(stiffness_n_per_m - total_mass_kg * omega_rad_s**2, damping_n_s_m * omega_rad_s))


class CargoState:
    """The cargo's relative position and velocity along the axis: y[0] and y[1] of every plant."""

    y: np.ndarray

    @property
    def position_m(self) -> float:
        return float(self.y[0])

    @property
    def velocity_m_s(self) -> float:
        return float(self.y[1])


@dataclass
class Plant1Dof(CargoState):
    body: BodyParameters
    excitation: HarmonicExcitation
    lines: Sequence[TensionOnlyLine]
    actuators: Sequence[IdealTensionActuator] = ()
    method: str = "RK45"
    rtol: float = 1e-8
    atol: float = 1e-10
    t: float = 0.0
    y: np.ndarray = field(default_factory=lambda: np.zeros(2))
    broken: set[int] = field(default_factory=set)  # actuators whose lines have parted (faults.line_break)

    def __post_init__(self) -> None:
        y = np.zeros(2 + len(self.actuators))
        y[: min(2, len(self.y))] = np.asarray(self.y, dtype=float)[:2]
        for i, act in enumerate(self.actuators):
            y[2 + i] = act.initial_tension_n
        self.y = y
        self._openings = np.zeros(len(self.actuators))

    # --- physics -------------------------------------------------------------------------
    def line_force_n(self, x_m: float) -> float:
        return sum(line.force_n(x_m) for line in self.lines)

    def rhs(self, t: float, y: np.ndarray, openings: np.ndarray) -> np.ndarray:
        x, v = y[0], y[1]
        dy = np.empty_like(y)
        f_act = 0.0
        for i, act in enumerate(self.actuators):
            tension = y[2 + i]
            f_act += act.direction * tension
            dy[2 + i] = 0.0 if i in self.broken else act.tension_rate_n_s(tension, openings[i])
        force = self.excitation.force_n(t) - self.body.damping_n_s_m * v + self.line_force_n(x) + f_act
        dy[0] = v
        dy[1] = force / self.body.total_mass_kg  # (B-12)
        return dy

    def break_line(self, i: int) -> None:
        """Actuator i's lines part: no tension from now on, whatever its valve does."""
        self.broken.add(i)
        self.y[2 + i] = 0.0

    # --- stepping ------------------------------------------------------------------------
    def step(self, dt_s: float, openings: Sequence[float] | None = None) -> None:
        """Advance by dt_s holding the valve openings constant."""
        op = (
            np.zeros(len(self.actuators)) if openings is None else np.clip(np.asarray(openings, dtype=float), -1.0, 1.0)
        )
        if op.shape != (len(self.actuators),):
            raise ValueError(f"expected {len(self.actuators)} valve openings, got {op.shape}")
        self._openings = op
        sol = solve_ivp(
            self.rhs,
            (self.t, self.t + dt_s),
            self.y,
            method=self.method,
            args=(op,),
            rtol=self.rtol,
            atol=self.atol,
            max_step=max(dt_s, 1e-6),
        )
        if not sol.success:
            raise RuntimeError(f"plant integration failed at t={self.t:.3f} s: {sol.message}")
        self.t = float(sol.t[-1])
        self.y = sol.y[:, -1].copy()
        # Tensions exactly within their bounds (the integrator may overshoot a bound by round-off).
        for i, act in enumerate(self.actuators):
            self.y[2 + i] = min(max(self.y[2 + i], 0.0), act.max_tension_n)

    def simulate(self, t_end_s: float, dt_out_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Batch run with the current (held) openings, one integrator call: for studies and tests."""
        t_eval = np.arange(self.t, t_end_s + 0.5 * dt_out_s, dt_out_s)
        sol = solve_ivp(
            self.rhs,
            (self.t, t_eval[-1]),
            self.y,
            method=self.method,
            args=(self._openings,),
            t_eval=t_eval,
            rtol=self.rtol,
            atol=self.atol,
            max_step=dt_out_s,
        )
        if not sol.success:
            raise RuntimeError(f"plant integration failed: {sol.message}")
        self.t = float(sol.t[-1])
        self.y = sol.y[:, -1].copy()
        return sol.t, sol.y

    # --- outputs -------------------------------------------------------------------------
    @property
    def actuator_tensions_n(self) -> np.ndarray:
        return self.y[2:].copy()

    @property
    def openings(self) -> np.ndarray:
        return self._openings.copy()

    def acceleration_m_s2(self) -> float:
        return float(self.rhs(self.t, self.y, self._openings)[1])

    def external_force_n(self) -> float:
        return self.excitation.force_n(self.t)
