"""Writes the Foxglove layout the repository ships (docs/foxglove/hmr_layout.json), built with
foxglove-sdk's own layout types (foxglove.layouts), so it is always a layout Foxglove reads.

    python tools/foxglove_layout.py           # rewrite docs/foxglove/hmr_layout.json
    python tools/foxglove_layout.py --check   # exit 1 if the shipped file differs from this

Tabs: the relative motion against the +-0.15 m limit; line tensions against their setpoints;
valve openings against commands; pressures (actuators, supply, dampers); diagnostics (the
supervisor's state and, in real time, every node's deadline statistics on /diagnostics; the
supervisor's status; the injected faults, ground truth, on /sim/faults). Every message path
names a topic of hmr_runtime.topics and a field of its message (tests/test_live.py checks)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import foxglove.layouts as fl

from hmr_runtime import topics as T

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "foxglove" / "hmr_layout.json"
LIMIT_M = 0.15  # the thesis's requirement on the relative motion (SPEC 1)
ACTUATORS = ("front_1", "front_2", "aft_1", "aft_2")  # the complete system's (line_tension_ideal names them)
SIDES = (("pos", 1), ("neg", -1))  # the clamping system's two sides (hmr.systems.clamping)

# The limit as two series: a user script answers every relative-motion message with +-0.15 m.
LIMIT_TOPIC = "/studio_script/motion_limit"
LIMIT_SCRIPT = f"""// The relative motion's limit (+-{LIMIT_M} m, thesis 1.2) as two lines on the motion plot.
import {{ Input }} from "./types.ts";

export const inputs = ["{T.RELATIVE_MOTION.name}"];
export const output = "{LIMIT_TOPIC}";

type Output = {{ upper_m: number; lower_m: number }};

