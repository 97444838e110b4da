"""The `hmr` command: run scenarios through the ROS 2 graph, check them, summarise and replay bags."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from .scenario import ScenarioError, load

REPO = Path(__file__).resolve().parents[1]
MAX_DOMAIN_ID = 232  # Fast DDS: 7400 + 250 * 232 + offsets stays below 65536


def domain_id(text: str) -> int:
    """--domain-id: an integer Fast DDS can map to UDP ports (7400 + 250 * id + offsets < 65536)."""
    try:
        d = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer 0..{MAX_DOMAIN_ID}") from None
    if not 0 <= d <= MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(f"{d}: must be 0..{MAX_DOMAIN_ID} (Fast DDS maps it to UDP ports)")
    return d


def ros_namespace(text: str) -> str:
    """--namespace: an absolute ROS namespace (/rig1), checked as rclpy would."""
    from hmr_runtime.topics import check_namespace

    try:
        return check_namespace(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_namespace_arg(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--namespace",
        type=ros_namespace,
        default="/",
        metavar="NS",
        help=f"{what} under namespace NS (-r __ns:=NS on every node; /clock and /diagnostics too; "
        "the bag keeps the plain names)",
    )


def cmd_check(args: argparse.Namespace) -> int:
    sc = load(args.scenario, args.set or [])
    sys.stdout.write(sc.to_yaml())
    return 0


def foxglove_port(args: argparse.Namespace) -> int:
    """--foxglove (port 8765) or --foxglove-port N: the live view's port; 0: none."""
    from .live import DEFAULT_PORT

    if getattr(args, "foxglove_port", None) is not None:
        return int(args.foxglove_port)
    return DEFAULT_PORT if getattr(args, "foxglove", False) else 0


def add_foxglove_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--foxglove",
        action="store_true",
        help="serve it live to Foxglove (WebSocket on 127.0.0.1:8765; docs/foxglove.md, the layout to load)",
    )
    p.add_argument("--foxglove-port", type=int, metavar="PORT", help="the live view's port (implies --foxglove)")


def _launch(sc: Any, bag: Path, args: argparse.Namespace, what: str, **launcher_kw: Any) -> Any:
    """Claim the bag and the domain, run the graph (hmr.launcher.Launcher), release both: the
    RunResult, or an exit code (2) with the reason printed."""
    from hmr_runtime.dds import DomainInUse

    from .bagdir import BagDirError, check_disk_space, claim, size_of
    from .launcher import Launcher, estimate_bag_bytes
    from .live import LiveViewError, check_port

    port = foxglove_port(args)
    try:
        if port or getattr(args, "foxglove_port", None) is not None:
            check_port(port)  # (taken, or out of range - 0 too: refused now, before any process starts)
        launcher = Launcher(
            sc,
            bag,
            quiet=args.quiet,
            domain_id=args.domain_id,
            command=what,
            foxglove_port=port,
            namespace=args.namespace,
            **launcher_kw,
        )
    except LiveViewError as e:
        print(f"hmr {what}: {e}", file=sys.stderr)
        return 2
    except DomainInUse as e:
        print(f"hmr {what}: {e}", file=sys.stderr)
        return 2
    try:
        # room for the recording? (before the claim: --overwrite empties nothing for a run refused)
        check_disk_space(bag, estimate_bag_bytes(sc), freed_bytes=size_of(bag) if args.overwrite else 0)
        lock = claim(bag, args.overwrite)  # held until the run is over: no other run can take this bag
    except BagDirError as e:
        launcher.lease.release()
        print(f"hmr {what}: {e}", file=sys.stderr)
        return 2
    try:
        launcher.hold_fds = (lock.fileno(),)  # every node holds the bag's lock too, until it exits
        return launcher.run()
    finally:
        lock.release()


def cmd_run(args: argparse.Namespace) -> int:
    from .graph import node_specs, override_params
    from .summary import format_summary

    overrides = list(args.set or [])
    if args.mode:
        overrides.append(f"mode={args.mode}")
    sc = load(args.scenario, overrides)  # validated before any process starts
    params = list(args.param or [])
    override_params(node_specs(sc), params)  # (refused now, naming the node, key or value)
    bag = Path(args.bag) if args.bag else REPO / "bags" / sc.name
    result = _launch(sc, bag, args, "run", params=params)
    if isinstance(result, int):
        return result
    if result.summary is not None:
        print(format_summary(result.summary))
        print(f"bag                 {bag}  (summary.json, logs/, params/)")
    if result.exit_code != 0:
        print(f"hmr run: {result.reason}", file=sys.stderr)
    return result.exit_code


