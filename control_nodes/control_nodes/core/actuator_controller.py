"""Force loop of one line tension actuator: tension setpoint and measured tension -> valve command."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ProportionalForceController:
    """u_c = Kp (F_r - F_p) (thesis 5-3, 5-4), as a signed fraction of full valve opening,
    saturating at +-1. kp is in 1/N: full opening at an error of 1/kp newtons."""

    kp_per_n: float

    def command(self, tension_setpoint_n: float, tension_measured_n: float) -> float:
        u = self.kp_per_n * (tension_setpoint_n - tension_measured_n)
        return max(-1.0, min(1.0, u))
