"""Lockstep performance, measured in one run on this machine (numbers, not assertions):

1. real-time factor of the stepping phase for the standard graph (4 processes), the full
   line_tension_ideal graph (13 processes) and the complete system with the physical actuators
   (closed_loop_*, 13 processes, 20 Hz), from the plant's own progress line;
2. DDS hop latency: median round trip / 2 between two processes (same QoS and executor);
3. a ring of as many processes as a step's chain of hops, relaying one message per step (the
   same hops, no physics): the graph's step rate as a fraction of what rclpy allows here;
4. each graph on the project's lean loop and on rclpy's SingleThreadedExecutor (HMR_EXECUTOR),
   and the ratio of their step rates, measured one after the other in this run;
5. the ratio of the achieved step rate to the limit a step's chain of hops implies
   (1 / (hop latency x chain depth)): how close the graph runs to its latency bound.

    make bench        (writes bench/out/bench.json)"""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from hmr import graph, scenario  # noqa: E402
from hmr_runtime.dds import DomainLease, ros_environment  # noqa: E402
from hmr_runtime.node import EXECUTORS  # noqa: E402


def depth_of(name: str) -> int:
    """Hops of one step of this scenario's graph (hmr.graph.chain_depth)."""
    return graph.chain_depth(graph.node_specs(scenario.load(REPO / "ros_ws" / "scenarios" / name)))


# The complete system (issue 8: the four physical actuators with Lee's PID or the controller beyond
# Lee, 20 Hz, 13 processes): target at least 3x faster than real time on 2 cores.
COMPLETE_SYSTEM = (
    "closed_loop_lee_hydraulic.yaml",
    "closed_loop_beyond_lee_hydraulic.yaml",
    "closed_loop_lee_pneumatic.yaml",
    "closed_loop_beyond_lee_pneumatic.yaml",
)


def hop_latency_us(n: int = 2000) -> dict:
    lease = DomainLease()
    env = ros_environment(lease.domain_id)
    echo = subprocess.Popen(
        [sys.executable, str(REPO / "bench" / "pingpong.py"), "echo"], env=env, start_new_session=True
    )
    try:
        out = subprocess.run(
            [sys.executable, str(REPO / "bench" / "pingpong.py"), "ping", str(n)],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        ).stdout
    finally:
        os.killpg(echo.pid, signal.SIGINT)
        try:
            echo.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(echo.pid, signal.SIGKILL)
        lease.release()
    rtt = json.loads(out)["rtt_us"]
    return {
        "round_trips": len(rtt),
        "rtt_median_us": statistics.median(rtt),
        "hop_median_us": statistics.median(rtt) / 2,
        "rtt_p90_us": sorted(rtt)[int(0.9 * len(rtt))],
    }


def ring_steps_per_s(hops: int, executor: str, steps: int = 2000) -> float:
    """A ring of `hops` processes relaying one message per step (bench/ring.py): the same hops as a
    lockstep step of the 13-process graph, no physics, no recorder."""
    lease = DomainLease()
    env = {**ros_environment(lease.domain_id), "HMR_EXECUTOR": executor}
    script = str(REPO / "bench" / "ring.py")
    nodes = [
        subprocess.Popen([sys.executable, script, "node", str(i), str(hops)], env=env, start_new_session=True)
        for i in range(1, hops)
    ]
    try:
        out = subprocess.run(
            [sys.executable, script, "lead", str(hops), str(steps)],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        ).stdout
    finally:
        for p in nodes:
            os.killpg(p.pid, signal.SIGINT)
        for p in nodes:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        lease.release()
    return float(json.loads(out.strip().splitlines()[-1])["steps_per_s"])


