"""Clamp supervisor: decides when the clamping system must go to its fail-safe (valves closed).

The thesis's requirement (3.1, 2.6) is that a control failure leaves the clamp stiff, never loose.
The supervisor raises a latched fault on
- an implausible damper state (a pressure, force or piston value that is not finite, or a negative
  absolute pressure): the data the clamp control relies on can no longer be trusted;
- an injected fault at a given sim time (`supervisor.fault_at_s`), the operator's stop or a failed
  controller rehearsed in a HIL-style run.
Every clamp valve node trips (closes, and stays closed) on the first faulted status it sees."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass


@dataclass
class ClampSupervisor:
    fault_at_s: float = -1.0  # injected fault time; negative: none
    fault: bool = False
    reason: str = ""
    fault_time_s: float = math.nan

    def check(self, t_s: float, damper_values: Iterable[tuple[str, float, float, float, float]]) -> bool:
        """damper_values: per side (side id, P1 [Pa], P2 [Pa], piston position [m], device force [N]).
        Returns True once faulted (latched)."""
        if self.fault:
            return True
        for side, p1, p2, u, f in damper_values:
            if not all(math.isfinite(v) for v in (p1, p2, u, f)):
                return self._trip(t_s, f"side {side}: damper state not finite (P1 {p1}, P2 {p2}, u {u}, F {f})")
            if p1 < 0.0 or p2 < 0.0:
                return self._trip(t_s, f"side {side}: negative absolute pressure (P1 {p1:.0f} Pa, P2 {p2:.0f} Pa)")
        if self.fault_at_s >= 0.0 and t_s >= self.fault_at_s:
            return self._trip(t_s, f"injected fault (supervisor.fault_at_s = {self.fault_at_s:g} s)")
        return False

    def _trip(self, t_s: float, reason: str) -> bool:
        self.fault, self.reason, self.fault_time_s = True, reason, t_s
        return True
