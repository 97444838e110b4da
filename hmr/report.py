"""`hmr report BAG_DIR`: thesis-style figures (PNG) and a summary table from a recorded bag.

- report_envelope.png: the maximum-response envelope (max |x| over the last excitation period)
  against the standard system's (thesis Figures 4-19 .. 4-24), with the +-0.15 m limit and, for the
  clamping system, the control-valve diameter;
- clamping: report_damper_characteristic.png (force vs piston displacement, by valve phase),
  report_damper_force.png (force vs time), report_pressures.png (P1, P2 vs time);
- line tension systems: report_tensions.png (actuator tensions against their setpoints), and for the
  thesis's cylinders report_actuator_flow_power.png (stroke, supply flow, power);
- real-time runs: report_latency.png (the loop latency per 1 s window from /diagnostics, per valve
  driver p50 / p99 / max against the step period, and the steps that missed their deadline);
- report_summary.png: the summary table (also printed).

The standard-system reference is another bag (`--against`, e.g. the same scenario run with
`--set system=standard`) or, by default, the bag's own scenario run with `system=standard` by the
in-process run (hmr/inprocess.py: the graph's nodes in one process, so the same figures)."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from hmr_runtime import topics as T

from .scenario import Scenario, load
from .summary import LIMIT_M, check_matches, compute, latency_text, realtime_text, series


def envelope_window_s(sc: Scenario) -> float:
    """One period of the slowest excitation component: the window the envelope takes its max over."""
    if sc["excitation.type"] == "bichromatic":
        return max(2 * math.pi / c["frequency_rad_s"] for c in sc["excitation.components"])
    if sc["excitation.type"] == "jonswap":
        return float(sc["excitation.tp_s"])
    return 2 * math.pi / sc["excitation.frequency_rad_s"]


def envelope(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    """max |x| over the trailing window ending at each sample (the 'maximum response' of the thesis)."""
    if len(t) < 2:
        return np.abs(x)
    n = max(1, int(round(window_s / float(t[1] - t[0]))))
    a = np.abs(np.asarray(x, dtype=float))
    padded = np.concatenate([np.zeros(n - 1), a])
    return np.lib.stride_tricks.sliding_window_view(padded, n).max(axis=1)


def _position(sc: Scenario):
    return (lambda m: m.pose.pose.position.y) if sc["axis"] == "sway" else (lambda m: m.pose.pose.position.x)


def reference(bag_dir: Path, sc: Scenario, against: Path | None) -> tuple[np.ndarray, np.ndarray, str]:
    """(t, x) of the standard system for the same scenario, and where it came from."""
    if against is not None:
        ref_sc = load(against / "scenario.yaml")
        rm = series(against, T.RELATIVE_MOTION.name, {"x": _position(ref_sc)})
        return rm["t_s"], rm["x"], f"standard system (bag {against.name})"
    from . import inprocess

    std = load(bag_dir / "scenario.yaml", ["system=standard"])
    r = inprocess.run(std)
    return r.t_s, r.x_m, "standard system (same scenario, in-process)"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, name: str, written: list[Path]) -> None:
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    _plt().close(fig)
    written.append(out / name)


def table_rows(s: dict[str, Any], ref_settled_max_m: float | None) -> list[tuple[str, str]]:
    def m(v: Any) -> str:
        return "n/a" if v is None else f"{v:.3f} m"

    rows = [
        ("scenario", f"{s['scenario']} ({s['system']}, {s['axis']}, {s['mode']})"),
        ("simulated", f"{s['duration_s']:.0f} s, {s['steps']} steps"),
        ("settled window", f"{s['settled_window_s'][0]:.0f} .. {s['settled_window_s'][1]:.0f} s"),
        (
            "max |x| settled",
            m(s["settled_max_abs_m"])
            + (
                "  (prescribed cargo motion: tension tracking)"
                if s.get("tracking")
                else f"  (limit {LIMIT_M} m: {'within' if s['within_limit'] else 'EXCEEDED'})"
            ),
        ),
        ("RMS x settled", m(s["settled_rms_m"])),
        ("standard system, max |x| settled", m(ref_settled_max_m)),
    ]
    if ref_settled_max_m and s["settled_max_abs_m"] is not None:
        rows.append(
            ("change vs standard (settled)", f"{100 * (s['settled_max_abs_m'] / ref_settled_max_m - 1):+.0f} %")
        )
    c = s.get("clamping")
    if c:
        rows += [
            ("devices per side", str(c["devices_per_side"])),
            (
                "max |x| while closing",
                m(c["max_abs_while_closing_m"])
                + (
                    f" ({c['change_while_closing_pct']:+.0f} % vs closed form)"
                    if "change_while_closing_pct" in c
                    else ""
                ),
            ),
            ("peak force per device", f"{c['peak_device_force_kn']:.0f} kN"),
            (
                "settled peak force per device",
                "n/a" if c["settled_peak_device_force_kn"] is None else f"{c['settled_peak_device_force_kn']:.0f} kN",
            ),
            ("P1 peak", f"{c['peak_chamber1_pressure_bar']:.0f} bar"),
            ("relief valve", "opened" if c["relief_valve_opened"] else "shut"),
            (
                "supervisor",
                f"FAIL-SAFE at {c['supervisor_fault']['t_s']:.2f} s" if c.get("supervisor_fault") else "no fail-safe",
            ),
        ]
    if "controller" in s:
        ctl = s["controller"]
        rows.append(("saturated (settled)", f"{100 * (ctl['settled_saturated_fraction'] or 0):.0f} % of steps"))
        for a, v in s["actuators"].items():
            rows.append((f"actuator {a} tension", f"{v['min_tension_kn']:.0f} .. {v['max_tension_kn']:.0f} kN"))
            if "tension_error_rms_kn" in v:
                rows.append(
                    (
                        f"actuator {a}",
                        f"error RMS {v['tension_error_rms_kn']:.0f} kN, stroke {v['piston_stroke_m']:.2f} m, "
                        f"flow peak {v['peak_flow_m3_s']:.3f} m3/s, power peak {v['peak_power_mw']:.1f} MW",
                    )
                )
    rt = s.get("realtime") or {}
    if rt.get("input_latency_ms", {}).get("n"):
        rows.append(("real time", realtime_text(rt)))
        rows.append(("latency state -> valve", latency_text(rt)))
    rows.append(("recording", "complete" if s["recording"]["complete"] else "INCOMPLETE"))
    return rows


def report(
    bag_dir: str | Path,
    out_dir: str | Path | None = None,
    against: str | Path | None = None,
    with_reference: bool = True,
) -> dict[str, Any]:
    """Writes the figures; returns {'figures': [paths], 'rows': [(label, value)], 'summary': {...},
    'reference_settled_max_m': float | None}."""
    bag = Path(bag_dir)
    if not (bag / "scenario.yaml").is_file():
        raise FileNotFoundError(f"{bag}: not an hmr bag directory (no scenario.yaml)")
    sc = load(bag / "scenario.yaml")
    check_matches(bag, sc)
    final = Path(out_dir) if out_dir else bag / "report"
    # Figures go to a partial directory first and move into `final` only when every one is made: a
    # report that fails leaves the bag (and the output directory) as they were.
    out = final.parent / f".{final.name}.partial-{os.getpid()}"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    try:
        result = _write(bag, sc, out, against, with_reference)
        final.mkdir(parents=True, exist_ok=True)
        moved = []
        for f in result["figures"]:
            (final / f.name).unlink(missing_ok=True)
            moved.append(f.rename(final / f.name))
        result["figures"] = moved
        return result
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _write(bag: Path, sc: Scenario, out: Path, against: str | Path | None, with_reference: bool) -> dict[str, Any]:
    s = (
        json.loads((bag / "summary.json").read_text())
        if (bag / "summary.json").is_file()
        else compute(bag, sc, stats_dir=bag / "stats")
    )
    if sc.tracking:
        s.setdefault("tracking", sc["tracking.demand"])
    rm = series(bag, T.RELATIVE_MOTION.name, {"x": _position(sc)})
    t, x = rm["t_s"], rm["x"]
    win = envelope_window_s(sc)
    plt = _plt()
    written: list[Path] = []
    ref_max = None

    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(t, x, color="0.8", lw=0.5, label="relative motion x")
    if with_reference and sc.system.compares_to_standard():
        tr, xr, label = reference(bag, sc, Path(against) if against else None)
        settled = tr >= sc["summary.settle_after_s"]
        ref_max = float(np.max(np.abs(xr[settled]))) if settled.any() else None
        ax.plot(tr, envelope(tr, xr, win), color="tab:gray", lw=1.4, ls="--", label=f"envelope, {label}")
    ax.plot(t, envelope(t, x, win), color="tab:blue", lw=1.6, label=f"envelope, {sc['system']}")
    for sgn in (1, -1):
        ax.axhline(sgn * LIMIT_M, color="tab:red", lw=0.8, ls=":")
    ax.text(t[-1], LIMIT_M, f" {LIMIT_M} m", color="tab:red", va="bottom", ha="right", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"relative {sc['axis']} [m]")
    ax.grid(alpha=0.3)
    sc.system.report(bag, sc, out, written, ax)  # the system's own additions (hmr/systems/)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{sc.name}: maximum response over one excitation period ({win:.1f} s)")
    _save(fig, out, "report_envelope.png", written)

    sc.system.report_after(bag, sc, out, written)
    if sc["mode"] == "realtime":
        latency_figure(bag, s, out, written)

    rows = table_rows(s, ref_max)
    fig, ax = plt.subplots(figsize=(8.5, 0.32 * len(rows) + 0.8))
    ax.axis("off")
    tab = ax.table(
        cellText=[[a, b] for a, b in rows],
        colLabels=["", "figure"],
        loc="center",
        cellLoc="left",
        colWidths=[0.38, 0.62],
    )
    tab.auto_set_font_size(False)
    tab.set_fontsize(9)
    tab.scale(1.0, 1.25)
    ax.set_title(f"{sc.name}: summary", fontsize=10)
    _save(fig, out, "report_summary.png", written)
    return {"figures": written, "rows": rows, "summary": s, "reference_settled_max_m": ref_max}


def latency_windows(bag: Path) -> tuple[dict[str, dict[str, list[float]]], dict[str, Any]]:
    """From the bag's /diagnostics: per node, each window's (sim time, latency p50/p99/max ms), and
    the stepper's missed steps so far at each window."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    from hmr_runtime.timing import LATENCY_OF  # (the clock owner's per-node status names)

    from .recorder.bag import read_raw

    nodes: dict[str, dict[str, list[float]]] = {}
    missed: dict[str, Any] = {"t_s": [], "missed": [], "steps": [], "period_ms": None}
    for m in read_raw(bag, {T.DIAGNOSTICS.name}):
        arr = deserialize_message(m.data, DiagnosticArray)
        t_s = arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9
        for st in arr.status:
            kv = {k.key: k.value for k in st.values}
            try:  # (/diagnostics is not authenticated: a status that does not parse is left out)
                if LATENCY_OF in st.name and "latency_p50_ms" in kv:
                    q3 = [float(kv[f"latency_{q}_ms"]) for q in ("p50", "p99", "max")]
                    d = nodes.setdefault(st.name.split(LATENCY_OF)[1], {"t_s": [], "p50": [], "p99": [], "max": []})
                    d["t_s"].append(t_s)
                    for q, x in zip(("p50", "p99", "max"), q3, strict=True):
                        d[q].append(x)
                elif st.name.endswith(": lockstep") and "missed_steps" in kv:
                    row = float(kv["missed_steps"]), float(kv["steps"]), float(kv["period_ms"])
                    missed["t_s"].append(t_s)
                    missed["missed"].append(row[0])
                    missed["steps"].append(row[1])
                    missed["period_ms"] = row[2]
            except (KeyError, ValueError):
                continue
    return nodes, missed


