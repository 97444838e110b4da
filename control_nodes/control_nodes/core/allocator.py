"""Lee's active tension control (thesis 5.1, A.5): PID on the estimated relative motion gives the
force required to hold the cargo on its set point; the tension allocator turns it into line
tensions: minimum pretension (no slack) + the control part, within each actuator's limits."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class PidController:
    """The force the cargo needs along the axis [N], positive toward +axis:

        F = -(kp e + ki int(e) + kd v) - m_v a - g F_wave

    on the error e = x - x_set. Lee's PID (thesis 5.1, A.5) is the first bracket alone; the rest
    goes beyond Lee (issue 8): at the design frequency the surge response is mass-dominated
    (|k - M w^2| = 30,130 kN/m against c w ~ 0), so the cheapest force is in phase with the
    inertia - acceleration feedback (a virtual added mass m_v) or a feedforward of a fraction g of
    the estimated (and predicted) wave force. A positive kp adds stiffness, which at this frequency
    lowers |k + kp - M w^2| and so makes the wave-frequency motion worse: it is kept small, for the
    drift only.

    The derivative acts on the estimated velocity (derivative on measurement, no set-point kick).
    The integral is clamped (anti-windup) and frozen while the allocation is saturated; the output
    is limited to +-force_limit_n (what the actuators can give)."""

    kp_n_m: float
    ki_n_m_s: float
    kd_n_s_m: float
    integral_limit_n: float
    setpoint_m: float = 0.0
    virtual_mass_kg: float = 0.0
    wave_feedforward_gain: float = 0.0
    force_limit_n: float = math.inf
    _integral_m_s: float = 0.0

    def force_n(
        self, x_m: float, v_m_s: float, dt_s: float, saturated: bool, a_m_s2: float = 0.0, wave_force_n: float = 0.0
    ) -> float:
        e = x_m - self.setpoint_m
        if self.ki_n_m_s > 0.0 and not saturated:
            self._integral_m_s += e * dt_s
            lim = self.integral_limit_n / self.ki_n_m_s
            self._integral_m_s = float(np.clip(self._integral_m_s, -lim, lim))
        f = -(self.kp_n_m * e + self.ki_n_m_s * self._integral_m_s + self.kd_n_s_m * v_m_s)
        f -= self.virtual_mass_kg * a_m_s2 + self.wave_feedforward_gain * wave_force_n
        return float(np.clip(f, -self.force_limit_n, self.force_limit_n))


def closed_form_response(
    force_amplitude_n: float,
    omega_rad_s: float,
    mass_kg: float,
    damping_n_s_m: float,
    stiffness_n_m: float,
    ctrl: PidController,
) -> tuple[float, float]:
    """Steady amplitude of the motion and of the control force for F_wave = F0 sin(w t) with ideal
    estimation and an actuator without lag (ki = 0): the linear closed form the controller is checked against,
    X = (1 - g) F0 / |k + kp - (M + m_v) w^2 + i (c + kd) w|."""
    z = (
        stiffness_n_m
        + ctrl.kp_n_m
        - (mass_kg + ctrl.virtual_mass_kg) * omega_rad_s**2
        + 1j * (damping_n_s_m + ctrl.kd_n_s_m) * omega_rad_s
    )
    x = (1.0 - ctrl.wave_feedforward_gain) * force_amplitude_n / z
    f = (
        -(ctrl.kp_n_m + 1j * omega_rad_s * ctrl.kd_n_s_m - ctrl.virtual_mass_kg * omega_rad_s**2) * x
        - ctrl.wave_feedforward_gain * force_amplitude_n
    )
    return float(abs(x)), float(abs(f))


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
    """Turns a force demand into actuator tension setpoints. Every actuator keeps at least the
    minimum tension (no slack) and at most its maximum (the lines' safe working load less a margin
    for the force loop's overshoot). The net force front minus aft is shared by a biased,
    smooth hand-over (thesis Figure 5-36's recommendation): with G the demand beyond the minimum
    tensions and B the total bias,

        n_f u_f = (sqrt(G^2 + B^2) + G) / 2,   n_a u_a = (sqrt(G^2 + B^2) - G) / 2

    (u: each actuator's tension above the minimum), so n_f u_f - n_a u_a = G exactly, both sides
    carry B / 2 at zero demand, neither ever goes below the minimum and the hand-over from front to
    aft is continuous with a continuous slope. B = bias_tension_n x the number of actuators: with as
    many front as aft actuators each carries the bias at zero demand (with unequal counts the zero
    net force splits it unequally). B = 0 is the plain switch (one side at the minimum, the other
    side pulls). When the pulling side reaches its maximum, the other side gives up its bias (down
    to the minimum) before the net force falls short of the demand, so the most the allocation can
    give one way is n x (max - min). Then each setpoint is rate limited (what the valve and cylinder
    can follow; 0: none; from the minimum tension at the first call). A net force short of the
    demand is reported as saturated."""

    def __init__(
        self,
        slots: Sequence[ActuatorSlot],
        min_tension_n: float,
        *,
        bias_tension_n: float = 0.0,
        max_rate_n_s: float = 0.0,
    ) -> None:
        if not slots:
            raise ValueError("the allocator needs at least one actuator")
        dirs = {s.direction for s in slots}
        if dirs != {-1, 1}:
            raise ValueError("the allocator needs actuators pulling both ways (directions +1 and -1)")
        for s in slots:
            if s.max_tension_n <= min_tension_n:
                raise ValueError(
                    f"actuator {s.actuator_id}: max tension {s.max_tension_n} N must exceed the minimum tension "
                    f"{min_tension_n} N"
                )
        if bias_tension_n < 0.0 or max_rate_n_s < 0.0:
            raise ValueError(f"bias_tension_n {bias_tension_n} and max_rate_n_s {max_rate_n_s} must be >= 0")
        self.slots = tuple(slots)
        self.min_tension_n = min_tension_n
        self._dir = np.array([s.direction for s in slots], dtype=float)
        self._max = np.array([s.max_tension_n for s in slots])
        self._front = self._dir > 0
        self._n_f, self._n_a = float(self._front.sum()), float((~self._front).sum())
        self._bias_total_n = bias_tension_n * len(slots)
        self.max_rate_n_s = max_rate_n_s
        self._last: np.ndarray | None = None

    def pretension(self) -> Allocation:
        """The fail-safe's setpoints (the supervisor's FAIL_SAFE): every actuator at the minimum
        tension, the pretension the run starts from; no demand."""
        t = np.full(len(self.slots), self.min_tension_n)
        return Allocation(t, 0.0, float(self._dir @ t), False)

    def allocate(self, force_demand_n: float, dt_s: float = 0.0) -> Allocation:
        g = force_demand_n - (self._n_f - self._n_a) * self.min_tension_n
        root = math.hypot(g, self._bias_total_n)
        u = np.where(self._front, 0.5 * (root + g) / self._n_f, 0.5 * (root - g) / self._n_a)
        out = np.clip(self.min_tension_n + u, self.min_tension_n, self._max)
        front_sum, aft_sum = float(out[self._front].sum()), float(out[~self._front].sum())
        if front_sum - aft_sum > force_demand_n + 1e-6:  # the aft side hit its maximum: front gives the rest
            out[self._front] = np.clip(
                (force_demand_n + aft_sum) / self._n_f, self.min_tension_n, self._max[self._front]
            )
        elif front_sum - aft_sum < force_demand_n - 1e-6:  # the front side hit its maximum: aft drops its bias
            out[~self._front] = np.clip(
                (front_sum - force_demand_n) / self._n_a, self.min_tension_n, self._max[~self._front]
            )
        if self.max_rate_n_s > 0.0 and dt_s > 0.0:
            last = self._last if self._last is not None else np.full_like(out, self.min_tension_n)
            step = self.max_rate_n_s * dt_s
            out = np.clip(out, last - step, last + step)
        self._last = out
        allocated = float(np.dot(self._dir, out))
        saturated = abs(allocated - force_demand_n) > 1e-6 * max(abs(force_demand_n), 1.0)
        return Allocation(out, force_demand_n, allocated, saturated)
