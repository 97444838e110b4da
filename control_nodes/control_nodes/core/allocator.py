"""Lee's active tension control (thesis 5.1, A.5): PID on the estimated relative motion gives the
force required to hold the cargo on its set point; the tension allocator turns it into line
tensions: minimum pretension (no slack) + the control part, within each actuator's limits."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass
class PidController:
    """Force demand F = -(kp e + ki int(e) + kd de/dt) on the error e = x - x_set.

    The derivative acts on the estimated velocity (derivative on measurement, no set-point kick).
    The integral is clamped (anti-windup) and frozen while the allocation is saturated."""

    kp_n_m: float
    ki_n_m_s: float
    kd_n_s_m: float
    integral_limit_n: float
    setpoint_m: float = 0.0
    _integral_m_s: float = 0.0

    def force_n(self, x_m: float, v_m_s: float, dt_s: float, saturated: bool) -> float:
        e = x_m - self.setpoint_m
        if self.ki_n_m_s > 0.0 and not saturated:
            self._integral_m_s += e * dt_s
            lim = self.integral_limit_n / self.ki_n_m_s
            self._integral_m_s = float(np.clip(self._integral_m_s, -lim, lim))
        return -(self.kp_n_m * e + self.ki_n_m_s * self._integral_m_s + self.kd_n_s_m * v_m_s)


@dataclass(frozen=True)
class ActuatorSlot:
    actuator_id: str
    direction: int  # +1 pulls toward +axis
    max_tension_n: float


@dataclass(frozen=True)
class Allocation:
    tensions_n: np.ndarray
    force_demand_n: float
    force_allocated_n: float
    saturated: bool


class TensionAllocator:
    """Splits a force demand over the actuators pulling in its direction, equally, on top of the
    minimum tension every line keeps; clips at each actuator's maximum tension."""

    def __init__(self, slots: Sequence[ActuatorSlot], min_tension_n: float) -> None:
        if not slots:
            raise ValueError("the allocator needs at least one actuator")
        dirs = {s.direction for s in slots}
        if dirs != {-1, 1}:
            raise ValueError("the allocator needs actuators pulling both ways (directions +1 and -1)")
        for s in slots:
            if s.max_tension_n <= min_tension_n:
                raise ValueError(f"actuator {s.actuator_id}: max tension {s.max_tension_n} N must exceed the minimum tension {min_tension_n} N")
        self.slots = tuple(slots)
        self.min_tension_n = min_tension_n
        self._dir = np.array([s.direction for s in slots], dtype=float)
        self._max = np.array([s.max_tension_n for s in slots])

    def allocate(self, force_demand_n: float) -> Allocation:
        pulling = self._dir == np.sign(force_demand_n) if force_demand_n != 0.0 else np.zeros_like(self._dir, dtype=bool)
        extra = np.zeros_like(self._dir)
        if pulling.any():
            extra[pulling] = abs(force_demand_n) / pulling.sum()
        tensions = self.min_tension_n + extra
        clipped = np.minimum(tensions, self._max)
        allocated = float(np.dot(self._dir, clipped))
        return Allocation(clipped, force_demand_n, allocated, bool(np.any(clipped < tensions)))
