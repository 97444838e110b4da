"""Runs every complete-system scenario (closed_loop_*: Lee's PID and beyond Lee, hydraulic and
pneumatic, regular and JONSWAP) through the ROS 2 graph, plus the standard system on the same
seas, and prints the comparison table of issue 8 beside the thesis's figures. ~2 min per regular
run, ~4 min per JONSWAP run on 2 cores.

    .venv/bin/python tools/closed_loop_table.py [--only NAME ...]

Bags go to bags/table_<name>/; the table is also written to bags/closed_loop_table.md."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REG = []
JON = ["excitation.type=jonswap"]
STD = ["excitation.amplitude_kn=8000", "excitation.ramp_s=60"]
BANK = ["bank.volume_m3=2", "bank.pump_power_mw=2"]
# nitrogen: a 20 m3 tank at 300 bar (~6.9 t of gas) and a 5 MW compressor (above the mean draw)
BANK_N2 = ["bank.volume_m3=20", "bank.pump_power_mw=5"]
# (bag tag, scenario, label, sea, --set overrides)
CASES = [
    ("standard_regular", "standard_surge", "standard system", "regular", STD + ["duration_s=300"]),
    ("lee_h", "closed_loop_lee_hydraulic", "Lee's PID, hydraulic", "regular", REG),
    (
        "lee_h_ca",
        "closed_loop_lee_hydraulic",
        "Lee's PID on the constant-acceleration filter, hydraulic",
        "regular",
        ["estimator.model=constant_acceleration"],
    ),
    ("lee_p", "closed_loop_lee_pneumatic", "Lee's PID, pneumatic", "regular", REG),
    ("beyond_h", "closed_loop_beyond_lee_hydraulic", "beyond Lee, hydraulic", "regular", REG),
    ("beyond_p", "closed_loop_beyond_lee_pneumatic", "beyond Lee, pneumatic", "regular", REG),
    (
        "beyond_h_bank",
        "closed_loop_beyond_lee_hydraulic",
        "beyond Lee, hydraulic, bank 2 m3 + 2 MW pump",
        "regular",
        BANK,
    ),
    ("lee_h_bank", "closed_loop_lee_hydraulic", "Lee's PID, hydraulic, bank 2 m3 + 2 MW pump", "regular", BANK),
    (
        "beyond_h_4lines",
        "closed_loop_beyond_lee_hydraulic",
        "beyond Lee, hydraulic, 4 lines per actuator",
        "regular",
        ["actuators.lines_per_actuator=4"],
    ),
    (
        "beyond_p_bank",
        "closed_loop_beyond_lee_pneumatic",
        "beyond Lee, pneumatic, tank 20 m3 + 5 MW compressor",
        "regular",
        BANK_N2,
    ),
    (
        "beyond_p_4lines",
        "closed_loop_beyond_lee_pneumatic",
        "beyond Lee, pneumatic, 4 lines per actuator",
        "regular",
        ["actuators.lines_per_actuator=4"],
    ),
    ("standard_jonswap", "standard_surge", "standard system", "JONSWAP", STD + JON + ["duration_s=600"]),
    ("lee_h_j", "closed_loop_lee_hydraulic_jonswap", "Lee's PID, hydraulic", "JONSWAP", REG),
    ("lee_p_j", "closed_loop_lee_pneumatic_jonswap", "Lee's PID, pneumatic", "JONSWAP", REG),
    ("beyond_h_j", "closed_loop_beyond_lee_hydraulic_jonswap", "beyond Lee, hydraulic", "JONSWAP", REG),
    ("beyond_p_j", "closed_loop_beyond_lee_pneumatic_jonswap", "beyond Lee, pneumatic", "JONSWAP", REG),
]


def run(tag: str, name: str, sets: list[str]) -> dict:
    bag = REPO / "bags" / f"table_{tag}"
    cmd = [
        str(REPO / ".venv" / "bin" / "hmr"),
        "run",
        str(REPO / "ros_ws" / "scenarios" / f"{name}.yaml"),
        "--bag",
        str(bag),
        "--overwrite",
        "--quiet",
    ] + [a for s in sets for a in ("--set", s)]
    print(f"running {tag} ({name} {' '.join(sets)}) ...", flush=True)
    if subprocess.call(cmd, cwd=REPO, stdout=subprocess.DEVNULL) != 0:
        sys.exit(f"closed_loop_table: {tag} failed; see {bag}/logs/")
    return json.loads((bag / "summary.json").read_text())


def fmt(v: object, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--only", nargs="*", help="case tags to run (default: all): " + " ".join(c[0] for c in CASES))
    args = ap.parse_args()
    rows = [
        "| system | sea | max abs surge, settled [m] | amplitude at w [m] | line tension min..max [kN/line] | "
        "tension error RMS [kN] | peak / mean power [MW] | p·Q peak / mean [MW] | min supply [bar] | installed 28.5 MW "
        "| "
        "RTF (stepping) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for tag, name, label, sea, sets in CASES:
        if args.only and tag not in args.only:
            continue
        s = run(tag, name, sets)
        y = s.get("actuator_system") or {}
        lines = (
            f"{s['min_line_tension_kn']:.0f} .. {s['max_line_tension_kn']:.0f}"
            if s.get("max_line_tension_kn") is not None
            else "-"
        )
        power = (
            f"{s['system_peak_power_mw']:.1f} / {s['system_mean_power_mw']:.2f}"
            if s.get("system_peak_power_mw") is not None
            else "-"
        )
        pq = (
            f"{s['system_peak_pq_power_mw']:.1f} / {s['system_mean_pq_power_mw']:.2f}"
            if s.get("system_peak_pq_power_mw") is not None
            else "-"
        )
        rows.append(
            f"| {label} | {sea} | {fmt(s['settled_max_abs_surge_m'], '.4f')} | "
            f"{fmt(s.get('settled_amplitude_at_excitation_m'), '.3f')} | "
            f"{lines} | {fmt(y.get('tension_error_rms_kn'), '.0f')} | {power} | {pq} | "
            f"{fmt(y.get('min_supply_pressure_bar'), '.0f')} | "
            f"{ {None: '-', True: 'EXCEEDED', False: 'within'}[s['installed_power_exceeded']] } | "
            f"{fmt(s.get('stepping_real_time_factor'), '.1f')} |"
        )
        print(rows[-1], flush=True)
    rows.append(
        "| thesis (5.5, complete system: four pneumatic actuators; Figures 5-15/5-16, 5-35) | regular | motion not fed "
        "back | - | "
        "~10 .. 4,000 kN per actuator | large near equilibrium (Fig. 5-35) | - | ~17 / 0.55 | 300 (ideal) | - | - |"
    )
    text = "\n".join(rows)
    print("\n" + text)
    (REPO / "bags" / "closed_loop_table.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
