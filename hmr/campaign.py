"""Monte Carlo campaigns of irregular seas: scenario x (Hs, Tp, gamma) x seeds, run in-process, on Dask."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .scenario import ScenarioError, load, parse_override

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "ros_ws" / "scenarios"
# A fixed default, so its size does not change with whatever is in ros_ws/scenarios/ (name others on the
# command line, e.g. ros_ws/scenarios/closed_loop_*.yaml).
DEFAULT_SCENARIOS = (
    "standard_surge.yaml",
    "closed_loop_lee_hydraulic_jonswap.yaml",
    "closed_loop_beyond_lee_hydraulic_jonswap.yaml",
)
DEFAULT_HS_M = (1.5, 2.0, 2.5)
DEFAULT_TP_S = (8.0, 10.0, 12.0)
DEFAULT_GAMMA = (3.3,)
DEFAULT_SEEDS = 6
DEFAULT_OUT = REPO / "bags" / "campaign"
LIMIT_M = 0.15  # SPEC 1: relative horizontal motion within +-0.15 m
Z_95 = 1.959963984540054
# Keys the campaign sets per run; a --set of one of them would be silently overwritten.
CAMPAIGN_KEYS = ("seed", "excitation.type", "excitation.hs_m", "excitation.tp_s", "excitation.gamma")
RUN_OVERHEAD_S = 0.3


@dataclass(frozen=True)
class Case:
    """One scenario in one sea state; it runs once per seed. `overrides` holds everything but the seed."""

    index: int
    path: str
    name: str
    system: str
    hs_m: float
    tp_s: float
    gamma: float
    # the design force of the design sea state: it fixes the hull's force transfer (docs/scenarios.md,
    # "JONSWAP force")
    amplitude_kn: float
    overrides: tuple[str, ...]
    est_run_s: float  # estimated wall time of one run [s]

    def label(self) -> str:
        return f"{self.name}  Hs {self.hs_m:g} m  Tp {self.tp_s:g} s  g {self.gamma:g}"


def parse_floats(text: str) -> tuple[float, ...]:
    """'1.5,2,2.5' -> (1.5, 2.0, 2.5); for argparse (a bad list exits 2 there)."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers, e.g. 1.5,2,2.5") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated finite numbers, e.g. 1.5,2,2.5")
    return values


def default_scenarios() -> list[Path]:
    """The default campaign's scenarios, surge: the standard lines, Lee's PID and beyond Lee on the four physical
    hydraulic line tension actuators (the JONSWAP variants)."""
    return [SCENARIOS / s for s in DEFAULT_SCENARIOS]


def _unique(values: Iterable[Any]) -> list[Any]:
    out: list[Any] = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def plan(
    scenarios: Iterable[str | Path],
    hs_m: Iterable[float],
    tp_s: Iterable[float],
    gamma: Iterable[float],
    seeds: int,
    sets: Iterable[str] = (),
) -> list[Case]:
    """Every case of the campaign, each validated for every seed (raises ScenarioError before anything runs).

    The force comes from the hull's force transfer, fixed by the scenario's design force at the
    design sea state (Hs 2 m, Tp 10 s, gamma 3.3; sim_nodes.models.excitation): another sea state
    gives its own force through it, so the force grows with Hs."""
    sets = list(sets)
    if seeds < 1:
        raise ScenarioError(f"--seeds = {seeds}: must be >= 1")
    for item in sets:
        key, _ = parse_override(item)
        if key in CAMPAIGN_KEYS:
            raise ScenarioError(
                f"--set {item!r}: {key} is set by the campaign for every run (use --seeds, --hs, --tp, --gamma)"
            )
    cases: list[Case] = []
    for path in _unique(str(Path(p).resolve()) for p in scenarios):
        ref = load(path, sets + ["excitation.type=jonswap"])
        for hs in _unique(hs_m):
            for tp in _unique(tp_s):
                for g in _unique(gamma):
                    amp = ref["excitation.amplitude_kn"]
                    over = tuple(sets) + (
                        "excitation.type=jonswap",
                        f"excitation.hs_m={hs!r}",
                        f"excitation.tp_s={tp!r}",
                        f"excitation.gamma={g!r}",
                    )
                    for seed in range(1, seeds + 1):
                        sc = load(path, over + (f"seed={seed}",))
                    cost = sc.system.step_cost_s(sc)
                    cases.append(
                        Case(
                            len(cases),
                            path,
                            sc.name,
                            sc["system"],
                            hs,
                            tp,
                            g,
                            amp,
                            over,
                            RUN_OVERHEAD_S + cost * sc.n_steps,
                        )
                    )
    return cases


