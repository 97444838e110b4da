"""Trade-off of the complete system (issue 8): settled motion against peak line tension and peak
power over a gain sweep, for Lee's PID (Kd) and the controller beyond Lee (wave-force feedforward
gain g), through the in-process run (the graph's nodes in one process)."""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..inprocess import run
from ..scenario import load
from ..summary import harmonic_amplitude

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "ros_ws" / "scenarios"
LEE_KD_KN_S_M = (20000.0, 40000.0, 60000.0, 80000.0, 100000.0, 120000.0)
BEYOND_G = (0.3, 0.4, 0.45, 0.47, 0.5, 0.55, 0.6)


def point(job: tuple[str, str, list[str]]) -> dict[str, Any]:
    """One run: settled max |x| and its amplitude at w, peak line tension (per line), tension error
    RMS (worst actuator), system peak / mean power."""
    label, path, sets = job
    sc = load(path, sets)
    r = run(sc)
    w = r.t_s >= sc["summary.settle_after_s"]
    amplitude = harmonic_amplitude(r.t_s[w], r.x_m[w], sc["excitation.frequency_rad_s"])
    lines = r.tensions_n / sc["actuators.lines_per_actuator"]
    power = r.power_w.sum(axis=1)
    err = np.sqrt(np.mean((r.setpoints_n - r.tensions_n)[w] ** 2, axis=0))
    return {
        "label": label,
        "sets": sets,
        "settled_max_abs_m": float(np.abs(r.x_m[w]).max()),
        "amplitude_m": amplitude,
        "max_line_tension_kn": float(lines.max() / 1e3),
        "min_line_tension_kn": float(lines.min() / 1e3),
        "tension_error_rms_kn": float(err.max() / 1e3),
        "peak_power_mw": float(power.max() / 1e6),
        "mean_power_mw": float(power.mean() / 1e6),
    }


def jobs(medium: str, extra: list[str]) -> list[tuple[str, str, list[str]]]:
    out = [
        ("Lee PID", str(SCENARIOS / f"closed_loop_lee_{medium}.yaml"), [f"controller.kd_kn_s_m={kd}", *extra])
        for kd in LEE_KD_KN_S_M
    ]
    out += [
        (
            "beyond Lee",
            str(SCENARIOS / f"closed_loop_beyond_lee_{medium}.yaml"),
            [f"controller.wave_feedforward_gain={g}", *extra],
        )
        for g in BEYOND_G
    ]
    return out


def main(medium: str, extra: list[str], workers: int, out_dir: Path) -> list[dict[str, Any]]:
    work = jobs(medium, extra)
    for _, path, sets in work:  # every input checked before a run starts
        load(path, sets)
    print(
        f"trade-off ({medium}): {len(work)} runs of the surge base case in-process on {workers} worker(s)", flush=True
    )
    with multiprocessing.get_context("fork").Pool(max(1, min(workers, os.cpu_count() or 1))) as pool:
        rows = pool.map(point, work)
    heads = ("gain", "max|x| m", "amp@w m", "line max kN", "line min kN", "err RMS kN", "peak P MW", "mean P MW")
    print(f"{'controller':<12s}" + "".join(f"{h:>13s}" for h in heads))
    for r in rows:
        gain = r["sets"][0].split("=")[0].split(".")[1] + "=" + r["sets"][0].split("=")[1]
        print(
            f"{r['label']:<12s}{gain:>13s}"
            + "".join(
                f"{r[k]:>13.3f}"
                for k in (
                    "settled_max_abs_m",
                    "amplitude_m",
                    "max_line_tension_kn",
                    "min_line_tension_kn",
                    "tension_error_rms_kn",
                    "peak_power_mw",
                    "mean_power_mw",
                )
            )
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, mk in (("Lee PID", "o"), ("beyond Lee", "s")):
        sel = [r for r in rows if r["label"] == label]
        axs[0].plot(
            [r["max_line_tension_kn"] for r in sel], [r["settled_max_abs_m"] for r in sel], marker=mk, label=label
        )
        axs[1].plot([r["peak_power_mw"] for r in sel], [r["settled_max_abs_m"] for r in sel], marker=mk, label=label)
    for ax, xl in zip(axs, ("peak line tension [kN per line]", "system peak power [MW]"), strict=True):
        ax.axhline(0.15, color="r", ls="--", lw=1, label="0.15 m limit")
        ax.set_xlabel(xl)
        ax.set_ylabel("settled max |surge| [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axs[0].axvline(2000, color="k", ls=":", lw=1)
    axs[0].axvline(1100, color="g", ls=":", lw=1)
    axs[1].axvline(28.5, color="k", ls=":", lw=1)
    axs[1].axvline(17, color="g", ls=":", lw=1)
    fig.suptitle(f"Surge base case, {medium}: motion against tension and power over the gain (Lee: Kd; beyond: g)")
    out_dir.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out_dir / f"tradeoff_{medium}.png", dpi=110)
    print(f"plot: {out_dir / f'tradeoff_{medium}.png'}")
    return rows
