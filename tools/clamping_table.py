"""Runs every clamping scenario through the ROS 2 graph (and each once more as the standard
system) and prints the table of SPEC section 3 with our figures. Long: ~3.5 min per clamping run.

    .venv/bin/python tools/clamping_table.py [--only NAME ...] [--skip-standard]

Bags go to bags/table_<name>[_standard]/; the table is also written to bags/clamping_table.md."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASES = [
    ("clamping_base_5", "base case, 5 per side", "+18 % at start, < 0.15 m once closed, ~10,000 kN per device"),
    ("clamping_base_10", "base case, 10 per side", "+23 % at start, < 0.15 m, ~5,000 kN per device"),
    ("clamping_relief_200bar", "relief 200 bar", "slower reduction than 300 bar"),
    ("clamping_relief_150bar", "relief 150 bar", "slower still"),
    ("clamping_relief_100bar", "relief 100 bar", "too low: no reduction"),
    (
        "clamping_near_standard_resonance",
        "1,000 kN @ 0.1 rad/s",
        "standard beats it early; with devices max 0.1 m (-97 %)",
    ),
    ("clamping_near_new_resonance", "5,000 kN @ 0.3 rad/s", "+84 % at start, then < 0.15 m"),
    ("clamping_bichromatic", "5,000 @ 0.3 + 10,000 @ 0.63", "< 0.15 m once closed"),
]


def run(name: str, standard: bool) -> dict:
    bag = REPO / "bags" / f"table_{name}{'_standard' if standard else ''}"
    cmd = [
        str(REPO / ".venv" / "bin" / "hmr"),
        "run",
        str(REPO / "ros_ws" / "scenarios" / f"{name}.yaml"),
        "--bag",
        str(bag),
        "--overwrite",
        "--quiet",
    ] + (["--set", "system=standard"] if standard else [])
    print(f"running {name}{' as standard' if standard else ''} ...", flush=True)
    if subprocess.call(cmd, cwd=REPO, stdout=subprocess.DEVNULL) != 0:
        sys.exit(f"clamping_table: {name} failed; see {bag}/logs/")
    return json.loads((bag / "summary.json").read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--skip-standard", action="store_true")
    args = ap.parse_args()
    rows = [
        "| case | thesis | standard system | clamping: max \\|x\\| while closing | clamping: once closed | within 0.15 "
        "m from | peak force per device, P1 peak |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, label, thesis in CASES:
        if args.only and name not in args.only:
            continue
        c = run(name, False)
        s = None if args.skip_standard else run(name, True)
        cl = c["clamping"]
        if s is None:
            std = "-"
        elif "settled_amplitude_at_excitation_m" in s:
            std = f"{s['settled_amplitude_at_excitation_m']:.3f} m at w (max {s['settled_max_abs_m']:.3f} m)"
        else:
            std = f"{s['settled_max_abs_m']:.3f} m max"
        wl = cl.get("within_limit_from_s")
        rows.append(
            f"| {label} | {thesis} | {std} | {cl['max_abs_while_closing_m']:.3f} m | {c['settled_max_abs_m']:.3f} m |"
            f" {'never' if wl is None else f'{wl:.0f} s'} | {cl['peak_device_force_kn']:.0f} kN, "
            f"{cl['peak_chamber1_pressure_bar']:.0f} bar"
            f" (relief {'opened' if cl['relief_valve_opened'] else 'shut'}) |"
        )
        print(rows[-1], flush=True)
    table = "\n".join(rows)
    (REPO / "bags" / "clamping_table.md").write_text(table + "\n")
    print("\n" + table)


if __name__ == "__main__":
    main()
