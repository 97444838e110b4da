"""Valve driver and spool: first-order lag (5-22), saturation, optional rate limit, fail-safe."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class ValveDriver:
    """x_spool' = (u_c - x_spool) / T, integrated exactly over each step; |x_spool| <= max_opening;
    |dx_spool/dt| <= rate_limit (per second, fraction of full opening) when rate_limit > 0.
    On fail-safe the command becomes 0: a closed 3-way valve holds the actuator's fluid, and with
    it the line tension - the stiff, safe state (thesis 3.1, 2.6)."""

    time_constant_s: float
    max_opening: float = 1.0
    rate_limit_per_s: float = 0.0
    opening: float = 0.0
    command: float = 0.0
    fail_safe: bool = False
    _last_step_s: float | None = field(default=None, repr=False)

    def set_command(self, command: float) -> None:
        self.command = max(-self.max_opening, min(self.max_opening, command))

    def trip(self) -> None:
        """Go to the fail-safe state (closed) and stay there."""
        self.fail_safe = True
        self.command = 0.0

    def advance(self, dt_s: float) -> float:
        """Move the spool over dt_s toward the held command; returns the mean opening over the
        interval (what a plant holding one value per step should apply: for a tension rate
        proportional to opening, the mean gives the exact change over the step)."""
        if dt_s <= 0.0:
            return self.opening
        start = self.opening
        target = 0.0 if self.fail_safe else self.command
        tau = self.time_constant_s
        if tau > 0.0:
            decay = math.exp(-dt_s / tau)
            new = target + (start - target) * decay
            mean = target + (start - target) * tau / dt_s * (1.0 - decay)
        else:
            new = mean = target
        if self.rate_limit_per_s > 0.0:
            dmax = self.rate_limit_per_s * dt_s
            limited = start + max(-dmax, min(dmax, new - start))
            if limited != new:
                new, mean = limited, 0.5 * (start + limited)
        self.opening = max(-self.max_opening, min(self.max_opening, new))
        return max(-self.max_opening, min(self.max_opening, mean))
