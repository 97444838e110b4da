"""The HTV-cargo plant with the physical Line tension actuators (thesis ch. 5, Figure 5-1): the
1-DOF cargo (surge) on the standard lines, pulled by N actuators - each a cylinder on its own
lines (line_actuator.py) - optionally all fed from one pressure bank.

State: [x, v, actuator 1 .. N states, (bank stored quantity, bank pumped volume)]. Inputs held
over one exchange step: the signed valve opening of each actuator."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .excitation import HarmonicExcitation
from .line_actuator import ActuatorOutputs, LineTensionActuator, SupplyBank
from .lines import TensionOnlyLine
from .plant import BodyParameters, CargoState


@dataclass
class LineTensionPlant(CargoState):
    body: BodyParameters
    excitation: HarmonicExcitation
    lines: Sequence[TensionOnlyLine]
    actuators: Sequence[LineTensionActuator]
    actuator_ids: Sequence[str]
    bank: SupplyBank | None = None
    # Tension-tracking experiments: the cargo moved along a given motion instead of integrated.
    cargo_motion: Callable[[float], float] | None = None
    cargo_velocity: Callable[[float], float] | None = None
    method: str = "LSODA"
    rtol: float = 1e-6
    t: float = 0.0
    y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # the supply pressure at the cylinders forced by a fault (faults.supply_loss): the ideal supply
    # at it, or the supply line from the bank lost - the bank isolated, drawn from by nothing
    supply_override_pa: float | None = None
    broken: set[int] = field(default_factory=set)  # actuators whose lines have parted (faults.line_break)

    def __post_init__(self) -> None:
        if len(self.actuator_ids) != len(self.actuators):
            raise ValueError(f"{len(self.actuator_ids)} actuator ids for {len(self.actuators)} actuators")
        x0 = self.cargo_motion(0.0) if self.cargo_motion is not None else 0.0
        v0 = self.cargo_velocity(0.0) if self.cargo_velocity is not None else 0.0
        parts = [np.array([x0, v0])] + [a.initial_state(x0) for a in self.actuators]
        self._slices = []
        i = 2
        for a in self.actuators:
            self._slices.append(slice(i, i + a.n_states))
            i += a.n_states
        self._bank_index = i
        if self.bank is not None:
            parts.append(
                np.array(
                    [self.bank.initial_state(), 0.0]
                    + ([self.bank.initial_return_state()] if self.bank.closed_return else [])
                )
            )
        self.y = np.concatenate(parts)
        self.atol = np.full(len(self.y), 1e-9)
        for a, s in zip(self.actuators, self._slices, strict=True):
            ya = self.y[s]
            self.atol[s.start + 1] = 1e-9 * max(abs(ya[1]), 1e-3)
            if a.pneumatic:
                self.atol[s.start + 2] = 1.0
            self.atol[s.stop - 1] = 1.0
        if self.bank is not None:
            self.atol[self._bank_index] = 1e-9 * max(abs(self.y[self._bank_index]), 1.0)
            if self.bank.closed_return:
                self.atol[self._bank_index + 2] = 1e-9 * max(abs(self.y[self._bank_index + 2]), 1.0)
        self._openings = np.zeros(len(self.actuators))

    # --- physics -----------------------------------------------------------------------------
    def supply_pa(self, y: np.ndarray | list[float] | None = None) -> float:
        """The supply pressure at the cylinders' valves."""
        if self.supply_override_pa is not None:
            return self.supply_override_pa
        y = self.y if y is None else y
        if self.bank is None:
            return self.actuators[0].p.supply_pa if self.actuators else 0.0
        return self.bank.pressure_pa(float(y[self._bank_index]))

    def return_pa(self, y: np.ndarray | list[float] | None = None) -> float | None:
        """The return side's pressure: the closed nitrogen loop's tank, else None (the actuator's own)."""
        y = self.y if y is None else y
        if self.bank is None or not self.bank.closed_return:
            return None
        return self.bank.return_pressure_pa(float(y[self._bank_index + 2]))

    def rhs(self, t: float, y: np.ndarray, openings: np.ndarray) -> np.ndarray:
        yl = y.tolist()  # plain floats: the actuators' arithmetic is scalar
        if self.cargo_motion is not None:
            x, v = self.cargo_motion(t), self.cargo_velocity(t) if self.cargo_velocity is not None else 0.0
        else:
            x, v = yl[0], yl[1]
        dy = [0.0] * len(yl)
        ps = self.supply_pa(yl)
        pr = self.return_pa(yl)
        f_act = 0.0
        drawn = vented = 0.0
        for a, s, o in zip(self.actuators, self._slices, openings.tolist(), strict=True):
            dya, tension, m_in, m_out = a.rates(yl[s], o, x, ps, v, pr)
            dy[s] = dya
            f_act += a.direction * tension
            drawn += m_in
            vented += m_out
        force = (
            self.excitation.force_n(t)
            - self.body.damping_n_s_m * v
            + sum(line.force_n(x) for line in self.lines)
            + f_act
        )
        dy[0] = v
        dy[1] = force / self.body.total_mass_kg if self.cargo_motion is None else 0.0
        if self.bank is not None:
            if self.supply_override_pa is not None:  # (its supply line lost: the bank isolated)
                drawn = 0.0
                ps = self.bank.pressure_pa(yl[self._bank_index])
            rho = self.actuators[0].supply_density(ps)
            stored_return = yl[self._bank_index + 2] if self.bank.closed_return else None
            d_stored, d_return, q_pump = self.bank.derivative(yl[self._bank_index], drawn, rho, stored_return, vented)
            dy[self._bank_index], dy[self._bank_index + 1] = d_stored, q_pump
            if self.bank.closed_return:
                dy[self._bank_index + 2] = d_return
        return np.array(dy)

    def step(self, dt_s: float, openings: Sequence[float] | None = None) -> None:
        op = (
            np.zeros(len(self.actuators)) if openings is None else np.clip(np.asarray(openings, dtype=float), -1.0, 1.0)
        )
        if op.shape != (len(self.actuators),):
            raise ValueError(f"expected {len(self.actuators)} valve openings, got {op.shape}")
        self._openings = op
        sol = solve_ivp(
            self.rhs, (self.t, self.t + dt_s), self.y, method=self.method, args=(op,), rtol=self.rtol, atol=self.atol
        )
        if not sol.success:
            raise RuntimeError(f"plant integration failed at t={self.t:.3f} s: {sol.message}")
        self.t = float(sol.t[-1])
        self.y = sol.y[:, -1].copy()
        if self.cargo_motion is not None:  # exactly on the prescribed motion
            self.y[0] = self.cargo_motion(self.t)
            self.y[1] = self.cargo_velocity(self.t) if self.cargo_velocity is not None else 0.0

    def break_line(self, i: int) -> None:
        """Actuator i's lines part: no tension from now on, whatever its valve does (its rod free of them)."""
        self.broken.add(i)
        self.actuators[i].parted = True

    # --- outputs -----------------------------------------------------------------------------
    @property
    def openings(self) -> np.ndarray:
        return self._openings.copy()

    @property
    def actuator_tensions_n(self) -> np.ndarray:
        x = self.position_m
        return np.array(
            [a.tension_n(float(self.y[s][0]), x) for a, s in zip(self.actuators, self._slices, strict=True)]
        )

    def actuator_outputs(self) -> list[ActuatorOutputs]:
        ps = self.supply_pa()
        pr = self.return_pa()
        return [
            a.outputs(self.y[s], float(o), self.position_m, ps, self.velocity_m_s, pr)
            for a, s, o in zip(self.actuators, self._slices, self._openings, strict=True)
        ]

    def actuator_state(self, i: int) -> np.ndarray:
        return self.y[self._slices[i]].copy()

    def external_force_n(self) -> float:
        return self.excitation.force_n(self.t)
