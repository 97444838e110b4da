"""Demanded line tension for the tension-tracking experiments (thesis 5.4, 5.5; open loop in
tension, no Lee controller):
- "sinusoid" (5.4): F_min + F_amp (1 + sin w t) - our reading of "a sinusoidal force of amplitude
  F_amp with a minimal tension F_min" (the thesis's F_min signs are garbled);
- "thesis" (5.5, actuator 1, Figure 5-15-like): F_min + max(0, F_peak sin w t)."""

from __future__ import annotations

import math
from dataclasses import dataclass

DEMANDS = ("sinusoid", "thesis")


@dataclass(frozen=True)
class TensionDemand:
    kind: str = "sinusoid"
    f_min_n: float = 10e3
    f_amp_n: float = 1500e3
    f_peak_n: float = 4000e3
    omega_rad_s: float = 0.63

    def __post_init__(self) -> None:
        if self.kind not in DEMANDS:
            raise ValueError(f"demand {self.kind!r}: must be one of {', '.join(DEMANDS)}")

    def tension_n(self, t_s: float) -> float:
        if self.kind == "sinusoid":
            return self.f_min_n + self.f_amp_n * (1.0 + math.sin(self.omega_rad_s * t_s))
        return self.f_min_n + max(0.0, self.f_peak_n * math.sin(self.omega_rad_s * t_s))