# ----------------------------------------------------------------------------------------------
# One run (on a worker)


def run_metrics(sc: Any, r: Any) -> dict[str, float | None]:
    """Metrics of one in-process result: motion over the settled window (t >= summary.settle_after_s),
    line tension and system power over the whole run. None where the run has no actuators (tension)
    or its power is not modelled (all zeros: the idealised stand-in, no actuators)."""
    import numpy as np

    x = np.asarray(r.x_m)
    settled = x[np.asarray(r.t_s) >= sc["summary.settle_after_s"]]
    tensions = np.asarray(r.tensions_n)
    power = np.asarray(r.power_w)
    has_act = tensions.ndim == 2 and tensions.shape[1] > 0
    has_power = power.ndim == 2 and power.shape[1] > 0 and bool(np.any(power))
    system_power_w = power.sum(axis=1) if has_power else None
    return {
        "settled_max_abs_x_m": float(np.max(np.abs(settled))),
        "settled_rms_x_m": float(np.sqrt(np.mean(settled**2))),
        "max_line_tension_kn": float(tensions.max() / sc["actuators.lines_per_actuator"] / 1e3) if has_act else None,
        "peak_power_mw": float(system_power_w.max() / 1e6) if system_power_w is not None else None,
        "mean_power_mw": float(system_power_w.mean() / 1e6) if system_power_w is not None else None,
    }


