"""Tension-only lines between the HTV and the cargo (Dyneema: they pull, never push)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TensionOnlyLine:
    """A pretensioned line (or a group of parallel lines acting as one) along the axis.

    direction +1: the line pulls the cargo toward +x (its fairlead lies on the + side), so it
    slackens as the cargo moves toward +x. Tension = max(0, T0 - direction * k * x)."""

    name: str
    direction: int
    stiffness_n_per_m: float
    pretension_n: float

    def tension_n(self, x_m: float) -> float:
        return max(0.0, self.pretension_n - self.direction * self.stiffness_n_per_m * x_m)

    def force_n(self, x_m: float) -> float:
        """Force on the cargo along the axis [N]."""
        return self.direction * self.tension_n(x_m)


def standard_lines(total_stiffness_n_per_m: float, pretension_n: float) -> tuple[TensionOnlyLine, TensionOnlyLine]:
    """The standard cargo handling system as two opposing line groups of half the stiffness each:
    while both are taut their net force is -k x (section 2.6 stiffness); beyond
    |x| = 2 T0 / k one goes slack and the system softens to k/2."""
    half = 0.5 * total_stiffness_n_per_m
    return (
        TensionOnlyLine("standard_pos", +1, half, pretension_n),
        TensionOnlyLine("standard_neg", -1, half, pretension_n),
    )