def cmd_rehearse(args: argparse.Namespace) -> int:
    from . import rehearse
    from .bagdir import BagDirError, ReadLock
    from .graph import override_params

    recorded, bag = Path(args.recorded), Path(args.bag)
    if bag.resolve() == recorded.resolve() or recorded.resolve() in bag.resolve().parents:
        print(f"hmr rehearse: --bag {bag} is the recorded bag or inside it; give a new directory", file=sys.stderr)
        return 2
    params = list(args.param or [])
    if not (recorded / "scenario.yaml").is_file():  # (before the lock: it touches nothing that is not a bag)
        print(f"hmr rehearse: {recorded}: no scenario.yaml (not a bag recorded by `hmr run`)", file=sys.stderr)
        return 2
    try:
        reading = ReadLock(recorded)  # (no run may overwrite the recording while it is read)
    except BagDirError as e:
        print(f"hmr rehearse: {e}", file=sys.stderr)
        return 2
    try:
        try:
            plan = rehearse.plan(recorded, list(args.set or []), mode=args.mode)
            if any(p.partition(".")[0].strip() == rehearse.SOURCE for p in params):
                raise rehearse.RehearsalError(f"--param: the {rehearse.SOURCE} node is the bag's replay, not the stack")
            override_params(plan.specs, params)  # (refused now, naming the node, key or value)
        except rehearse.RehearsalError as e:
            print(f"hmr rehearse: {e}", file=sys.stderr)
            return 2
        result = _launch(
            plan.sc,
            bag,
            args,
            "rehearse",
            specs=plan.specs,
            summarise=lambda b, wall: rehearse.summarise(plan, b, wall),
            judge=rehearse.judge(plan),
            params=params,
        )
    finally:
        reading.release()
    if isinstance(result, int):
        return result
    if result.summary is not None:
        print(rehearse.format_summary(result.summary))
        print(f"bag       {bag}  (summary.json: the comparison in full)")
    if result.exit_code != 0:
        print(f"hmr rehearse: {result.reason}", file=sys.stderr)
    return result.exit_code


def cmd_summary(args: argparse.Namespace) -> int:
    from .summary import check_matches, compute, format_summary

    bag = Path(args.bag)
    sc = load(bag / "scenario.yaml")
    check_matches(bag, sc)
    s = compute(bag, sc, stats_dir=bag / "stats")
    print(json.dumps(s, indent=1) if args.json else format_summary(s))
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    from .live import LiveViewError, check_port
    from .player import PlayError, parse_remaps, play

    try:
        if args.foxglove_port is not None:
            check_port(args.foxglove_port)  # (0 and out of range too: refused, not taken for "off")
        return play(
            Path(args.bag),
            rate=args.rate,
            loop=args.loop,
            start_s=args.start,
            topics=args.topics,
            domain_id=args.domain_id,
            publish_clock=not args.no_clock,
            wait_for=args.wait_for,
            delay_s=args.delay,
            foxglove_port=foxglove_port(args),
            remap=parse_remaps(args.remap or []),
            topics_regex=args.topics_regex,
            exclude=args.exclude,
            clock_hz=args.clock,
            start_paused=args.start_paused,
            playback_duration_s=args.playback_duration,
            keys=False if args.no_keys else None,
            namespace=args.namespace,
        )
    except (LiveViewError, PlayError) as e:
        print(f"hmr play: {e}", file=sys.stderr)
        return 2


def cmd_bag_info(args: argparse.Namespace) -> int:
    from .recorder.info import format_info, info

    i = info(args.bag)
    print(json.dumps(i, indent=1) if args.json else format_info(i))
    return 0


def cmd_bag_recover(args: argparse.Namespace) -> int:
    from .bagdir import BagDirError
    from .recorder.recover import recover

    try:
        print(recover(args.bag).format())
    except BagDirError as e:
        print(f"hmr bag recover: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from .report import format_rows, report

    bag = Path(args.bag)
    if not (bag / "scenario.yaml").is_file():
        print(f"hmr report: {bag}: not an hmr bag directory (no scenario.yaml)", file=sys.stderr)
        return 2
    if args.against and not (Path(args.against) / "scenario.yaml").is_file():
        print(f"hmr report: --against {args.against}: not an hmr bag directory (no scenario.yaml)", file=sys.stderr)
        return 2
    if not args.against and not args.no_reference:
        print("running the standard system on the same scenario in-process for the reference envelope ...", flush=True)
    r = report(bag, args.out, args.against, with_reference=not args.no_reference)
    print(format_rows(r["rows"]))
    for f in r["figures"]:
        print(f"plot: {f}")
    return 0


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_dir: str, name: str) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    print(f"plot: {out / name}")


