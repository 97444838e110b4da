"""The standard system: lines and winches only (thesis 2.6). The reference every other system is
compared against; its steady amplitude has a closed form (the 1-DOF response, SPEC 2)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .base import System

if TYPE_CHECKING:
    from ..scenario import Scenario


class Standard(System):
    name = "standard"
    help = "lines and winches only (thesis 2.6)"
    step_cost = 0.42e-3

    def judges_estimator(self, sc: Scenario) -> bool:
        return False

    def compares_to_standard(self) -> bool:
        return False

    def summarize(self, bag_dir: Path, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        if "settled_amplitude_at_excitation_m" in out:
            from sim_nodes.models.plant import steady_amplitude_m

            out["closed_form_amplitude_m"] = steady_amplitude_m(
                sc["excitation.amplitude_kn"] * 1e3,
                sc["excitation.frequency_rad_s"],
                sc.total_mass_kg,
                sc.damping_n_s_m,
                sc.line_stiffness_n_m,
            )


SYSTEM = Standard()