def run_one(scenario_path: str, overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Load and run one scenario through the in-process run; a small dict of metrics (never the arrays).
    A run that raises returns {'error': ...} instead of taking the campaign down."""
    from .inprocess import run as run_inprocess  # (the first run in a worker imports the cores: not timed)

    t0 = time.perf_counter()
    try:
        sc = load(scenario_path, list(overrides))
        out: dict[str, Any] = run_metrics(sc, run_inprocess(sc))
        out["error"] = None
    except Exception as e:  # noqa: BLE001 - reported per run, the other runs go on
        out = {"error": f"{type(e).__name__}: {e}"}
    out["wall_s"] = time.perf_counter() - t0
    out["pid"] = os.getpid()
    return out


# ----------------------------------------------------------------------------------------------
# Statistics


def wilson(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % by default)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    # exact at the ends (the formula leaves 1 - 1e-16 at k = n)
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def _max_or_none(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return max(vals) if vals else None


def _mean_or_none(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return statistics.fmean(vals) if vals else None


def case_stats(case: Case, runs: list[dict[str, Any]], limit_m: float = LIMIT_M) -> dict[str, Any]:
    """Statistics of one case over its successful runs: settled max |x| (mean, median, p90 with linear
    interpolation, max) [m], P(settled max |x| > limit) with its Wilson 95 % interval, max line
    tension [kN], peak and mean system power [MW] (max of the peaks, mean of the means)."""
    import numpy as np

    ok = [r for r in runs if r.get("error") is None]
    mx = [r["settled_max_abs_x_m"] for r in ok]
    k = sum(1 for v in mx if v > limit_m)
    lo, hi = wilson(k, len(ok))
    return {
        "case": case.index,
        "scenario": case.name,
        "path": case.path,
        "system": case.system,
        "hs_m": case.hs_m,
        "tp_s": case.tp_s,
        "gamma": case.gamma,
        "amplitude_kn": case.amplitude_kn,
        "n_runs": len(ok),
        "n_failed": len(runs) - len(ok),
        "max_x_mean_m": statistics.fmean(mx) if mx else None,
        "max_x_median_m": float(np.median(mx)) if mx else None,
        "max_x_p90_m": float(np.percentile(mx, 90)) if mx else None,
        "max_x_max_m": max(mx) if mx else None,
        "rms_x_mean_m": statistics.fmean(r["settled_rms_x_m"] for r in ok) if ok else None,
        "limit_m": limit_m,
        "n_exceed": k,
        "p_exceed": k / len(ok) if ok else None,
        "p_exceed_lo": lo if ok else None,
        "p_exceed_hi": hi if ok else None,
        "max_line_tension_kn": _max_or_none([r["max_line_tension_kn"] for r in ok]),
        "peak_power_mw": _max_or_none([r["peak_power_mw"] for r in ok]),
        "mean_power_mw": _mean_or_none([r["mean_power_mw"] for r in ok]),
        "wall_mean_s": statistics.fmean(r["wall_s"] for r in runs) if runs else None,
        "overrides": list(case.overrides),
    }


# ----------------------------------------------------------------------------------------------
# Execution


def _jobs(cases: list[Case], seeds: int) -> list[tuple[Case, int]]:
    return [(c, s) for c in cases for s in range(1, seeds + 1)]


def _record(case: Case, seed: int, result: dict[str, Any]) -> dict[str, Any]:
    return {
        "case": case.index,
        "scenario": case.name,
        "system": case.system,
        "hs_m": case.hs_m,
        "tp_s": case.tp_s,
        "gamma": case.gamma,
        "seed": seed,
        **result,
    }


def _progress(it: Iterable[Any], total: int, quiet: bool) -> Iterator[Any]:
    from tqdm import tqdm

    return iter(
        tqdm(
            it,
            total=total,
            desc="campaign",
            unit="run",
            file=sys.stderr,
            mininterval=1.0,
            disable=quiet,
            dynamic_ncols=True,
        )
    )


def execute(
    cases: list[Case], seeds: int, workers: int = 2, scheduler: str | None = None, quiet: bool = False
) -> list[dict[str, Any]]:
    """Run every (case, seed): on a scheduler at `scheduler`, on a LocalCluster of `workers` processes
    (127.0.0.1, no dashboard), or here in this process when workers == 0 and no scheduler. Runs sorted."""
    jobs = _jobs(cases, seeds)
    runs: list[dict[str, Any]] = []
    if scheduler is None and workers == 0:
        for case, seed in _progress(jobs, len(jobs), quiet):
            runs.append(_record(case, seed, run_one(case.path, case.overrides + (f"seed={seed}",))))
        return runs
    from distributed import as_completed

    with _client(workers, scheduler) as client:
        futures = {
            client.submit(run_one, case.path, case.overrides + (f"seed={seed}",), pure=False): (case, seed)
            for case, seed in jobs
        }
        try:
            for fut in _progress(as_completed(futures), len(futures), quiet):
                case, seed = futures[fut]
                try:
                    result = fut.result()
                except Exception as e:  # noqa: BLE001 - a worker lost; the other runs go on
                    result = {"error": f"{type(e).__name__}: {e}", "wall_s": float("nan"), "pid": None}
                runs.append(_record(case, seed, result))
        except BaseException:
            client.cancel(list(futures))
            raise
    return sorted(runs, key=lambda r: (r["case"], r["seed"]))


class _client:
    """Context manager: a distributed Client on `scheduler`, or on a LocalCluster it starts and stops."""

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self.workers, self.scheduler = workers, scheduler
        self.cluster: Any = None
        self.client: Any = None

    def __enter__(self) -> Any:
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            # The scheduler serves HTTP whatever dashboard_address says (health, metrics; the dashboard
            # itself needs bokeh): on loopback, on a free port, not on 8787 of every interface.
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address=None,
            )
            self.client = Client(self.cluster)
        else:
            self.client = Client(self.scheduler)
        return self.client

    def __exit__(self, *exc: object) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def connected_threads(scheduler: str) -> int:
    """Worker threads a scheduler has right now (for the estimate)."""
    from distributed import Client

    with Client(scheduler) as client:
        return sum(client.nthreads().values())


# ----------------------------------------------------------------------------------------------
# Output

RUN_FIELDS = (
    "case",
    "scenario",
    "system",
    "hs_m",
    "tp_s",
    "gamma",
    "seed",
    "settled_max_abs_x_m",
    "settled_rms_x_m",
    "max_line_tension_kn",
    "peak_power_mw",
    "mean_power_mw",
    "wall_s",
    "pid",
    "error",
)
CASE_FIELDS = (
    "case",
    "scenario",
    "system",
    "hs_m",
    "tp_s",
    "gamma",
    "amplitude_kn",
    "n_runs",
    "n_failed",
    "max_x_mean_m",
    "max_x_median_m",
    "max_x_p90_m",
    "max_x_max_m",
    "rms_x_mean_m",
    "limit_m",
    "n_exceed",
    "p_exceed",
    "p_exceed_lo",
    "p_exceed_hi",
    "max_line_tension_kn",
    "peak_power_mw",
    "mean_power_mw",
    "wall_mean_s",
    "path",
)


def _finite(v: Any) -> Any:
    """NaN -> None, so campaign.json is strict JSON."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def write_csv(path: Path, rows: list[dict[str, Any]], fields: tuple[str, ...]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: "" if _finite(row.get(k)) is None else row.get(k) for k in fields})


def write_outputs(
    out: Path, meta: dict[str, Any], cases: list[dict[str, Any]], runs: list[dict[str, Any]]
) -> list[Path]:
    """DIR/campaign.json (settings, every case, every run), campaign.csv (cases), campaign_runs.csv (runs),
    and the two plots."""
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "campaign": meta,
        "cases": [{k: _finite(v) for k, v in c.items()} for c in cases],
        "runs": [{k: _finite(v) for k, v in r.items()} for r in runs],
    }
    files = [out / "campaign.json", out / "campaign.csv", out / "campaign_runs.csv"]
    files[0].write_text(json.dumps(doc, indent=1) + "\n")
    write_csv(files[1], cases, CASE_FIELDS)
    write_csv(files[2], runs, RUN_FIELDS)
    files += plot(out, cases, runs, meta.get("limit_m", LIMIT_M))
    return files


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else f"{v:{spec}}"