def cmd_clamp_characteristic(args: argparse.Namespace) -> int:
    from .studies.clamp import characteristic_table

    rows = characteristic_table(args.diameter, args.amplitude, args.omega)
    print(
        f"forced sinusoid on one damping device: {args.amplitude} m at {args.omega} rad/s (centred {args.amplitude} m "
        "in)"
    )
    print(
        f"{'valve D [m]':>12s}{'compression [kN]':>18s}{'extension [kN]':>16s}"
        f"{'F at v=0 [kN]':>15s}{'P1 max [bar]':>14s}{'P2 [bar]':>16s}"
    )
    for r in rows:
        print(
            f"{r['diameter_m']:>12.3f}{r['peak_compression_kn']:>18.0f}{r['peak_extension_kn']:>16.0f}{r['force_at_zero_velocity_kn']:>15.0f}"
            f"{r['p1_max_bar']:>14.1f}{r['p2_range_bar'][0]:>8.2f}..{r['p2_range_bar'][1]:.2f}"
        )
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for r in rows:
        res = r["result"]
        ax[0].plot(res.u_m, res.hydraulic_force_n / 1e3, lw=0.9, label=f"D {r['diameter_m']} m")
        ax[1].plot(res.t_s, res.hydraulic_force_n / 1e3, lw=0.9)
    ax[0].set_xlabel("piston displacement into the cylinder [m]")
    ax[0].set_ylabel("damper force (4-9) [kN]")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("damper force [kN]")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].grid(alpha=0.3)
    fig.suptitle("Damper characteristic (cf. thesis Figures 4-6, 4-7)")
    _save(fig, args.out, "damper_characteristic.png")
    return 0


def cmd_clamp_free_decay(args: argparse.Namespace) -> int:
    from .studies.clamp import THESIS_TABLE_4_1, free_decay

    print(
        f"free decay, {args.devices} devices per side, 158,000 t, released from {args.x0} m (protocol: "
        "hmr/studies/clamp.py)"
    )
    print(
        f"{'D [m]':>6s}{'T [s]':>8s}{'c1 [kNs/m]':>13s}{'(thesis)':>10s}{'c2 [kNs2/m2]':>14s}{'(thesis)':>10s}"
        f"{'k_eq [kN/m]':>13s}{'(thesis)':>10s}{'peaks':>7s}"
    )
    results = []
    for d in args.diameter:
        r = free_decay(d, devices_per_side=args.devices, x0_m=args.x0, record_s=args.record)
        results.append(r)
        th = THESIS_TABLE_4_1.get(d, (float("nan"),) * 3)
        print(
            f"{d:>6.3f}{r.period_s:>8.2f}{r.c1_n_s_m / 1e3:>13.3g}{th[0]:>10.3g}"
            f"{r.c2_n_s2_m2 / 1e3:>14.3g}{th[1]:>10.3g}"
            f"{r.k_eq_n_m / 1e3:>13.3g}{th[2]:>10.3g}{len(r.peaks_m):>7d}",
            flush=True,
        )
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for r in results:
        ax.plot(r.t_s, r.x_m, lw=0.9, label=f"D {r.diameter_m} m")
    ax.set_xlabel("t after release [s]")
    ax.set_ylabel("relative sway [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Free decay, different control valve diameters (cf. thesis Figure 4-18)")
    _save(fig, args.out, "free_decay.png")
    return 0


def _sweep_point(job: tuple[float, float, float, int]) -> float:
    from .studies.clamp import frequency_response

    d, w, force_n, devices = job
    return frequency_response(d, w, force_n=force_n, devices_per_side=devices)


