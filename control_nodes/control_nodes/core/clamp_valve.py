"""Clamp valve controller: the control-valve diameter of one side's damping devices over time.

Default schedule (thesis 4.5, Figure 4-19): open (0.05 m) until 100 s, then linearly closed by
700 s. Fail-safe (thesis 3.1, 2.6): once tripped it commands closed and stays closed - losing
control must leave the clamp stiff, never loose."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ClampValveController:
    open_diameter_m: float
    close_start_s: float
    close_end_s: float
    fail_safe: bool = False

    def __post_init__(self) -> None:
        if self.close_end_s <= self.close_start_s:
            raise ValueError(f"close_end_s {self.close_end_s} must be > close_start_s {self.close_start_s}")

    def trip(self) -> None:
        self.fail_safe = True

    def diameter_m(self, t_s: float) -> float:
        if self.fail_safe or t_s >= self.close_end_s:
            return 0.0
        if t_s <= self.close_start_s:
            return self.open_diameter_m
        return self.open_diameter_m * (self.close_end_s - t_s) / (self.close_end_s - self.close_start_s)