def format_table(cases: list[dict[str, Any]], limit_m: float = LIMIT_M) -> str:
    """One row per case: settled max |x| statistics [m], P(> limit) with its Wilson 95 % interval, peaks."""
    name_w = max([8] + [len(c["scenario"]) for c in cases])
    heads = (
        "Hs m",
        "Tp s",
        "gam",
        "n",
        "mean",
        "median",
        "p90",
        "max",
        f"P(>{limit_m:g})",
        "[95 % Wilson]",
        "line kN",
        "peak MW",
        "mean MW",
    )
    widths = (5, 5, 4, 4, 7, 7, 7, 7, 9, 14, 8, 8, 8)
    lines = [
        f"settled max |x| per run [m]; P = fraction of runs above {limit_m:g} m",
        f"{'scenario':<{name_w}s}" + "".join(f" {h:>{w}s}" for h, w in zip(heads, widths, strict=True)),
    ]
    for c in cases:
        ci = "-" if c["p_exceed"] is None else f"[{c['p_exceed_lo']:.2f}, {c['p_exceed_hi']:.2f}]"
        cells = (
            f"{c['hs_m']:g}",
            f"{c['tp_s']:g}",
            f"{c['gamma']:g}",
            str(c["n_runs"]),
            _fmt(c["max_x_mean_m"], ".3f"),
            _fmt(c["max_x_median_m"], ".3f"),
            _fmt(c["max_x_p90_m"], ".3f"),
            _fmt(c["max_x_max_m"], ".3f"),
            _fmt(c["p_exceed"], ".2f"),
            ci,
            _fmt(c["max_line_tension_kn"], ".0f"),
            _fmt(c["peak_power_mw"], ".1f"),
            _fmt(c["mean_power_mw"], ".2f"),
        )
        fail = f"  ({c['n_failed']} failed)" if c["n_failed"] else ""
        lines.append(
            f"{c['scenario']:<{name_w}s}" + "".join(f" {v:>{w}s}" for v, w in zip(cells, widths, strict=True)) + fail
        )
    return "\n".join(lines)