def cmd_clamp_sweep(args: argparse.Namespace) -> int:
    import multiprocessing
    import os

    import numpy as np

    print(
        f"frequency response, control valve held, {args.force_kn:.0f} kN, {args.devices} devices per side, 158,000 t "
        f"({len(args.omega)} frequencies x {len(args.diameter)} diameters, {args.jobs} worker(s))"
    )
    print(f"{'w [rad/s]':>10s}" + "".join(f"{'D ' + str(d) + ' m':>14s}" for d in args.diameter), flush=True)
    jobs = [(d, w, args.force_kn * 1e3, args.devices) for w in args.omega for d in args.diameter]
    table: dict[float, list[float]] = {}
    with multiprocessing.get_context("fork").Pool(max(1, min(args.jobs, os.cpu_count() or 1))) as pool:
        amps = pool.imap(_sweep_point, jobs)  # in order: one row per frequency as it completes
        for w in args.omega:
            table[w] = [next(amps) for _ in args.diameter]
            print(f"{w:>10.3f}" + "".join(f"{a:>12.4f} m" for a in table[w]), flush=True)
    for j, d in enumerate(args.diameter):
        w_peak = max(table, key=lambda w: table[w][j])
        print(f"D {d} m: peak {table[w_peak][j]:.4f} m at {w_peak} rad/s (of the frequencies run)")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ws = sorted(table)
    for j, d in enumerate(args.diameter):
        ax.plot(ws, [table[w][j] for w in ws], marker="o", ms=3, lw=1.2, label=f"D {d} m")
    from sim_nodes.models.plant import steady_amplitude_m

    wf = np.linspace(min(ws), max(ws), 400)
    ax.plot(
        wf,
        [steady_amplitude_m(args.force_kn * 1e3, w, 158e6, 131.4e3, 1.15e6) for w in wf],
        color="0.6",
        ls="--",
        lw=1.0,
        label="standard lines only (B-3)",
    )
    ax.set_xlabel("excitation frequency [rad/s]")
    ax.set_ylabel("steady amplitude at w [m]")
    ax.set_ylim(0, 1.15 * max(max(r) for r in table.values()))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Response, control valve held, {args.force_kn:.0f} kN (cf. thesis Figure 4-15)")
    _save(fig, args.out, "frequency_sweep.png")
    return 0


def _tension_point(kw: dict) -> dict:
    from dataclasses import replace

    from .studies.tension import run

    base = kw.pop("_base")
    return run(replace(base, **kw)).metrics


