"""STAND-IN: an idealised line tension actuator, used until the physical cylinder model lands.

It is not the thesis's hydraulic or pneumatic cylinder. It keeps only what the control chain
needs to be exercised end to end: the valve opening sets the rate of change of line tension
(a 3-way valve feeding a cylinder does that, to first order: flow ~ opening, tension rate ~
line stiffness x flow / area), bounded by 0 <= T <= T_max. Closed by the actuator controller's
proportional force loop (u = Kp (T_set - T)), setpoint to tension is a first-order lag with
time constant 1 / (Kp * R_max), saturating in rate at R_max. Line elasticity, stroke, flow and
power are not modelled (reported as 0)."""

from __future__ import annotations

from dataclasses import dataclass

BOUND_BAND_N = 10e3  # within 10 kN of a bound the rate goes to zero linearly (far from any setpoint: >= 100 kN)


@dataclass(frozen=True)
class IdealTensionActuator:
    actuator_id: str
    direction: int  # +1 pulls the cargo toward +axis, -1 toward -axis
    max_tension_n: float
    max_tension_rate_n_s: float  # tension rate at full valve opening
    initial_tension_n: float

    def tension_rate_n_s(self, tension_n: float, opening: float) -> float:
        """dT/dt for a valve opening in [-1, 1], zero where it would leave [0, T_max], and brought
        to zero continuously within BOUND_BAND_N of a bound: a rate that jumps to 0 at the bound
        made the integrator chatter there and fail ("step size less than spacing") when a held
        opening drove two tensions to 0 in one step (realtime mode, late commands)."""
        rate = self.max_tension_rate_n_s * opening
        if rate < 0.0:
            return rate * min(1.0, max(0.0, tension_n / BOUND_BAND_N))
        if rate > 0.0:
            return rate * min(1.0, max(0.0, (self.max_tension_n - tension_n) / BOUND_BAND_N))
        return rate