def plot(out: Path, cases: list[dict[str, Any]], runs: list[dict[str, Any]], limit_m: float = LIMIT_M) -> list[Path]:
    """campaign_max_motion.png (box + runs per case, limit line) and campaign_exceedance.png (P vs Hs)."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = _unique(c["scenario"] for c in cases)
    colours = {n: f"C{i % 10}" for i, n in enumerate(names)}
    by_case = {
        c["case"]: [r["settled_max_abs_x_m"] for r in runs if r["case"] == c["case"] and r.get("error") is None]
        for c in cases
    }
    fig, ax = plt.subplots(figsize=(9, 1.6 + 0.32 * len(cases)))
    rng = np.random.default_rng(0)  # jitter of the dots only
    for i, c in enumerate(cases):
        vals = by_case[c["case"]]
        if not vals:
            continue
        y = len(cases) - i
        b = ax.boxplot(
            [vals],
            positions=[y],
            orientation="horizontal",
            widths=0.6,
            whis=(0, 100),
            showfliers=False,
            patch_artist=True,
        )
        for patch in b["boxes"]:
            patch.set(facecolor=colours[c["scenario"]], alpha=0.35)
        ax.plot(vals, y + rng.uniform(-0.15, 0.15, len(vals)), ".", ms=3, color=colours[c["scenario"]])
    ax.axvline(limit_m, color="red", ls="--", lw=1.0, label=f"limit {limit_m:g} m")
    ax.set_yticks([len(cases) - i for i in range(len(cases))])
    ax.set_yticklabels(
        [f"{c['scenario']}  Hs {c['hs_m']:g}  Tp {c['tp_s']:g}  g {c['gamma']:g}" for c in cases], fontsize=7
    )
    ax.set_xlabel("settled max |relative motion| per run [m]")
    ax.set_xlim(left=0.0)
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Monte Carlo campaign: settled max |x| per case (box: quartiles, whiskers: min..max)", fontsize=9)
    fig.tight_layout()
    files = [out / "campaign_max_motion.png"]
    fig.savefig(files[0], dpi=110, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names) + 0.6, 3.8), sharey=True, squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        mine = [c for c in cases if c["scenario"] == name and c["p_exceed"] is not None]
        lines = _unique((c["tp_s"], c["gamma"]) for c in mine)
        span = (max(c["hs_m"] for c in mine) - min(c["hs_m"] for c in mine)) if mine else 0.0
        dodge = 0.012 * (span or 1.0)  # the lines side by side at each Hs, so the intervals do not hide each other
        for j, (tp, g) in enumerate(lines):
            line = sorted((c for c in mine if (c["tp_s"], c["gamma"]) == (tp, g)), key=lambda c: c["hs_m"])
            hs = [c["hs_m"] + (j - (len(lines) - 1) / 2) * dodge for c in line]
            p = np.array([c["p_exceed"] for c in line])
            err = np.array([p - [c["p_exceed_lo"] for c in line], [c["p_exceed_hi"] for c in line] - p])
            ax.errorbar(
                hs, p, yerr=err, marker="o", ms=4, capsize=3, lw=1.2, color=f"C{j % 10}", label=f"Tp {tp:g} s, g {g:g}"
            )
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("Hs [m]")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel(f"P(settled max |x| > {limit_m:g} m)\n(Wilson 95 % interval)")
    fig.tight_layout()
    files.append(out / "campaign_exceedance.png")
    fig.savefig(files[1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return files


# ----------------------------------------------------------------------------------------------
# The `hmr campaign` command


def main(args: argparse.Namespace) -> int:
    """Plan and validate everything, print the estimate, run, print the table, write DIR. 0: every run
    completed; 1: some failed (their errors are in campaign.json). Bad input raises ScenarioError (exit 2)."""
    scenarios = [Path(s) for s in args.scenario] or default_scenarios()
    if args.workers < 0:
        raise ScenarioError(f"--workers = {args.workers}: must be >= 0 (0: no Dask, in this process)")
    if not (args.limit > 0 and math.isfinite(args.limit)):
        raise ScenarioError(f"--limit = {args.limit}: must be a positive number of metres")
    cases = plan(scenarios, args.hs, args.tp, args.gamma, args.seeds, args.set or [])
    n_runs = len(cases) * args.seeds
    if args.scheduler:
        slots = connected_threads(args.scheduler)
        where = f"scheduler {args.scheduler} ({slots} worker thread(s) now)"
    elif args.workers == 0:
        slots, where = 1, "this process (no Dask)"
    else:
        slots, where = args.workers, f"a LocalCluster of {args.workers} worker process(es) on 127.0.0.1"
    cpu_s = sum(c.est_run_s for c in cases) * args.seeds
    est_s = cpu_s / max(1, min(slots, n_runs)) + (5.0 if args.workers or args.scheduler else 0.0)
    grid = (
        f"{len(_unique(c.path for c in cases))} scenario(s) x {len(_unique(args.hs))} Hs x "
        f"{len(_unique(args.tp))} Tp x {len(_unique(args.gamma))} gamma"
    )
    print(f"campaign: {len(cases)} cases ({grid}) x {args.seeds} seeds = {n_runs} runs on {where}")
    print(
        f"estimated {est_s / 60:.1f} min ({cpu_s / n_runs:.1f} s per run on average, from per-step costs measured "
        f"on the 2-core development machine)",
        flush=True,
    )
    t0 = time.perf_counter()
    try:
        runs = execute(cases, args.seeds, args.workers, args.scheduler, quiet=args.quiet)
    except KeyboardInterrupt:
        print("hmr campaign: interrupted; the runs were cancelled, nothing written", file=sys.stderr)
        return 130
    wall_s = time.perf_counter() - t0
    stats = [case_stats(c, [r for r in runs if r["case"] == c.index], args.limit) for c in cases]
    import dask

    meta = {
        "scenarios": [str(p) for p in _unique(c.path for c in cases)],
        "hs_m": list(args.hs),
        "tp_s": list(args.tp),
        "gamma": list(args.gamma),
        "seeds": list(range(1, args.seeds + 1)),
        "sets": list(args.set or []),
        "limit_m": args.limit,
        "workers": args.workers,
        "scheduler": args.scheduler,
        "n_runs": n_runs,
        "n_failed": sum(1 for r in runs if r.get("error") is not None),
        "wall_s": wall_s,
        "estimated_s": est_s,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(time.time() - wall_s)),
        "dask": dask.__version__,
    }
    print(format_table(stats, args.limit))
    files = write_outputs(Path(args.out), meta, stats, runs)
    busy = sum(r["wall_s"] for r in runs if r.get("wall_s") is not None and math.isfinite(r["wall_s"]))
    print(
        f"{n_runs} runs in {wall_s / 60:.1f} min wall ({busy / n_runs:.1f} s per run in the workers); estimate was "
        f"{est_s / 60:.1f} min"
    )
    for f in files:
        print(f"{'plot' if f.suffix == '.png' else 'file'}: {f}")
    if meta["n_failed"]:
        first = next(r for r in runs if r.get("error") is not None)
        print(
            f"hmr campaign: {meta['n_failed']} run(s) failed, e.g. case {first['case']} seed {first['seed']}: "
            f"{first['error']}",
            file=sys.stderr,
        )
        return 1
    return 0