def cmd_study_tension(args: argparse.Namespace) -> int:
    """Sweeps of the tension-tracking study: Kp per medium, valve time constant, line stiffness;
    then the thesis-like actuator-1 demand per medium, line count and controller."""
    import multiprocessing
    import os
    from dataclasses import replace

    from .studies.tension import THESIS_CASE_1, THESIS_CASE_2, TrackingCase

    base = TrackingCase(
        duration_s=args.duration,
        settle_s=min(20.0, args.duration / 2),
        rate_hz=args.rate_hz,
        f_amp_n=args.f_amp_kn * 1e3,
        f_min_n=args.f_min_kn * 1e3,
    )
    jobs: list[tuple[str, dict[str, Any]]] = []
    for medium in args.medium:
        for kp in args.kp:
            jobs.append((f"kp {medium}", {"medium": medium, "kp_m_per_n": kp}))
    for tau in args.time_constant:
        for kp in args.kp:
            jobs.append((f"kp T={tau}", {"valve_time_constant_s": tau, "kp_m_per_n": kp}))
    for length in args.line_length:
        for kp in args.kp:
            jobs.append((f"kp L={length}", {"line_length_m": length, "kp_m_per_n": kp}))
    thesis = replace(base, demand="thesis", cargo_amplitude_m=0.3, duration_s=max(args.duration, 30.0), settle_s=10.0)
    # Figure 5-17: the same Kp sweep on the thesis-like actuator-1 demand
    for kp in args.kp:
        jobs.append(("kp actuator 1", {"_base": thesis, "kp_m_per_n": kp}))
    cases: list[tuple[str, dict[str, Any]]] = [
        ("hydraulic, 2 x 58 m, P", {"medium": "hydraulic"}),
        ("pneumatic, 2 x 58 m, P", {"medium": "pneumatic"}),
        ("hydraulic, 4 x 58 m, P", {"medium": "hydraulic", "lines": 4}),
        ("pneumatic, 2 x 35 m, P (actuator 2)", {"medium": "pneumatic", "line_length_m": 35.0, "f_peak_n": 3500e3}),
        ("hydraulic, 2 x 58 m, FF+PI", {"medium": "hydraulic", "controller": "ff_pi"}),
        ("pneumatic, 2 x 58 m, FF+PI", {"medium": "pneumatic", "controller": "ff_pi"}),
        (
            f"hydraulic, 2 x 58 m, P, bank {args.bank_volume} m3 / {args.bank_power_mw} MW pump",
            {"medium": "hydraulic", "bank_volume_m3": args.bank_volume, "bank_pump_power_w": args.bank_power_mw * 1e6},
        ),
        (
            f"pneumatic, 2 x 58 m, P, closed N2 loop {args.bank_volume} + {args.bank_volume} m3 / {args.bank_power_mw} "
            "MW",
            {
                "medium": "pneumatic",
                "bank_volume_m3": args.bank_volume,
                "bank_pump_power_w": args.bank_power_mw * 1e6,
                "bank_return_volume_m3": args.bank_volume,
            },
        ),
    ]
    work = [{"_base": base, **kw} for _, kw in jobs] + [{"_base": thesis, **kw} for _, kw in cases]
    print(
        f"tension tracking: sinusoid F_min {args.f_min_kn:g} + {args.f_amp_kn:g} (1 + sin 0.63 t) kN, "
        f"{args.duration:g} s at "
        f"{args.rate_hz:g} Hz; {len(work)} runs on {args.jobs} worker(s)",
        flush=True,
    )
    with multiprocessing.get_context("fork").Pool(max(1, min(args.jobs, os.cpu_count() or 1))) as pool:
        results = pool.map(_tension_point, work)
    sweeps: dict[str, list[tuple[float, dict]]] = {}
    for (label, kw), m in zip(jobs, results[: len(jobs)], strict=True):
        sweeps.setdefault(label, []).append((kw["kp_m_per_n"], m))
    print(
        "\nRMS tension error [kN] vs Kp [m/N] (thesis Figures 5-9 .. 5-13 and, for actuator 1's demand, 5-17: best "
        "near 1e-5)"
    )
    print(f"{'sweep':<18s}" + "".join(f"{kp:>10.0e}" for kp in args.kp))
    for label, rows in sweeps.items():
        print(f"{label:<18s}" + "".join(f"{m['tension_error_rms_kn']:>10.1f}" for _, m in rows))
    print("\nthesis-like demand, actuator 1: F_min + max(0, F_peak sin 0.63 t), cargo surging 0.3 m")
    keys = (
        "tension_error_rms_kn",
        "tension_error_max_kn",
        "piston_stroke_m",
        "peak_flow_m3_s",
        "mean_flow_m3_s",
        "peak_power_mw",
        "mean_power_mw",
        "energy_mj",
        "min_supply_pressure_bar",
    )
    heads = (
        "err RMS kN",
        "err max kN",
        "stroke m",
        "peak Q m3/s",
        "mean Q m3/s",
        "peak P MW",
        "mean P MW",
        "energy MJ",
        "min Ps bar",
    )
    print(f"{'case':<56s}" + "".join(f"{h:>12s}" for h in heads))
    for (label, _), m in zip(cases, results[len(jobs) :], strict=True):
        print(
            f"{label:<56s}"
            + "".join(f"{m[k]:>12.3f}" for k in keys)
            + f"  demand {'met' if m['demand_met'] else 'NOT met'}, line SWL "
            f"{'EXCEEDED' if m['line_swl_exceeded'] else 'kept'}"
        )
    print(f"thesis case 1 (hydraulic): {THESIS_CASE_1}; case 2 (pneumatic): {THESIS_CASE_2}")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, rows in sweeps.items():
        ax.loglog([kp for kp, _ in rows], [m["tension_error_rms_kn"] for _, m in rows], marker="o", ms=3, label=label)
    ax.set_xlabel("Kp [m of valve opening per N]")
    ax.set_ylabel("RMS tension error [kN]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"Force loop error vs gain at {args.rate_hz:g} Hz (cf. thesis Figures 5-9 .. 5-13)")
    _save(fig, args.out, "tension_kp_sweep.png")
    return 0


def cmd_study_tradeoff(args: argparse.Namespace) -> int:
    from .studies.tradeoff import main as tradeoff_main

    tradeoff_main(args.medium, list(args.set or []), args.jobs, Path(args.out))
    return 0


def cmd_faults(args: argparse.Namespace) -> int:
    """The fault catalogue, in process: detection and reaction per fault kind (hmr/faultcat.py)."""
    from .faultcat import main as faults_main

    return faults_main(args.directory, list(args.set or []), args.json, args.graph)


def cmd_campaign(args: argparse.Namespace) -> int:
    """Monte Carlo campaign of irregular seas through the in-process run, on Dask (hmr/campaign.py)."""
    from .campaign import main as campaign_main

    return campaign_main(args)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hmr", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scenario through the node graph and record it")
    r.add_argument("scenario", help="scenario YAML (see ros_ws/scenarios/)")
    r.add_argument("--bag", help="bag directory (default: bags/<scenario name>)")
    r.add_argument("--mode", choices=("lockstep", "realtime"), help="override the scenario's mode")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    r.add_argument(
        "--param",
        action="append",
        metavar="NODE.KEY=VALUE",
        help="override a node's ROS parameter past the scenario (repeatable; params/<node>.yaml shows them all)",
    )
    r.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    r.add_argument("--domain-id", type=domain_id, help="ROS_DOMAIN_ID (default: a free one, held for the run)")
    add_namespace_arg(r, "run the whole graph")
    add_foxglove_args(r)
    r.set_defaults(func=cmd_run)
    rh = sub.add_parser(
        "rehearse",
        help="run the control stack alone, fed from a recorded bag (the plant and the sensors as recorded), "
        "record its outputs and compare them with the recorded ones (exit 5: they differ, in lockstep)",
    )
    rh.add_argument("recorded", help="the recorded bag directory")
    rh.add_argument("--bag", required=True, help="the new bag directory (the rehearsal's recording)")
    rh.add_argument(
        "--mode", choices=("lockstep", "realtime"), default="lockstep", help="lockstep (default) or realtime"
    )
    rh.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a control-stack key of the recorded scenario"
    )
    rh.add_argument(
        "--param", action="append", metavar="NODE.KEY=VALUE", help="override a stack node's ROS parameter (repeatable)"
    )
    rh.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    rh.add_argument("--quiet", action="store_true", help="no progress lines")
    rh.add_argument("--domain-id", type=domain_id, help="ROS_DOMAIN_ID (default: a free one, held for the run)")
    add_namespace_arg(rh, "run the stack and the bag's replay")
    add_foxglove_args(rh)
    rh.set_defaults(func=cmd_rehearse)
    c = sub.add_parser("check", help="validate a scenario and print it with every default filled in")
    c.add_argument("scenario")
    c.add_argument("--set", action="append", metavar="KEY=VALUE")
    c.set_defaults(func=cmd_check)
    s = sub.add_parser("summary", help="summarise a recorded bag")
    s.add_argument("bag")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_summary)
    p = sub.add_parser(
        "play",
        help="publish a bag's topics again (with /clock from the bag, each topic with its recorded QoS); "
        "pause/resume/step/seek/rate by services (/rosbag2_player/..., rosbag2_interfaces) and keys",
    )
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--loop", action="store_true")
    p.add_argument("--start", type=float, default=0.0, help="start offset into the bag [s]")
    p.add_argument("--playback-duration", type=float, metavar="S", help="play only this much bag time [s]")
    p.add_argument(
        "--start-paused", action="store_true", help="start paused (resume: space, or /rosbag2_player/resume)"
    )
    p.add_argument("--topics", nargs="*", help="only these topics")
    p.add_argument("--topics-regex", metavar="REGEX", help="only topics matching REGEX (re.search)")
    p.add_argument("--exclude", action="append", metavar="REGEX", help="not topics matching REGEX (repeatable)")
    p.add_argument("--remap", action="append", metavar="FROM:=TO", help="publish topic FROM as TO (repeatable)")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.add_argument(
        "--clock",
        type=float,
        metavar="HZ",
        help="publish /clock at HZ from the playback time (stands still while paused), not the bag's /clock",
    )
    p.add_argument("--no-keys", action="store_true", help="do not read control keys from the terminal")
    p.add_argument(
        "--delay", type=float, default=0.5, help="seconds to wait after creating publishers (and --wait-for)"
    )
    p.add_argument(
        "--wait-for",
        action="append",
        metavar="TOPIC",
        help="wait until TOPIC has a subscriber before playing (repeatable)",
    )
    p.add_argument(
        "--domain-id", type=domain_id, help="ROS_DOMAIN_ID to publish on (default: $ROS_DOMAIN_ID or a free one)"
    )
    add_namespace_arg(p, "publish every topic")
    add_foxglove_args(p)
    p.set_defaults(func=cmd_play)
    bg = sub.add_parser("bag", help="bag tools: info; recover a recording that was cut off")
    # (each `hmr bag` command takes the bag directory as `bag`: main's last-resort message names it)
    bsub = bg.add_subparsers(dest="bag_command", required=True)
    bi = bsub.add_parser(
        "info", help="what `ros2 bag info` tells: size, compression, duration, start/end, per topic type, count, QoS"
    )
    bi.add_argument("bag", help="the bag directory")
    bi.add_argument("--json", action="store_true")
    bi.set_defaults(func=cmd_bag_info)
    rv = bsub.add_parser(
        "recover",
        help="make a cut-off bag (recorder killed, disk full) complete: every complete chunk, a new summary "
        "and metadata.yaml; the original kept as <name>.mcap.cut (exit 0 if already complete)",
    )
    rv.add_argument("bag", help="the bag directory")
    rv.set_defaults(func=cmd_bag_recover)
    rp = sub.add_parser("report", help="thesis-style figures (PNG) and a summary table from a bag")
    rp.add_argument("bag")
    rp.add_argument("--against", help="a standard-system bag of the same scenario (default: run it in-process)")
    rp.add_argument("--no-reference", action="store_true", help="no standard-system envelope")
    rp.add_argument("--out", help="directory for the PNGs (default: BAG/report)")
    rp.set_defaults(func=cmd_report)
    cl = sub.add_parser("clamp", help="Clamping-system studies on the pure cores (in-process)")
    csub = cl.add_subparsers(dest="study", required=True)
    ch = csub.add_parser("characteristic", help="forced sinusoid on one device: force table and loop plot")
    ch.add_argument("--diameter", type=float, nargs="+", default=[0.05, 0.04, 0.03, 0.025, 0.02])
    ch.add_argument("--amplitude", type=float, default=0.15)
    ch.add_argument("--omega", type=float, default=0.63)
    ch.add_argument("--out", default=str(REPO / "bags" / "studies"))
    ch.set_defaults(func=cmd_clamp_characteristic)
    fd = csub.add_parser(
        "free-decay", help="free decay per valve diameter, fitted c1, c2, k_eq (4-11 .. 4-14) vs Table 4-1"
    )
    fd.add_argument("--diameter", type=float, nargs="+", default=[0.05, 0.04, 0.03, 0.02, 0.01])
    fd.add_argument("--devices", type=int, default=5)
    fd.add_argument(
        "--x0", type=float, default=0.05, help="release displacement [m] (below the fender pre-compression)"
    )
    fd.add_argument("--record", type=float, default=200.0, help="seconds recorded after release")
    fd.add_argument("--out", default=str(REPO / "bags" / "studies"))
    fd.set_defaults(func=cmd_clamp_free_decay)
    sw = csub.add_parser("sweep", help="steady amplitude vs frequency with the control valve held (cf. Figure 4-15)")
    sw.add_argument("--diameter", type=float, nargs="+", default=[0.05, 0.035, 0.02])
    sw.add_argument(
        "--omega",
        type=float,
        nargs="+",
        default=[0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8, 1.0],
    )
    sw.add_argument("--force-kn", type=float, default=1000.0)
    sw.add_argument("--devices", type=int, default=5)
    sw.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    sw.add_argument("--out", default=str(REPO / "bags" / "studies"))
    sw.set_defaults(func=cmd_clamp_sweep)
    st = sub.add_parser("study", help="Line tension actuator studies on the pure cores (in-process)")
    ssub = st.add_subparsers(dest="study", required=True)
    to = ssub.add_parser(
        "trade-off",
        help="complete system: settled motion vs peak line tension and power over the gain, "
        "Lee's PID (Kd) and beyond Lee (feedforward g)",
    )
    to.add_argument("--medium", choices=("hydraulic", "pneumatic"), default="hydraulic")
    to.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a scenario key in every run (repeatable)"
    )
    to.add_argument("--jobs", type=int, default=2)
    to.add_argument("--out", default=str(REPO / "bags" / "studies"))
    to.set_defaults(func=cmd_study_tradeoff)
    tt = ssub.add_parser(
        "tension-tracking", help="force loop error vs Kp, valve T, line stiffness, medium; thesis-like demand"
    )
    tt.add_argument("--kp", type=float, nargs="+", default=[1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 1e-3])
    tt.add_argument("--medium", nargs="+", default=["hydraulic", "pneumatic"], choices=["hydraulic", "pneumatic"])
    tt.add_argument(
        "--time-constant", type=float, nargs="*", default=[0.1, 1.0], help="valve T [s] swept besides 0.5 s"
    )
    tt.add_argument(
        "--line-length", type=float, nargs="*", default=[35.0, 80.0], help="line lengths [m] swept besides 58 m"
    )
    tt.add_argument("--f-amp-kn", type=float, default=1500.0)
    tt.add_argument("--f-min-kn", type=float, default=10.0)
    tt.add_argument("--duration", type=float, default=40.0)
    tt.add_argument("--rate-hz", type=float, default=100.0, help="force-loop (exchange) rate")
    tt.add_argument("--bank-volume", type=float, default=2.0, help="pressure bank volume for its case [m3]")
    tt.add_argument("--bank-power-mw", type=float, default=1.0, help="pressure bank pump power for its case [MW]")
    tt.add_argument("--jobs", type=int, default=2)
    tt.add_argument("--out", default=str(REPO / "bags" / "studies"))
    tt.set_defaults(func=cmd_study_tension)
    from . import campaign as cp

    fc = sub.add_parser(
        "faults",
        help="run the fault catalogue (one scenario per fault kind) in process: when the supervisor sees each, "
        "when it fails safe, what the system does (docs/faults.md)",
    )
    fc.add_argument("directory", nargs="?", help="a directory of fault scenarios (default: ros_ws/scenarios/faults)")
    fc.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of every scenario")
    fc.add_argument("--json", action="store_true", help="the outcomes as JSON")
    fc.add_argument(
        "--graph",
        action="store_true",
        help="run each through the DDS graph, recorded to a bag read back, and check the bag is complete "
        "(~10-40 s a scenario; in process, bit for bit the same run, is the default)",
    )
    fc.set_defaults(func=cmd_faults)
    ca = sub.add_parser(
        "campaign",
        help="Monte Carlo campaign of JONSWAP seas (scenario x Hs x Tp x gamma x seeds), in-process, on Dask",
    )
    ca.add_argument(
        "scenario",
        nargs="*",
        help="scenario YAMLs (default: ros_ws/scenarios/standard_surge.yaml, "
        "closed_loop_lee_hydraulic_jonswap.yaml, closed_loop_beyond_lee_hydraulic_jonswap.yaml)",
    )
    ca.add_argument(
        "--seeds", type=int, default=cp.DEFAULT_SEEDS, help="runs per case, seeds 1..N (default %(default)s)"
    )
    ca.add_argument(
        "--hs",
        type=cp.parse_floats,
        default=cp.DEFAULT_HS_M,
        metavar="M,M,...",
        help="significant wave heights [m] (default 1.5,2,2.5)",
    )
    ca.add_argument(
        "--tp",
        type=cp.parse_floats,
        default=cp.DEFAULT_TP_S,
        metavar="S,S,...",
        help="peak periods [s] (default 8,10,12)",
    )
    ca.add_argument(
        "--gamma",
        type=cp.parse_floats,
        default=cp.DEFAULT_GAMMA,
        metavar="G,G,...",
        help="JONSWAP peak enhancement (default 3.3)",
    )
    ca.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a scenario key in every run (repeatable)"
    )
    ca.add_argument(
        "--limit", type=float, default=cp.LIMIT_M, help="motion limit for P(exceed) [m] (default %(default)s)"
    )
    ca.add_argument(
        "--workers",
        type=int,
        default=2,
        help="LocalCluster worker processes (default 2; 0: no Dask, run in this process)",
    )
    ca.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler (e.g. tcp://HOST:8786) "
        "instead of a LocalCluster; its workers need this repository at the same path",
    )
    ca.add_argument("--out", default=str(cp.DEFAULT_OUT), help="output directory (default: bags/campaign)")
    ca.add_argument("--quiet", action="store_true", help="no progress bar")
    ca.set_defaults(func=cmd_campaign)
    return ap


BAG_COMMANDS = ("summary", "report", "play", "bag")


def main(argv: list[str] | None = None) -> int:
    from .recorder.bag import BagError

    args = parser().parse_args(argv)
    command = " ".join(c for c in (args.command, getattr(args, "bag_command", None)) if c)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"hmr: invalid scenario: {e}", file=sys.stderr)
        return 2
    except BagError as e:
        print(f"hmr {command}: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001 - a bag whose content its scenario does not explain
        if args.command not in BAG_COMMANDS:
            raise
        print(f"hmr {command}: {args.bag}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
