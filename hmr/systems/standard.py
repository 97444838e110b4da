"""The standard system: lines and winches only (thesis 2.6). The reference every other system is
compared against; its steady amplitude has a closed form (the 1-DOF response, SPEC 2). Its one
node of its own is a supervisor that watches and reports (control_nodes.standard_supervisor_node:
the lines are passive, nothing to act on)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from hmr_runtime.topics import DIAGNOSTICS, ESTIMATOR_STATE, MEAS_POSITION, SUPERVISOR_STATUS

from .base import NodeSpec, System

if TYPE_CHECKING:
    from ..scenario import Scenario


class Standard(System):
    name = "standard"
    help = "lines and winches only (thesis 2.6)"
    step_cost = 0.42e-3

    def judges_estimator(self, sc: Scenario) -> bool:
        return False

    def nodes(self, sc: Scenario) -> list[NodeSpec]:
        from .line_tension_ideal import frozen_repeats  # (the supervisor's keys live there)

        v = sc.values
        return [
            NodeSpec(
                "supervisor",
                "control_nodes.standard_supervisor_node",
                {
                    "dt_s": sc.dt_s,
                    "motion_limit_m": v["supervisor.motion_limit_m"],
                    "refusals_in_a_row": v["estimator.gate_max_consecutive"],
                    "position_timeout_s": v["supervisor.position_timeout_s"],
                    "recover_s": v["supervisor.recover_s"],
                    "position_frozen_repeats": frozen_repeats(sc)["position_frozen_repeats"],
                },
                [SUPERVISOR_STATUS, DIAGNOSTICS],
                [MEAS_POSITION, ESTIMATOR_STATE],
                answer=SUPERVISOR_STATUS,
                fail_safe_on_loss=True,  # (it acts on nothing: the run goes on without it, the summary says LOST)
            )
        ]

    def compares_to_standard(self) -> bool:
        return False

    def summarize(self, bag_dir: Path, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        from ..summary import supervision

        sv = supervision(bag_dir, sc.dt_s, sc.n_steps)
        if sv is not None:
            sv["action"] = "reported only (the standard lines are passive)"
        out["supervisor"] = sv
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