def latency_figure(bag: Path, s: dict[str, Any], out: Path, written: list[Path]) -> None:
    """A real-time run: each 1 s window's loop latency (state published -> the node's answer) per
    valve driver, p50 / p99 / max against the step period, and the steps that missed their deadline."""
    nodes, missed = latency_windows(bag)
    if not nodes:
        return
    rt = s.get("realtime") or {}
    period_ms = float(nodes_period_ms) if (nodes_period_ms := missed.get("period_ms")) else None
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, height_ratios=(3, 1))
    loop = {n: d for n, d in nodes.items() if n.startswith(("valve", "clamp_valve"))} or nodes
    for i, (n, d) in enumerate(sorted(loop.items())):
        c = f"C{i}"
        ax.plot(d["t_s"], d["p50"], color=c, lw=1.2, label=f"{n} p50")
        ax.plot(d["t_s"], d["p99"], color=c, lw=0.8, ls="--", label=f"{n} p99")
        ax.plot(d["t_s"], d["max"], color=c, lw=0.5, ls=":", label=f"{n} max")
    if period_ms:
        ax.axhline(period_ms, color="tab:red", lw=0.9, label=f"step period {period_ms:g} ms")
    ax.set_yscale("log")
    ax.set_ylabel("state -> answer latency [ms]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    d = rt.get("input_latency_ms", {})
    ax.set_title(
        f"{s['scenario']}: loop latency per 1 s window (whole run p50 / p99 / max "
        f"{d.get('p50', float('nan')):.1f} / {d.get('p99', float('nan')):.1f} / {d.get('max', float('nan')):.0f} ms)"
    )
    if missed["t_s"]:
        ax2.plot(missed["t_s"], missed["missed"], color="tab:red", lw=1.2, label="steps missed (so far)")
        ax2.set_ylabel("steps missed")
        ax2.legend(fontsize=7, loc="upper left")
    ax2.set_xlabel("sim time [s]")
    ax2.grid(alpha=0.3)
    _save(fig, out, "report_latency.png", written)


def clamp_valve_axis(bag: Path, ax: Any) -> None:
    """The control-valve diameter on a second axis of the envelope figure."""
    dm = series(bag, T.DAMPER_STATES.name, {"d": lambda m: m.dampers[0].control_valve_diameter_m})
    ax2 = ax.twinx()
    ax2.plot(dm["t_s"], dm["d"] * 1e3, color="tab:green", lw=1.0, label="control valve diameter")
    ax2.set_ylabel("control valve diameter [mm]", color="tab:green")
    ax2.set_ylim(0, max(60.0, float(dm["d"].max()) * 1e3 * 1.2))


def tension_figure(bag: Path, sc: Scenario, out: Path, written: list[Path]) -> None:
    """report_tensions.png: the actuators' tensions against their setpoints."""
    plt = _plt()
    ids = sc.actuator_ids
    ast = series(bag, T.ACTUATOR_STATES.name, {a: (lambda m, i=i: m.actuators[i].tension_n) for i, a in enumerate(ids)})
    sp = series(bag, T.SETPOINTS.name, {a: (lambda m, a=a: m.tension_n[list(m.actuator_ids).index(a)]) for a in ids})
    fig, ax = plt.subplots(figsize=(10, 4))
    for a in ids:
        (line,) = ax.plot(ast["t_s"], ast[a] / 1e3, lw=0.8, label=f"{a} tension")
        ax.plot(sp["t_s"], sp[a] / 1e3, lw=0.8, ls="--", color=line.get_color(), label=f"{a} setpoint")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("actuator line tension [kN]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{sc.name}: actuator tensions against their setpoints (cf. thesis Figures 5-19, 5-26)")
    _save(fig, out, "report_tensions.png", written)


def flow_power_figure(bag: Path, sc: Scenario, out: Path, written: list[Path]) -> None:
    """report_actuator_flow_power.png: the cylinders' stroke, supply flow and power."""
    plt = _plt()
    ids = sc.actuator_ids
    f = {}
    for i, a in enumerate(ids):
        f[f"q_{a}"] = lambda m, i=i: m.actuators[i].flow_m3_s
        f[f"p_{a}"] = lambda m, i=i: m.actuators[i].power_w
        f[f"r_{a}"] = lambda m, i=i: m.actuators[i].stroke_m
    st = series(bag, T.ACTUATOR_STATES.name, f)
    fig, axs = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for a in ids:
        axs[0].plot(st["t_s"], st[f"r_{a}"], lw=0.8, label=a)
        axs[1].plot(st["t_s"], st[f"q_{a}"], lw=0.8, label=a)
        axs[2].plot(st["t_s"], st[f"p_{a}"] / 1e6, lw=0.8, label=a)
    axs[0].set_ylabel("rod retraction [m]")
    axs[1].set_ylabel("supply flow [m3/s]")
    axs[2].set_ylabel("power [MW]")
    axs[2].set_xlabel("t [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axs[0].set_title(f"{sc.name}: stroke, flow and power (supply pressure x flow; cf. thesis Figures 5-22 .. 5-24)")
    _save(fig, out, "report_actuator_flow_power.png", written)


def clamping_figures(bag: Path, sc: Scenario, out: Path, written: list[Path]) -> None:
    plt = _plt()
    f = {}
    for i, side in enumerate(("pos", "neg")):
        f[f"u_{side}"] = lambda m, i=i: m.dampers[i].piston_position_m
        f[f"F_{side}"] = lambda m, i=i: m.dampers[i].contact_force_n
        f[f"p1_{side}"] = lambda m, i=i: m.dampers[i].p1_pa
        f[f"p2_{side}"] = lambda m, i=i: m.dampers[i].p2_pa
    d = series(bag, T.DAMPER_STATES.name, f)
    t = d["t_s"]
    t0, t1 = sc["clamping.close_start_s"], sc["clamping.close_end_s"]
    phases = [
        ("valves open", t < t0, "tab:orange"),
        ("closing", (t >= t0) & (t < t1), "tab:blue"),
        ("closed", t >= t1, "tab:green"),
    ]

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    for ax, side in zip(axs, ("pos", "neg"), strict=True):
        for label, sel, col in phases:
            if sel.any():
                ax.plot(d[f"u_{side}"][sel], d[f"F_{side}"][sel] / 1e3, lw=0.4, color=col, label=label)
        ax.set_xlabel("piston displacement into the cylinder from installed [m]")
        ax.set_title(f"{side} side")
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("force on the cargo per device [kN]")
    axs[0].legend(fontsize=8)
    fig.suptitle(f"{sc.name}: damper characteristic (cf. thesis Figures 4-6, 4-21)")
    _save(fig, out, "report_damper_characteristic.png", written)

    fig, ax = plt.subplots(figsize=(10, 4))
    for side, col in (("pos", "tab:blue"), ("neg", "tab:orange")):
        ax.plot(t, d[f"F_{side}"] / 1e3, lw=0.6, color=col, label=f"{side} side, per device")
    for tt in (t0, t1):
        ax.axvline(tt, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force on the cargo per device [kN]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{sc.name}: damper force (valves close {t0:.0f} -> {t1:.0f} s)")
    _save(fig, out, "report_damper_force.png", written)

    fig, axs = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for side, col in (("pos", "tab:blue"), ("neg", "tab:orange")):
        axs[0].plot(t, d[f"p1_{side}"] / 1e5, lw=0.6, color=col, label=f"{side} side")
        axs[1].plot(t, d[f"p2_{side}"] / 1e5, lw=0.6, color=col, label=f"{side} side")
    axs[0].axhline(sc["clamping.relief_bar"], color="tab:red", lw=0.8, ls="--", label="relief valve opens")
    axs[0].set_ylabel("P1, chamber 1 [bar]")
    axs[1].set_ylabel("P2, chamber 2 [bar]")
    axs[1].set_xlabel("t [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axs[0].set_title(f"{sc.name}: chamber pressures")
    _save(fig, out, "report_pressures.png", written)


def format_rows(rows: list[tuple[str, str]]) -> str:
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{w}s}  {b}" for a, b in rows)
