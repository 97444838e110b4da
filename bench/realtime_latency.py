"""Real-time latency of the complete line-tension system (numbers, not assertions): the graph in
--mode realtime on the wall clock, at each exchange rate, for --duration seconds, through `hmr run`.
From each run's summary (hmr_runtime.timing, measured by the plant on one clock): the latency from
the plant publishing a step's state to each valve's state for that step coming back (sensor sample ->
estimator -> allocator -> actuator controller -> valve), p50 / p99 / max; to each valve command
(the actuator controllers' answers: sensor sample -> valve command, the issue's measure), the worst
actuator's; the answers later than a
step; the steps that missed their deadline; and the node with the most processing of its own
(p99 of its callback's start -> its output).

    .venv/bin/python bench/realtime_latency.py                    # 600 s at 20 and at 50 Hz
    .venv/bin/python bench/realtime_latency.py --duration 60 --rates 20

Writes bench/out/realtime_latency.json. A run that misses more deadlines than the scenario allows
exits 4 from `hmr run`; here that is a measurement, printed, not a failure."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "ros_ws" / "scenarios" / "closed_loop_beyond_lee_hydraulic.yaml"


def run(rate: float, duration: float, out: Path) -> dict:
    bag = out / f"rt_{rate:g}hz"
    cmd = [
        sys.executable, "-m", "hmr.cli", "run", str(SCENARIO), "--mode", "realtime", "--bag", str(bag),
        "--overwrite", "--quiet",
        "--set", f"exchange_rate_hz={rate:g}", "--set", f"duration_s={duration:g}",
        "--set", "realtime.max_missed_fraction=1",  # (measured here, not judged)
    ]  # fmt: skip
    t0 = time.monotonic()
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, start_new_session=True)
    wall = time.monotonic() - t0
    summary = bag / "summary.json"
    if not summary.is_file():
        raise SystemExit(f"{rate:g} Hz: no summary (exit {p.returncode}):\n{p.stderr[-2000:]}")
    rt = json.loads(summary.read_text())["realtime"]
    procs = {n: d for n, d in rt["processing_ms"].items() if d.get("n")}
    worst = max(procs.items(), key=lambda kv: kv[1]["p99"])
    return {
        "rate_hz": rate,
        "duration_s": duration,
        "wall_s": round(wall, 1),
        "exit": p.returncode,
        "steps": rt["steps"],
        "missed_steps": rt["missed_steps"],
        "missed_fraction": rt["missed_fraction"],
        "late_inputs": rt["late_inputs"],
        "overruns": rt["overruns"],
        "state_to_valve_ms": rt["input_latency_ms"],
        # sensor sample -> valve command: each actuator controller's answer (its valve command)
        "sample_to_command_ms": max(
            (d for n, d in rt["latency_ms"].items() if n.startswith("actuator_") and d.get("n")),
            key=lambda d: d["p99"],
            default={"n": 0, "p50": float("nan"), "p99": float("nan"), "max": float("nan")},
        ),
        "most_processing": {"node": worst[0], **worst[1]},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="sim (= wall) seconds per run")
    ap.add_argument("--rates", type=float, nargs="+", default=[20.0, 50.0], help="exchange rates [Hz]")
    args = ap.parse_args()
    out_dir = REPO / "bench" / "out"
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="hmr-rt-") as tmp:
        for rate in args.rates:
            print(f"running {SCENARIO.name} in real time at {rate:g} Hz for {args.duration:g} s ...", flush=True)
            rows.append(run(rate, args.duration, Path(tmp)))
    head = f"{'rate':>6} {'steps':>7} {'missed':>8} {'state -> valve latency [ms]':>30} {'> 1 step':>9}"
    print(f"\n{head}  {'sample -> valve command [ms]':>30}  most processing (p99)")
    for r in rows:
        d = r["state_to_valve_ms"]
        c = r["sample_to_command_ms"]
        s = r["most_processing"]
        print(
            f"{r['rate_hz']:>4g}Hz {r['steps']:>7} {100 * r['missed_fraction']:>7.2f}% "
            f"  p50 {d['p50']:>6.2f}  p99 {d['p99']:>7.2f}  max {d['max']:>7.1f} {d['over_deadline']:>9}  "
            f"  p50 {c['p50']:>6.2f}  p99 {c['p99']:>7.2f}  max {c['max']:>7.1f}  "
            f"{s['node']} {s['p99']:.2f} ms"
        )
    (out_dir / "realtime_latency.json").write_text(json.dumps(rows, indent=1))
    print(f"\nwritten: {out_dir / 'realtime_latency.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