export default function script(event: Input<"{T.RELATIVE_MOTION.name}">): Output {{
  return {{ upper_m: {LIMIT_M}, lower_m: -{LIMIT_M} }};
}}
"""


def series(value: str, label: str, **kw) -> fl.PlotSeries:
    return fl.PlotSeries(value=value, label=label, **kw)


def plot(title: str, paths: list[fl.PlotSeries], y_label: str, **kw) -> fl.PlotPanel:
    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(paths=paths, y_axis_label=y_label, show_legend=True, legend_display="top", **kw),
    )


def motion_tab() -> fl.TabItem:
    limit = [
        series(f"{LIMIT_TOPIC}.upper_m", "+0.15 m limit", color="#d62728", line_style="dashed"),
        series(f"{LIMIT_TOPIC}.lower_m", "-0.15 m limit", color="#d62728", line_style="dashed"),
    ]
    sway = plot(
        "Relative motion (sway y; surge x)",
        [
            series(f"{T.RELATIVE_MOTION.name}.pose.pose.position.y", "y (plant)"),
            series(f"{T.RELATIVE_MOTION.name}.pose.pose.position.x", "x (plant)"),
            series(f"{T.ESTIMATE.name}.pose.pose.position.y", "y (Kalman estimate)", line_style="dotted"),
            series(f"{T.ESTIMATE.name}.pose.pose.position.x", "x (Kalman estimate)", line_style="dotted"),
            series(f"{T.MEAS_POSITION.name}.y_m", "y (measured)", show_line=False),
            series(f"{T.MEAS_POSITION.name}.x_m", "x (measured)", show_line=False),
            *limit,
        ],
        "relative position [m]",
        min_y_value=-0.3,
        max_y_value=0.3,
    )
    force = plot(
        "Forces",
        [
            series(f"{T.EXCITATION.name}.wrench.force.x", "wave force x"),
            series(f"{T.EXCITATION.name}.wrench.force.y", "wave force y"),
            series(f"{T.SETPOINTS.name}.force_demand_n", "controller demand"),
            series(f"{T.SETPOINTS.name}.force_allocated_n", "allocated"),
        ],
        "force [N]",
    )
    return fl.TabItem(
        title="Motion",
        content=fl.SplitContainer(
            direction="column", items=[fl.SplitItem(proportion=2, content=sway), fl.SplitItem(content=force)]
        ),
    )


def tension_tab() -> fl.TabItem:
    paths = []
    for i, a in enumerate(ACTUATORS):
        paths.append(series(f'{T.ACTUATOR_STATES.name}.actuators[:]{{actuator_id=="{a}"}}.tension_n', f"{a} tension"))
        # (the setpoints are a parallel array in the allocator's actuator order, actuator_ids[]: front
        # actuators first, then aft - the names hold for the complete system's 2 + 2)
        paths.append(series(f"{T.SETPOINTS.name}.tension_n[{i}]", f"setpoint [{i}] ({a} of 2+2)", line_style="dashed"))
    lines = [series(f"{T.LINE_STATES.name}.lines[:].tension_n", "standard lines", array_expansion="byIndex")]
    return fl.TabItem(
        title="Line tension",
        content=fl.SplitContainer(
            direction="column",
            items=[
                fl.SplitItem(proportion=2, content=plot("Actuator tension vs setpoint", paths, "tension [N]")),
                fl.SplitItem(content=plot("Line tensions (plant)", lines, "tension [N]")),
            ],
        ),
    )


def valve_tab() -> fl.TabItem:
    paths = []
    for a in ACTUATORS:
        paths.append(series(f"{T.valve_state(a).name}.opening", f"{a} opening"))
        paths.append(series(f"{T.valve_state(a).name}.command", f"{a} command", line_style="dashed"))
    clamp = [
        series(
            f"{T.DAMPER_STATES.name}.dampers[:]{{side=={s}}}.control_valve_diameter_m", f"{name} side valve diameter"
        )
        for name, s in SIDES
    ]
    return fl.TabItem(
        title="Valves",
        content=fl.SplitContainer(
            direction="column",
            items=[
                fl.SplitItem(content=plot("3-way valves (line tension actuator)", paths, "opening [-1 .. 1]")),
                fl.SplitItem(content=plot("Clamp control valves", clamp, "diameter [m]")),
            ],
        ),
    )


def pressure_tab() -> fl.TabItem:
    act = []
    for a in ACTUATORS:
        act.append(
            series(f'{T.ACTUATOR_STATES.name}.actuators[:]{{actuator_id=="{a}"}}.chamber_pressure_pa', f"{a} chamber")
        )
    act.append(
        series(
            f'{T.ACTUATOR_STATES.name}.actuators[:]{{actuator_id=="front_1"}}.supply_pressure_pa',
            "supply",
            color="#000",
        )
    )
    damp = []
    for name, s in SIDES:
        damp.append(series(f"{T.DAMPER_STATES.name}.dampers[:]{{side=={s}}}.p1_pa", f"{name} P1"))
        damp.append(series(f"{T.DAMPER_STATES.name}.dampers[:]{{side=={s}}}.p2_pa", f"{name} P2", line_style="dashed"))
    return fl.TabItem(
        title="Pressures",
        content=fl.SplitContainer(
            direction="column",
            items=[
                fl.SplitItem(content=plot("Actuator chambers and supply", act, "pressure [Pa]")),
                fl.SplitItem(content=plot("Damping devices (per side)", damp, "pressure [Pa]")),
            ],
        ),
    )


def diagnostics_tab() -> fl.TabItem:
    return fl.TabItem(
        title="Diagnostics",
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(
                    content=fl.DiagnosticsSummaryPanel(
                        title=f"{T.DIAGNOSTICS.name}: the supervisor; in real time every node's deadlines",
                        config=fl.DiagnosticsSummaryConfig(topic_to_render=T.DIAGNOSTICS.name, sort_by_level=True),
                    )
                ),
                fl.SplitItem(
                    content=fl.DiagnosticsSummaryPanel(
                        title="Supervisor (every step)",
                        config=fl.DiagnosticsSummaryConfig(topic_to_render=T.SUPERVISOR_STATUS.name),
                    )
                ),
                fl.SplitItem(
                    content=fl.DiagnosticsSummaryPanel(
                        title="Injected faults (ground truth: a run with faults)",
                        config=fl.DiagnosticsSummaryConfig(topic_to_render=T.FAULT_MARKERS.name, sort_by_level=True),
                    )
                ),
            ],
        ),
    )


def layout() -> fl.Layout:
    return fl.Layout(
        content=fl.TabContainer(tabs=[motion_tab(), tension_tab(), valve_tab(), pressure_tab(), diagnostics_tab()]),
        user_scripts={"motion_limit": fl.UserScript(name="motion limit", source_code=LIMIT_SCRIPT)},
    )


def text() -> str:
    import json

    return json.dumps(json.loads(layout().to_json()), indent=1) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the shipped layout differs")
    a = ap.parse_args()
    if a.check:
        same = OUT.is_file() and OUT.read_text() == text()
        print(f"{OUT}: {'up to date' if same else 'DIFFERS (run tools/foxglove_layout.py)'}")
        return 0 if same else 1
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text())
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
