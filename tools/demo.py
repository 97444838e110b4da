"""`make demo`: the base cases through the ROS 2 graph, recorded, summarised, compared.

1. sway base case, standard cargo handling system (expect ~0.405 m, the closed form (B-3));
2. surge base case, standard system (expect ~0.266 m);
3. surge base case with Lee's active tension control through the whole loop (idealised actuators);
4. sway base case with the Clamping system, 5 devices per side, control valves closing 100 -> 700 s;
5. the complete system: the controller beyond Lee (wave-force feedforward from the model-based
   Kalman filter) driving the four physical hydraulic line tension actuators (Figure 5-1);
6. one physical Line tension actuator (hydraulic cylinder, 2 x 58 m lines) tracking the thesis-like
   actuator-1 demand through the tension demand, actuator and valve nodes (60 s at 100 Hz);
then a table beside the thesis's numbers and a plot, bags/demo_surge_sway.png."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hmr_runtime import topics as T

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
RUNS = [
    ("standard_sway", "sway, standard lines", "0.405 m closed form (B-3); 0.4 m in AQWA (6.1)"),
    ("standard_surge", "surge, standard lines", "0.266 m closed form (B-3); 0.3 m in AQWA (6.1)"),
    ("line_tension_ideal_surge", "surge, active tension control", "Lee (2012): reduced, at very high line tensions"),
    ("clamping_base_5", "sway, clamping 5/side, closed", "+18 % at start, then < 0.15 m; ~10,000 kN per device (4.5)"),
    (
        "closed_loop_beyond_lee_hydraulic",
        "surge, beyond Lee, 4 cylinders",
        "complete system ~17 MW peak, 0.55 MW mean (5.5)",
    ),
]
TRACKING = "line_tension_tracking_hydraulic"


def run(name: str) -> dict:
    print(f"\n=== {name} " + "=" * (70 - len(name)), flush=True)
    cmd = [
        str(REPO / ".venv" / "bin" / "hmr"),
        "run",
        str(REPO / "ros_ws" / "scenarios" / f"{name}.yaml"),
        "--bag",
        str(BAGS / name),
        "--overwrite",
    ]
    rc = subprocess.call(cmd, cwd=REPO)
    if rc != 0:
        sys.exit(f"demo: hmr run {name} failed (exit {rc}); see bags/{name}/logs/")
    return json.loads((BAGS / name / "summary.json").read_text())


def plot(results: dict[str, dict]) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    from hmr.summary import series

    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=False)
    for ax, names, field in (
        (axes[0], ["standard_sway", "clamping_base_5"], "y"),
        (axes[1], ["standard_surge", "line_tension_ideal_surge", "closed_loop_beyond_lee_hydraulic"], "x"),
    ):
        for n in names:
            s = series(BAGS / n, T.RELATIVE_MOTION.name, {"v": (lambda m, f=field: getattr(m.pose.pose.position, f))})
            ax.plot(s["t_s"], s["v"], lw=0.8, label=f"{n}: settled max {results[n]['settled_max_abs_m']:.3f} m")
        for lim in (0.15, -0.15):
            ax.axhline(lim, color="r", ls="--", lw=0.8)
        ax.set_ylabel(f"relative {'sway' if field == 'y' else 'surge'} [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    axes[1].set_xlabel("sim time [s]")
    axes[0].set_title("Relative motion, design regular wave 0.63 rad/s (dashed: +-0.15 m limit)")
    fig.tight_layout()
    out = BAGS / "demo_surge_sway.png"
    fig.savefig(out, dpi=110)
    return out


def main() -> None:
    BAGS.mkdir(exist_ok=True)
    results = {name: run(name) for name, _, _ in RUNS}
    tracking = run(TRACKING)
    print("\n=== demo summary " + "=" * 62)
    print(f"{'case':<34s}{'amplitude at w':>15s}{'settled max':>13s}{'RTF':>7s}  {'recording':<10s} thesis")
    print(f"{'':<34s}{'':>15s}{'':>13s}{'(step)':>7s}")
    for name, label, thesis in RUNS:
        s = results[name]
        amp = s.get("settled_amplitude_at_excitation_m")
        print(
            f"{label:<34s}{amp:>13.3f} m{s['settled_max_abs_m']:>11.3f} m{s['stepping_real_time_factor']:>7.1f}  "
            f"{'complete' if s['recording']['complete'] else 'INCOMPLETE':<10s} {thesis}"
        )
    a, b = results["standard_surge"], results["line_tension_ideal_surge"]
    red = 100 * (1 - b["settled_amplitude_at_excitation_m"] / a["settled_amplitude_at_excitation_m"])
    peak = max(v["max_tension_kn"] for v in b["actuators"].values())
    print(
        f"\nactive tension control: surge amplitude {a['settled_amplitude_at_excitation_m']:.3f} -> "
        f"{b['settled_amplitude_at_excitation_m']:.3f} m (-{red:.0f} %), peak actuator tension {peak:.0f} kN "
        f"(limit {4000} kN = 2 lines x 2,000 kN), saturated {100 * b['controller']['settled_saturated_fraction']:.0f} "
        "% of steps"
    )
    print("(the actuators in that run are the idealised stand-in, not the thesis's cylinders)")
    d = results["closed_loop_beyond_lee_hydraulic"]
    y = d["actuator_system"]
    print(
        f"complete system, beyond Lee (4 hydraulic cylinders): settled max |surge| {d['settled_max_abs_surge_m']:.3f} "
        "m "
        f"({'within' if d['within_limit'] else 'EXCEEDS'} 0.15 m), lines {d['min_line_tension_kn']:.0f} .. "
        f"{d['max_line_tension_kn']:.0f} kN "
        f"per line (SWL 2,000), tension error RMS {y['tension_error_rms_kn']:.0f} kN, power peak "
        f"{d['system_peak_power_mw']:.1f} / "
        f"mean {d['system_mean_power_mw']:.2f} MW (installed 28.5 MW "
        f"{'EXCEEDED' if d['installed_power_exceeded'] else 'kept'}; "
        f"thesis ~17 / 0.55 MW)"
    )
    c = results["clamping_base_5"]["clamping"]
    print(
        f"clamping system: max sway while the valves close {c['max_abs_while_closing_m']:.3f} m "
        f"({c['change_while_closing_pct']:+.0f} % "
        f"vs the standard system's {c['standard_system_amplitude_m']:.3f} m), "
        f"{results['clamping_base_5']['settled_max_abs_m']:.3f} m once closed; "
        f"peak force {c['peak_device_force_kn']:.0f} kN per device"
    )
    t = tracking["actuators"]["front_1"]
    print(
        "line tension actuator (hydraulic cylinder, 2 x 58 m lines, P force loop, 0.5 s valve) tracking the "
        "thesis-like "
        f"actuator-1 demand (peak 4,010 kN): error RMS {t['tension_error_rms_kn']:.0f} kN (max "
        f"{t['tension_error_max_kn']:.0f}), "
        f"stroke {t['piston_stroke_m']:.2f} m, peak flow {t['peak_flow_m3_s']:.2f} m3/s, peak power "
        f"{t['peak_power_mw']:.1f} MW "
        "(thesis: +-10 kN, 1.3 m, 0.26 m3/s, 7.9 MW); recording "
        f"{'complete' if tracking['recording']['complete'] else 'INCOMPLETE'}"
    )
    png = plot(results)
    print(
        f"\nbags: {', '.join(f'bags/{n}' for n, _, _ in RUNS)}, bags/{TRACKING}"
        + (f"\nplot: {png.relative_to(REPO)}" if png else "")
    )


if __name__ == "__main__":
    main()
