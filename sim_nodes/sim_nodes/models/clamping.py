"""The cargo between two clamping structures (thesis 4.5): the 1-DOF body with its standard lines,
plus a group of N identical damping devices on each side that push on the hull (never pull).

State (SI): [x, v, then per side (+ side first): u, u_dot, P1, P2]. The N devices of a side see
the same motion and the same valve command, so they share one state and the cargo feels N times
one device's contact force - exact while they are identical (one clamp valve node drives a side).
The pad-hull contact is a stiff one-sided spring-dashpot: impacts are physics, not a special case.
Everything is integrated together by a stiff solver (the chamber pressures and the contact are the
stiff states, ~1e9 N/m)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .damper import DamperParameters, DampingDevice
from .excitation import HarmonicExcitation
from .lines import TensionOnlyLine
from .plant import BodyParameters, CargoState

SIDES = (+1, -1)  # + side device pushes the cargo toward -x, and the - side toward +x
N_DEV_STATE = 4


@dataclass(frozen=True)
class ContactParameters:
    """Pad on hull. Not given by the thesis: a steel hull plate behind a pad, chosen of the same
    order as the closed device's fluid stiffness; damping ~20 % of critical on the pad mass."""

    stiffness_n_m: float = 1.0e9
    damping_n_s_m: float = 9.0e5


@dataclass(frozen=True)
class SideState:
    u_m: float
    u_dot_m_s: float
    p1_pa: float
    p2_pa: float
    contact_force_n: float  # one device on the hull (>= 0)
    device_force_n: float  # hydraulic + fender + stops of one device (outward)
    relief_opening: float
    in_contact: bool


@dataclass
class ClampingPlant(CargoState):
    body: BodyParameters
    excitation: HarmonicExcitation
    lines: Sequence[TensionOnlyLine]
    devices_per_side: int
    damper: DamperParameters = field(default_factory=DamperParameters)
    contact: ContactParameters = field(default_factory=ContactParameters)
    method: str = "LSODA"
    rtol: float = 1e-6
    t: float = 0.0

    def __post_init__(self) -> None:
        if self.devices_per_side < 1:
            raise ValueError(f"devices_per_side must be >= 1, got {self.devices_per_side}")
        self.device = DampingDevice(self.damper)
        dev0 = self.device.initial_state()
        # Start in static equilibrium: each pad pressed into the hull by the device's outward force.
        f_out = self.device.outward_force_n(dev0[0], 0.0, dev0[2], dev0[3])
        u0 = -f_out / self.contact.stiffness_n_m
        self.y = np.array([0.0, 0.0] + [u0, 0.0, dev0[2], dev0[3]] * len(SIDES))
        self._diameters = np.zeros(len(SIDES))
        # absolute tolerances per state: position 1e-7 m, velocity 1e-7 m/s, pressure 1 Pa
        self._atol = np.array([1e-7, 1e-7] + [1e-8, 1e-7, 1.0, 1.0] * len(SIDES))

    # --- physics ----------------------------------------------------------------------------
    def contact_force_n(self, side: int, x: float, v: float, u: float, u_dot: float) -> float:
        """Force of one pad on the hull (>= 0): the cargo's penetration toward the device past the pad."""
        gap = side * x - u
        if gap <= 0.0:
            return 0.0
        return max(0.0, self.contact.stiffness_n_m * gap + self.contact.damping_n_s_m * (side * v - u_dot))

    def rhs(self, t: float, y: np.ndarray, diameters: np.ndarray) -> np.ndarray:
        x, v = y[0], y[1]
        dy = np.empty_like(y)
        force = self.excitation.force_n(t) - self.body.damping_n_s_m * v + sum(line.force_n(x) for line in self.lines)
        dev = self.device
        m_p = self.damper.piston_mass_kg
        for i, side in enumerate(SIDES):
            j = 2 + N_DEV_STATE * i
            u, ud, p1, p2 = y[j], y[j + 1], y[j + 2], y[j + 3]
            fc = self.contact_force_n(side, x, v, u, ud)
            force -= side * self.devices_per_side * fc
            dp1, dp2, _ = dev.pressure_rates(u, ud, p1, p2, diameters[i])
            dy[j] = ud
            dy[j + 1] = (fc - dev.outward_force_n(u, ud, p1, p2)) / m_p
            dy[j + 2] = dp1
            dy[j + 3] = dp2
        dy[0] = v
        dy[1] = force / self.body.total_mass_kg
        return dy

    # --- stepping -----------------------------------------------------------------------------
    def step(self, dt_s: float, control_diameters_m: Sequence[float]) -> None:
        """Advance by dt_s with each side's control-valve diameter held."""
        d = np.clip(np.asarray(control_diameters_m, dtype=float), 0.0, None)
        if d.shape != (len(SIDES),):
            raise ValueError(f"expected {len(SIDES)} control-valve diameters (+ side, - side), got {d.shape}")
        self._diameters = d
        sol = solve_ivp(
            self.rhs, (self.t, self.t + dt_s), self.y, method=self.method, args=(d,), rtol=self.rtol, atol=self._atol
        )
        if not sol.success:
            raise RuntimeError(f"clamping plant integration failed at t={self.t:.3f} s: {sol.message}")
        self.t = float(sol.t[-1])
        self.y = sol.y[:, -1].copy()

    # --- outputs ------------------------------------------------------------------------------
    @property
    def diameters(self) -> np.ndarray:
        return self._diameters.copy()

    @property
    def lines_force_n(self) -> float:
        return sum(line.force_n(self.position_m) for line in self.lines)

    def external_force_n(self) -> float:
        return self.excitation.force_n(self.t)

    def side_state(self, i: int) -> SideState:
        side = SIDES[i]
        j = 2 + N_DEV_STATE * i
        u, ud, p1, p2 = (float(v) for v in self.y[j : j + 4])
        fc = self.contact_force_n(side, self.position_m, self.velocity_m_s, u, ud)
        f = self.device.flows(p1, p2, float(self._diameters[i]))
        return SideState(u, ud, p1, p2, fc, self.device.outward_force_n(u, ud, p1, p2), f.relief_opening, fc > 0.0)