def lockstep_run(scenario: str, duration_s: float, executor: str = "lean") -> dict:
    env = {**os.environ, "HMR_EXECUTOR": executor}
    with tempfile.TemporaryDirectory() as d:
        bag = Path(d) / "bag"
        t0 = time.monotonic()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "hmr.cli",
                "run",
                str(REPO / "ros_ws" / "scenarios" / scenario),
                "--bag",
                str(bag),
                "--quiet",
                "--set",
                f"duration_s={duration_s}",
                "--set",
                f"summary.settle_after_s={duration_s / 2}",
                "--set",
                f"excitation.ramp_s={min(60.0, duration_s / 4)}",
            ],
            cwd=REPO,
            env=env,
            check=True,
            capture_output=True,
            timeout=1800,
        )
        wall = time.monotonic() - t0
        summary = json.loads((bag / "summary.json").read_text())
        progress = [
            line for line in (bag / "logs" / "plant.log").read_text().splitlines() if line.startswith("PROGRESS")
        ]
        kv = dict(item.split("=", 1) for item in progress[-1].split()[1:])
        start = [line for line in (bag / "logs" / "plant.log").read_text().splitlines() if line.startswith("START")][0]
        stepping_rtf = float(kv["rtf"])
        rate = 1.0 / (duration_s / summary["steps"])
        return {
            "scenario": scenario,
            "executor": executor,
            "system": summary["system"],
            "processes": len(json.loads((bag / "pids.json").read_text())),
            "duration_s": duration_s,
            "steps": summary["steps"],
            "exchange_rate_hz": rate,
            "stepping_real_time_factor": stepping_rtf,
            "steps_per_s": stepping_rtf * rate,
            "startup_s": float(start.split("startup_s=")[1]),
            "total_wall_s": round(wall, 1),
            "recording_complete": summary["recording"]["complete"],
        }


def main() -> None:
    out_dir = REPO / "bench" / "out"
    out_dir.mkdir(parents=True, exist_ok=True)
    print("measuring DDS hop latency (2,000 round trips) ...", flush=True)
    hop = hop_latency_us()
    print(
        f"  round trip median {hop['rtt_median_us']:.0f} us (p90 {hop['rtt_p90_us']:.0f} us) -> hop "
        f"{hop['hop_median_us']:.0f} us"
    )
    cases = [("standard_surge.yaml", 60.0), ("line_tension_ideal_surge.yaml", 60.0)] + [
        (c, 120.0) for c in COMPLETE_SYSTEM
    ]
    ring = {}
    for executor in EXECUTORS:
        for depth in sorted({depth_of(c) for c, _ in cases}):
            print(f"ring of {depth} processes, one message per step, executor {executor} ...", flush=True)
            ring[(executor, depth)] = ring_steps_per_s(depth, executor)
            print(f"  {ring[(executor, depth)]:.0f} steps/s", flush=True)
    runs = []
    only = sys.argv[1:]
    for scen, dur in cases:
        if only and not any(o in scen for o in only):
            continue
        by_executor = {}
        for executor in EXECUTORS:
            print(f"lockstep run {scen}, {dur:.0f} s sim, executor {executor} ...", flush=True)
            r = lockstep_run(scen, dur, executor)
            depth = depth_of(scen)
            r["chain_depth_hops"] = depth
            r["latency_bound_steps_per_s"] = 1e6 / (hop["hop_median_us"] * depth)
            r["achieved_over_bound"] = r["steps_per_s"] / r["latency_bound_steps_per_s"]
            r["ring_steps_per_s"] = ring[(executor, depth)]
            r["graph_over_ring"] = r["steps_per_s"] / r["ring_steps_per_s"]
            runs.append(r)
            by_executor[executor] = r
            print(
                f"  {r['processes']} processes, {r['exchange_rate_hz']:.0f} Hz exchange: {r['steps_per_s']:.0f} "
                "steps/s, "
                f"real-time factor {r['stepping_real_time_factor']:.1f} (stepping), start-up {r['startup_s']:.1f} s; "
                f"latency bound {r['latency_bound_steps_per_s']:.0f} steps/s ({depth} hops x "
                f"{hop['hop_median_us']:.0f} us) -> "
                f"achieved/bound {r['achieved_over_bound']:.2f}; graph / ring of {depth}: {r['graph_over_ring']:.2f}"
            )
        ratio = by_executor["lean"]["steps_per_s"] / by_executor["rclpy"]["steps_per_s"]
        by_executor["lean"]["lean_over_rclpy_executor"] = ratio
        print(f"  lean loop / rclpy SingleThreadedExecutor: {ratio:.2f}x the step rate", flush=True)
    result = {
        "machine": {"cpus": os.cpu_count()},
        "hop_latency": hop,
        "ring": [{"executor": e, "hops": d, "steps_per_s": v} for (e, d), v in ring.items()],
        "lockstep": runs,
    }
    (out_dir / "bench.json").write_text(json.dumps(result, indent=1))
    print(f"written {out_dir / 'bench.json'}")


if __name__ == "__main__":
    main()
