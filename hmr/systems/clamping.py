"""The Clamping system (thesis ch. 4): semi-active hydraulic damping devices on both sides of the
cargo whose control valves close over time (one clamp valve node per side), and a supervisor that
trips them closed on a fault."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hmr_runtime.topics import DAMPER_STATES, DIAGNOSTICS, PLANT_STATE, SUPERVISOR_STATUS, Topic, clamp_command

from ..schema import Entry, ScenarioError, integer, non_negative, number, positive
from .base import NodeSpec, System

if TYPE_CHECKING:
    from ..scenario import Scenario

CLAMP_SIDES = ("pos", "neg")  # the + side and the - side of the cargo

SCHEMA: dict[str, Entry] = {
    "clamping.devices_per_side": (integer(1, 100), 5, "damping devices on each side of the cargo"),
    "clamping.open_diameter_m": (number(0.0, 1.0, lo_open=True), 0.05, "control-valve diameter while open (Table D-1)"),
    "clamping.close_start_s": (non_negative(), 100.0, "the control valves start closing (Figure 4-19)"),
    "clamping.close_end_s": (positive(), 700.0, "the control valves are closed (linear in diameter)"),
    "clamping.relief_bar": (positive(), 300.0, "relief valve chamber 1 -> 2 opens at (fully open 50 bar above)"),
    "clamping.fender_precompression_m": (non_negative(), 0.1, "fender pre-compression at installation (4.5)"),
    "clamping.accumulator_precharge_bar": (positive(), 4.0, "accumulator gas pre-charge (not in the thesis)"),
    "clamping.piston_mass_t": (positive(), 5.0, "piston, rod and pad mass (not in the thesis)"),
    "supervisor.fault_at_s": (
        number(-1.0),
        -1.0,
        "clamping: inject a supervisor fault at this sim time, the clamp valves close (-1: none)",
    ),
}


def check_sections(v: Mapping[str, Any]) -> None:
    if v["clamping.close_end_s"] <= v["clamping.close_start_s"]:
        raise ScenarioError(
            f"clamping.close_end_s = {v['clamping.close_end_s']!r}: must be > clamping.close_start_s = "
            f"{v['clamping.close_start_s']!r}"
        )


class Clamping(System):
    name = "clamping"
    help = "semi-active hydraulic damping devices whose control valves close over time (ch. 4)"
    schema = SCHEMA
    plant_type = "clamping"
    has_damper_states = True
    step_cost = 7.0e-3

    def plant_params(self, sc: Scenario) -> dict[str, Any]:
        v = sc.values
        return {
            "devices_per_side": v["clamping.devices_per_side"],
            "relief_pa": v["clamping.relief_bar"] * 1e5,
            "fender_precompression_m": v["clamping.fender_precompression_m"],
            "accumulator_precharge_pa": v["clamping.accumulator_precharge_bar"] * 1e5,
            "piston_mass_kg": v["clamping.piston_mass_t"] * 1e3,
            "stale_timeout_s": v["valves.stale_timeout_s"],
        }

    def plant_subscribes(self, sc: Scenario) -> list[Topic]:
        return [clamp_command(s) for s in CLAMP_SIDES]

    def nodes(self, sc: Scenario) -> list[NodeSpec]:
        v = sc.values
        specs = [
            NodeSpec(
                "supervisor",
                "control_nodes.supervisor_node",
                {
                    "dt_s": sc.dt_s,
                    "fault_at_s": v["supervisor.fault_at_s"],
                    "relief_pa": v["clamping.relief_bar"] * 1e5,
                    "recover_s": v["supervisor.recover_s"],
                },
                [SUPERVISOR_STATUS, DIAGNOSTICS],
                [DAMPER_STATES],
                answer=SUPERVISOR_STATUS,
                fail_safe_on_loss=True,
            )
        ]
        for side in CLAMP_SIDES:
            specs.append(
                NodeSpec(
                    f"clamp_valve_{side}",
                    "control_nodes.clamp_valve_node",
                    {
                        "side_id": side,
                        "open_diameter_m": v["clamping.open_diameter_m"],
                        "close_start_s": v["clamping.close_start_s"],
                        "close_end_s": v["clamping.close_end_s"],
                    },
                    [clamp_command(side)],
                    [PLANT_STATE, SUPERVISOR_STATUS],
                    answer=clamp_command(side),
                    fail_safe_on_loss=True,
                )
            )
        return specs

    # --- results ----------------------------------------------------------------------------
    def summarize(self, bag_dir: Path, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        from sim_nodes.models.plant import steady_amplitude_m

        from ..summary import series, supervision, supervisor_fault, within_limit_from_s

        settle = sc["summary.settle_after_s"]
        dm = series(
            bag_dir,
            DAMPER_STATES.name,
            {
                "f_pos": lambda m: m.dampers[0].contact_force_n,
                "f_neg": lambda m: m.dampers[1].contact_force_n,
                "p1": lambda m: max(d.p1_pa for d in m.dampers),
                "relief": lambda m: max(d.relief_opening for d in m.dampers),
                "diam": lambda m: m.dampers[0].control_valve_diameter_m,
            },
        )
        f1 = np.maximum(dm["f_pos"], dm["f_neg"])
        before = (t >= sc["excitation.ramp_s"]) & (t <= sc["clamping.close_end_s"])
        c: dict[str, Any] = {
            "devices_per_side": sc["clamping.devices_per_side"],
            "max_abs_while_closing_m": float(np.max(np.abs(x[before]))) if before.any() else None,
            "peak_device_force_kn": float(f1.max() / 1e3),
            "settled_peak_device_force_kn": float(f1[dm["t_s"] >= settle].max() / 1e3)
            if (dm["t_s"] >= settle).any()
            else None,
            "peak_chamber1_pressure_bar": float(dm["p1"].max() / 1e5),
            "relief_valve_opened": bool(dm["relief"].max() > 0.0),
            "final_valve_diameter_m": float(dm["diam"][-1]),
            "within_limit_from_s": within_limit_from_s(t, x),
        }
        c["supervisor_fault"] = supervisor_fault(bag_dir)
        # (its state machine's steps, what warned, its fail-safe: the summary's supervisor row)
        sv = supervision(bag_dir, sc.dt_s, sc.n_steps)
        if sv is not None:
            sv["action"] = "every clamp control valve closed (the devices lock)"
        out["supervisor"] = sv
        if sc["excitation.type"] == "regular":
            ref = steady_amplitude_m(
                sc["excitation.amplitude_kn"] * 1e3,
                sc["excitation.frequency_rad_s"],
                sc.total_mass_kg,
                sc.damping_n_s_m,
                sc.line_stiffness_n_m,
            )
            c["standard_system_amplitude_m"] = ref
            if c["max_abs_while_closing_m"] is not None:
                c["change_while_closing_pct"] = 100.0 * (c["max_abs_while_closing_m"] / ref - 1.0)
        out["clamping"] = c

    def report(self, bag_dir: Path, sc: Scenario, out_dir: Path, written: list[Path], ax: Any) -> None:
        from ..report import clamp_valve_axis

        clamp_valve_axis(bag_dir, ax)

    def report_after(self, bag_dir: Path, sc: Scenario, out_dir: Path, written: list[Path]) -> None:
        from ..report import clamping_figures

        clamping_figures(bag_dir, sc, out_dir, written)


SYSTEM = Clamping()
