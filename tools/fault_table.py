"""The sensor-fault table of docs/faults.md, measured: each kind injected at 20 s into the standard
system's sway run (40 s, in process, lockstep), and what the Kalman estimator's innovation gate
(NIS > estimator.gate_nis) makes of it - when it first refuses a sample after the fault starts, and
how many it refuses in all (after estimator.gate_max_consecutive refusals in a row it takes the
next sample as a real jump).

And the valve faults: each injected into actuator front_1's valve for 5 s from 20 s in the
idealised line-tension system's surge run (40 s): the motion it costs, what the line does, the gap
between command and opening, and when the line tension supervisor fails safe on it (docs/supervisor.md:
every valve then closes and holds, the allocator holds the pretension).

    python tools/fault_table.py        # prints both markdown tables (about 2 minutes)"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from hmr import inprocess, scenario  # noqa: E402
from hmr_runtime import topics as T  # noqa: E402
from hmr_runtime.node import stamp_ns  # noqa: E402

SCENARIO = REPO / "ros_ws" / "scenarios" / "standard_sway.yaml"
SHORT = ["duration_s=40", "summary.settle_after_s=15", "excitation.ramp_s=5"]
T0 = 20.0
CASES = [
    ("position_dropout", "{kind: position_dropout, t_s: 20, duration_s: 5}"),
    ("position_freeze", "{kind: position_freeze, t_s: 20, duration_s: 5}"),
    ("position_bias 0.05 m", "{kind: position_bias, t_s: 20, duration_s: 5, offset_m: 0.05}"),
    ("position_drift 0.05 m/s", "{kind: position_drift, t_s: 20, duration_s: 5, rate_m_s: 0.05}"),
    ("position_noise_burst 0.05 m", "{kind: position_noise_burst, t_s: 20, duration_s: 5, sigma_m: 0.05}"),
    (
        "position_outliers 0.5 m, p 0.3",
        "{kind: position_outliers, t_s: 20, duration_s: 5, magnitude_m: 0.5, probability: 0.3}",
    ),
]


def main() -> int:
    print(
        "| fault (5 s from t = 20 s) | samples the healthy sensor gives | samples given | refused by the gate "
        "| first refusal after the start | taken although faulty |"
    )
    print("|---|---|---|---|---|---|")
    clean = {
        stamp_ns(m.header.stamp): m for m in inprocess.run_graph(scenario.load(SCENARIO, SHORT))[T.MEAS_POSITION.name]
    }
    for label, fault in CASES:
        sent = inprocess.run_graph(scenario.load(SCENARIO, [*SHORT, f"faults=[{fault}]"]))
        meas = {stamp_ns(m.header.stamp): m for m in sent[T.MEAS_POSITION.name]}
        est = {stamp_ns(m.header.stamp): m for m in sent[T.ESTIMATOR_STATE.name]}
        window = [ns for ns in sorted(meas) if T0 <= ns / 1e9 < T0 + 5.0]  # (every exchange step in it)
        healthy = [ns for ns in window if clean[ns].valid]
        given = [ns for ns in window if meas[ns].valid]
        refused = [ns for ns in window if est[ns].measurement_rejected]
        faulty = [
            ns for ns in given if est[ns].measurement_used and (not clean[ns].valid or meas[ns].y_m != clean[ns].y_m)
        ]
        first = f"{refused[0] / 1e9 - T0:.1f} s" if refused else "never"
        print(f"| {label} | {len(healthy)} | {len(given)} | {len(refused)} | {first} | {len(faulty)} |")
    valve_table()
    return 0


SURGE = REPO / "ros_ws" / "scenarios" / "line_tension_ideal_surge.yaml"
VALVE_CASES = [
    ("valve_stuck", "{kind: valve_stuck, t_s: 20, duration_s: 5, target: front_1}"),
    ("valve_slow x10", "{kind: valve_slow, t_s: 20, duration_s: 5, target: front_1, factor: 10}"),
    ("valve_saturated 0.1", "{kind: valve_saturated, t_s: 20, duration_s: 5, target: front_1, limit: 0.1}"),
]


def valve_table() -> None:
    import numpy as np

    print()
    print("| fault (front_1's valve, 5 s from t = 20 s) | max abs x, 20 .. 30 s: clean -> faulted | "
          "front_1's tension min, 20 .. 30 s: clean -> faulted | front_1 under 10 kN | "
          "max abs(command - opening), 20 .. 25 s: clean -> faulted | supervisor fail-safe |")  # fmt: skip
    print("|---|---|---|---|---|---|")

    def figures(sets: list[str]) -> tuple[float, float, float, float, str]:
        sc = scenario.load(SURGE, sets)
        r = inprocess.run(sc)
        j = sc.actuator_ids.index("front_1")
        w = (r.t_s >= 20.0) & (r.t_s < 30.0)
        sent = inprocess.run_graph(sc)
        v = [(stamp_ns(m.header.stamp) / 1e9, m.command - m.opening) for m in sent[T.valve_state("front_1").name]]
        failed = [
            (stamp_ns(m.header.stamp) / 1e9, m.status[0].message)
            for m in sent[T.SUPERVISOR_STATUS.name]
            if m.status[0].message.startswith("fail_safe")
        ]
        fs = f"{failed[0][0] - 20.0:.2f} s after the start: {failed[0][1].split(': ', 1)[1]}" if failed else "none"
        return (
            float(np.max(np.abs(r.x_m[w]))),
            float(np.min(r.tensions_n[w, j])) / 1e3,
            float(np.sum(r.tensions_n[w, j] < 10e3)) * sc.dt_s,  # (the stand-in's slack band: 10 kN)
            max(abs(d) for t, d in v if 20.0 <= t < 25.0),
            fs,
        )

    x0, t0, s0, d0, f0 = figures(SHORT)
    print(f"| (none) | {x0:.3f} m | {t0:.1f} kN | {s0:.2f} s | {d0:.3f} | {f0} |")
    for label, fault in VALVE_CASES:
        x1, t1, s1, d1, f1 = figures([*SHORT, f"faults=[{fault}]"])
        print(
            f"| {label} | {x0:.3f} -> {x1:.3f} m | {t0:.1f} -> {t1:.1f} kN | {s0:.2f} -> {s1:.2f} s "
            f"| {d0:.3f} -> {d1:.3f} | {f1} |"
        )


if __name__ == "__main__":
    sys.exit(main())
