"""What a run did, from its bag: relative motion over the settled part, loads, recording check."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from hmr_runtime import topics as T
from hmr_runtime.node import message_type, stamp_ns

from .recorder.bag import BagError, check_readable, read_raw, topic_counts
from .scenario import Scenario

LIMIT_M = 0.15  # thesis 2.6: half a cribbing beam


def series(bag_dir: str | Path, topic: str, fields: dict[str, Any]) -> dict[str, np.ndarray]:
    """Decode one topic of a bag into arrays: t_s (header/clock stamp) and one array per field,
    each given as a function of the message."""
    cols: dict[str, list[float]] = {"t_s": [], **{k: [] for k in fields}}
    cls: type | None = None
    for m in read_raw(bag_dir, {topic}):
        try:
            cls = cls or message_type(m.type)
            msg: Any = deserialize_message(m.data, cls)
        except Exception as e:  # noqa: BLE001 - a payload that is not its schema's
            raise BagError(f"{bag_dir}: a message on {topic} cannot be decoded as {m.type} ({e})") from None
        cols["t_s"].append(stamp_ns(msg.header.stamp) / 1e9)
        for k, f in fields.items():
            cols[k].append(f(msg))
    return {k: np.asarray(v, dtype=float) for k, v in cols.items()}


def harmonic_amplitude(t: np.ndarray, x: np.ndarray, omega: float) -> float:
    """Amplitude of the component of x at omega (least-squares fit of sin, cos and a mean): the
    steady-state response, free of the lightly damped natural-mode transient (SPEC 2)."""
    a = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(a, x, rcond=None)
    return float(np.hypot(c[0], c[1]))


def check_matches(bag_dir: str | Path, sc: Scenario) -> None:
    """The bag is readable and was recorded from sc's graph: every data topic sc's nodes publish
    has messages in it (BagError otherwise: a bag cut off, or another run's scenario.yaml)."""
    from .graph import node_specs

    check_readable(bag_dir)
    counts = topic_counts(bag_dir)
    # (the stepper's reports are not asked for: older bags have none)
    want = {t.name for s in node_specs(sc) for t in s.publishes} - {T.LOCKSTEP_FAULT.name, T.LOCKSTEP_PROGRESS.name}
    missing = sorted(t for t in want if not counts.get(t))
    if missing:
        raise BagError(
            f"{bag_dir}: no messages on {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}, which the "
            f"graph of its scenario.yaml (system {sc['system']}) publishes: "
            "another run's scenario, a bag cut off, or a run that stopped before they were published"
        )


def compute(
    bag_dir: str | Path, sc: Scenario, *, wall_s: float | None = None, stats_dir: Path | None = None
) -> dict[str, Any]:
    sway = sc["axis"] == "sway"
    pos = (lambda m: m.pose.pose.position.y) if sway else (lambda m: m.pose.pose.position.x)
    rm = series(bag_dir, T.RELATIVE_MOTION.name, {"x": pos})
    t, x = rm["t_s"], rm["x"]
    if not len(t):
        raise BagError(
            f"{bag_dir}: nothing recorded to summarise - no message on {T.RELATIVE_MOTION.name} (a run stopped "
            "before its first step)"
        )
    settle = sc["summary.settle_after_s"]
    w = t >= settle
    out: dict[str, Any] = {
        "scenario": sc.name,
        "system": sc["system"],
        "axis": sc["axis"],
        "mode": sc["mode"],
        "seed": sc["seed"],
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "steps": int(len(t)),
        "settled_window_s": [settle, float(t[-1]) if len(t) else settle],
        "settled_max_abs_m": float(np.max(np.abs(x[w]))) if w.any() else None,
        "settled_rms_m": float(np.sqrt(np.mean(x[w] ** 2))) if w.any() else None,
        "overall_max_abs_m": float(np.max(np.abs(x))) if len(x) else None,
        "limit_m": LIMIT_M,
    }
    out["within_limit"] = out["settled_max_abs_m"] is not None and out["settled_max_abs_m"] <= LIMIT_M
    if sc.tracking:  # the cargo was moved along a given motion: nothing to judge against the limit
        out["tracking"] = sc["tracking.demand"]
        out["within_limit"] = None
    if sc["excitation.type"] == "regular" and w.any():
        omega = sc["excitation.frequency_rad_s"]
        out["settled_amplitude_at_excitation_m"] = harmonic_amplitude(t[w], x[w], omega)
    lines = series(
        bag_dir,
        T.LINE_STATES.name,
        {"min_standard": lambda m: min(ln.tension_n for ln in m.lines if ln.name.startswith("standard"))},
    )
    out["standard_lines_min_tension_kn"] = float(lines["min_standard"].min() / 1e3) if len(lines["t_s"]) else None
    out["standard_lines_went_slack"] = bool(len(lines["t_s"]) and lines["min_standard"].min() <= 0.0)
    if sc.actuator_ids:
        sp = series(
            bag_dir,
            T.SETPOINTS.name,
            {
                "fd": lambda m: m.force_demand_n,
                "fa": lambda m: m.force_allocated_n,
                "sat": lambda m: float(m.saturated),
            },
        )
        ws = sp["t_s"] >= settle
        act = {}
        ids = sc.actuator_ids
        ast = series(
            bag_dir, T.ACTUATOR_STATES.name, {a: (lambda m, i=i: m.actuators[i].tension_n) for i, a in enumerate(ids)}
        )
        wa = ast["t_s"] >= settle
        for a in ids:
            act[a] = {
                "max_tension_kn": float(ast[a].max() / 1e3),
                "min_tension_kn": float(ast[a].min() / 1e3),
                "settled_max_tension_kn": float(ast[a][wa].max() / 1e3) if wa.any() else None,
            }
        out["actuators"] = act
        out["controller"] = {
            "settled_max_force_demand_kn": float(np.abs(sp["fd"][ws]).max() / 1e3) if ws.any() else None,
            "settled_max_force_allocated_kn": float(np.abs(sp["fa"][ws]).max() / 1e3) if ws.any() else None,
            "settled_saturated_fraction": float(sp["sat"][ws].mean()) if ws.any() else None,
        }
    sc.system.summarize(Path(bag_dir), sc, out, t, x)  # the system's own keys (hmr/systems/)
    contract_keys(out, sc)
    if sc.system.judges_estimator(sc):
        out["estimator"] = estimator_health(bag_dir, settle)
    if wall_s is not None:
        out["wall_s"] = round(wall_s, 2)
        out["real_time_factor"] = round(out["duration_s"] / wall_s, 2) if wall_s > 0 else None
    out["recording"] = recording_check(bag_dir, stats_dir)
    if sc["mode"] == "realtime":
        out["realtime"] = realtime_check(sc, stats_dir)
    return out


def realtime_text(rt: dict[str, Any]) -> str:
    """What a real-time run missed, in words (the summary's line; the launcher's reason for exit 4)."""
    return (
        f"{rt['missed_steps']} of {rt['steps']} steps missed their deadline ({100 * rt['missed_fraction']:.1f} %, "
        f"allowed {100 * rt['max_missed_fraction']:.1f} % by realtime.max_missed_fraction): {rt['late_inputs']} "
        f"inputs late, {rt['lost_inputs']} never arrived, the plant behind at {rt['overruns']} deadlines"
        + (f"; steps dropped incomplete: {rt['incomplete_steps']}" if rt.get("incomplete_steps") else "")
    )


def latency_text(rt: dict[str, Any]) -> str:
    """The loop's latency in words: state published -> valve state back, and the node with the most
    processing of its own (its callback's start -> its output)."""
    d = rt["input_latency_ms"]
    text = (
        f"state -> valve p50 {d['p50']:.2f} ms, p99 {d['p99']:.2f} ms, max {d['max']:.2f} ms over {d['n']} "
        f"answers ({d['over_deadline']} later than a step of {1e3 * rt['period_s']:.0f} ms)"
    )
    procs = {n: p for n, p in rt.get("processing_ms", {}).items() if p.get("n")}
    if procs:
        node, p = max(procs.items(), key=lambda kv: kv[1]["p99"])
        text += f"; most processing: {node}, p99 {p['p99']:.2f} ms"
    return text


def realtime_check(sc: Scenario, stats_dir: Path | None, owner: str = "plant") -> dict[str, Any]:
    """Did a real-time run hold its deadlines? From the clock owner's end-of-run counts (stats/plant.json):
    steps that missed (an input not in by the step's deadline, or the plant itself behind), late and
    lost inputs; held when the missed share is within realtime.max_missed_fraction."""
    limit = float(sc["realtime.max_missed_fraction"])
    path = stats_dir / f"{owner}.json" if stats_dir is not None else None
    rt = json.loads(path.read_text()).get("realtime") if path is not None and path.is_file() else None
    if rt is None:  # (the plant wrote no counts: killed, or a bag from before they existed)
        return {"held": None, "max_missed_fraction": limit}
    steps = max(int(rt["steps"]), 1)
    fraction = int(rt["missed_steps"]) / steps
    incomplete = {}  # node -> steps it dropped for want of an input (a message lost between two nodes)
    processing = {}  # node -> its own processing time per output (hmr_runtime.timing)
    for f in sorted(stats_dir.glob("*.json")) if stats_dir is not None else []:
        st = json.loads(f.read_text())
        if st.get("incomplete_steps"):
            incomplete[st["node"]] = int(st["incomplete_steps"])
        if st.get("timing"):
            processing[st["node"]] = st["timing"]["processing_ms"]
    return {
        **rt,
        "period_s": sc.dt_s,
        "processing_ms": processing,
        "incomplete_steps": incomplete,
        "missed_fraction": fraction,
        "max_missed_fraction": limit,
        "held": fraction <= limit,
    }


SWL_PER_LINE_KN = 2000.0  # safe working load of one Dyneema line (thesis 5.5)
INSTALLED_POWER_MW = 28.5  # the HTV's installed power (thesis 2.6)
LINE_FLOOR_KN = 10.0  # the least tension a line keeps: the thesis's F_min "instantly kept at 10 kN" (5.5)


def contract_keys(out: dict[str, Any], sc: Scenario) -> None:
    """The issue-8 summary-key contract at the top level: the settled surge, the actuated lines'
    extremes per line over the whole run (against the 2,000 kN SWL and the 10 kN floor), the
    system's peak and mean power (whole run) against the installed 28.5 MW (None where the system
    has no such thing)."""
    out["settled_max_abs_surge_m"] = out["settled_max_abs_m"] if sc["axis"] == "surge" else None
    acts = out.get("actuators") or {}
    lines = sc.system.lines_per_actuator(sc)
    out["max_line_tension_kn"] = max((a["max_tension_kn"] for a in acts.values()), default=None)
    out["min_line_tension_kn"] = min((a["min_tension_kn"] for a in acts.values()), default=None)
    if acts:
        out["max_line_tension_kn"] /= lines
        out["min_line_tension_kn"] /= lines
        out["line_swl_exceeded"] = out["max_line_tension_kn"] > SWL_PER_LINE_KN
        out["line_went_slack"] = out["min_line_tension_kn"] <= 0.0
        out["line_below_floor"] = out["min_line_tension_kn"] < LINE_FLOOR_KN
    y = out.get("actuator_system")
    out["system_peak_power_mw"] = y["peak_power_mw"] if y else None
    out["system_mean_power_mw"] = y["mean_power_mw"] if y else None
    # The thesis's power basis, supply pressure x supply flow, for either medium (for oil the same
    # as the above; for nitrogen 1 / ln(p_s / p_r) of the compression work): its ~17 MW / 0.55 MW
    # are of the pneumatic complete system on this basis.
    out["system_peak_pq_power_mw"] = y["peak_pq_power_mw"] if y else None
    out["system_mean_pq_power_mw"] = y["mean_pq_power_mw"] if y else None
    out["installed_power_mw"] = INSTALLED_POWER_MW
    # What the HTV must supply: the actuators' draw, or with a pressure bank its pump (the bank
    # buffers the peaks); None where the system has no power model.
    if not y:
        out["installed_power_basis"], out["installed_power_exceeded"] = None, None
    elif sc["bank.volume_m3"] > 0:
        out["installed_power_basis"] = "bank pump"
        out["installed_power_exceeded"] = sc["bank.pump_power_mw"] > INSTALLED_POWER_MW
    else:
        out["installed_power_basis"] = "actuators' peak draw"
        out["installed_power_exceeded"] = y["peak_power_mw"] > INSTALLED_POWER_MW


def estimator_health(bag_dir: str | Path, settle_s: float) -> dict[str, Any]:
    """The Kalman filter's consistency from /estimator/state: mean NIS over the settled samples with
    its chi-square 95 % band (a consistent filter's mean NIS of N samples lies in it 95 % of the
    time), the samples used and the outliers rejected by the gate."""
    from scipy.stats import chi2

    st = series(
        bag_dir,
        T.ESTIMATOR_STATE.name,
        {"nis": lambda m: m.nis, "used": lambda m: float(m.measurement_used), "rej": lambda m: float(m.rejected_count)},
    )
    if not len(st["t_s"]):
        return {"samples": 0}
    w = (st["t_s"] >= settle_s) & (st["used"] > 0)
    nis = st["nis"][w]
    n = int(len(nis))
    out: dict[str, Any] = {
        "samples": n,
        "rejected_outliers": int(st["rej"][-1]),
        "nis_mean": float(nis.mean()) if n else None,
    }
    if n:
        out["nis_band_95"] = [float(chi2.ppf(0.025, n) / n), float(chi2.ppf(0.975, n) / n)]
        out["nis_consistent"] = bool(out["nis_band_95"][0] <= out["nis_mean"] <= out["nis_band_95"][1])
    return out


def actuator_metrics(
    t: np.ndarray,
    setpoint_n: np.ndarray,
    tension_n: np.ndarray,
    stroke_m: np.ndarray,
    flow_m3_s: np.ndarray,
    power_w: np.ndarray,
    supply_pa: np.ndarray,
    settle_s: float,
    *,
    energy_j: np.ndarray | None = None,
    lines: int = 2,
    annulus_area_m2: float = 0.0,
    stroke_limit_m: float = 0.0,
) -> dict[str, Any]:
    """The summary-key contract of one of the thesis's cylinders (issue 4): tension error against
    the setpoint (settled window; also on the falling and rising halves of the setpoint), stroke,
    flow, power (supply pressure x supply flow) and energy over the whole run, the lowest supply
    pressure; and whether the demand could be met: the supply never fell below the pressure the
    largest setpoint needs ((T / A2) + 1 bar), and the rod never reached an end of its stroke. The
    line load is checked against the safe working load. The bag's summary and the in-process
    tension-tracking study both use it."""
    w = t >= settle_s
    e = setpoint_n - tension_n
    slope = np.gradient(setpoint_n) if len(setpoint_n) > 1 else np.zeros_like(setpoint_n)
    falling, rising = w & (slope < 0), w & (slope > 0)

    def rms(sel: np.ndarray) -> float | None:
        return float(np.sqrt(np.mean(e[sel] ** 2)) / 1e3) if sel.any() else None

    out: dict[str, Any] = {
        "tension_error_rms_kn": rms(w),
        "tension_error_max_kn": float(np.abs(e[w]).max() / 1e3) if w.any() else None,
        "tension_error_rms_falling_kn": rms(falling),
        "tension_error_rms_rising_kn": rms(rising),
        "piston_stroke_m": float(stroke_m.max() - stroke_m.min()),
        "peak_flow_m3_s": float(flow_m3_s.max()),
        "mean_flow_m3_s": float(np.maximum(flow_m3_s, 0.0).mean()),
        "peak_power_mw": float(power_w.max() / 1e6),
        "mean_power_mw": float(power_w.mean() / 1e6),
        "min_supply_pressure_bar": float(supply_pa.min() / 1e5),
        "max_line_tension_kn": float(tension_n.max() / 1e3 / lines),
        "line_swl_exceeded": bool(tension_n.max() / 1e3 / lines > SWL_PER_LINE_KN),
    }
    if energy_j is not None and len(energy_j):
        out["energy_mj"] = float(energy_j[-1] / 1e6)
    if annulus_area_m2 > 0:
        needed = 1e5 + float(setpoint_n.max()) / annulus_area_m2
        out["needed_supply_pressure_bar"] = needed / 1e5
        out["supply_sufficient"] = bool(supply_pa.min() >= needed)
        out["stroke_limited"] = bool(stroke_limit_m > 0 and (stroke_m.min() <= 0.0 or stroke_m.max() >= stroke_limit_m))
        out["demand_met"] = out["supply_sufficient"] and not out["stroke_limited"]
    return out


def physical_actuators(
    bag_dir: str | Path, sc: Scenario, act: dict[str, Any], settle: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """actuator_metrics per actuator from the bag, and for the system (flows and powers summed)."""
    ids = sc.actuator_ids
    fields: dict[str, Any] = {}
    for i, a in enumerate(ids):
        fields[f"T_{a}"] = lambda m, i=i: m.actuators[i].tension_n
        fields[f"r_{a}"] = lambda m, i=i: m.actuators[i].stroke_m
        fields[f"q_{a}"] = lambda m, i=i: m.actuators[i].flow_m3_s
        fields[f"p_{a}"] = lambda m, i=i: m.actuators[i].power_w
        fields[f"e_{a}"] = lambda m, i=i: m.actuators[i].energy_j
    fields["ps"] = lambda m: min(x.supply_pressure_pa for x in m.actuators)
    st = series(bag_dir, T.ACTUATOR_STATES.name, fields)
    sp = series(
        bag_dir, T.SETPOINTS.name, {a: (lambda m, a=a: m.tension_n[list(m.actuator_ids).index(a)]) for a in ids}
    )
    n = min(len(st["t_s"]), len(sp["t_s"]))
    t = st["t_s"][:n]
    from sim_nodes.models.line_actuator import ActuatorParameters

    ap = ActuatorParameters(medium=sc["actuators.medium"])
    for a in ids:
        act[a].update(
            actuator_metrics(
                t,
                sp[a][:n],
                st[f"T_{a}"][:n],
                st[f"r_{a}"][:n],
                st[f"q_{a}"][:n],
                st[f"p_{a}"][:n],
                st["ps"][:n],
                settle,
                energy_j=st[f"e_{a}"][:n],
                lines=sc["actuators.lines_per_actuator"],
                annulus_area_m2=ap.annulus_area_m2,
                stroke_limit_m=ap.stroke_m,
            )
        )
    q_total = np.sum([np.maximum(st[f"q_{a}"], 0.0) for a in ids], axis=0)
    p_total = np.sum([st[f"p_{a}"] for a in ids], axis=0)
    pq_total = st["ps"] * q_total  # the thesis's basis for either medium: supply pressure x supply flow (5.5)
    errs = [act[a]["tension_error_rms_kn"] for a in ids]
    system = {
        "medium": sc["actuators.medium"],
        "controller": sc["actuators.controller"],
        "tension_error_rms_kn": float(np.sqrt(np.mean(np.square(errs)))) if None not in errs else None,
        "tension_error_max_kn": max(act[a]["tension_error_max_kn"] or 0.0 for a in ids),
        "piston_stroke_m": max(act[a]["piston_stroke_m"] for a in ids),
        "peak_flow_m3_s": float(q_total.max()),
        "mean_flow_m3_s": float(q_total.mean()),
        "peak_power_mw": float(p_total.max() / 1e6),
        "mean_power_mw": float(p_total.mean() / 1e6),
        "peak_pq_power_mw": float(pq_total.max() / 1e6),
        "mean_pq_power_mw": float(pq_total.mean() / 1e6),
        "min_supply_pressure_bar": float(st["ps"].min() / 1e5),
        "energy_mj": float(sum(act[a]["energy_mj"] for a in ids)),
        "line_swl_exceeded": any(act[a]["line_swl_exceeded"] for a in ids),
        "demand_met": all(act[a]["demand_met"] for a in ids),
    }
    return act, system


def within_limit_from_s(t: np.ndarray, x: np.ndarray, limit_m: float = LIMIT_M) -> float | None:
    """The time from which |x| stays within the limit to the end of the run (None: never)."""
    out = np.nonzero(np.abs(x) > limit_m)[0]
    if len(out) == 0:
        return float(t[0]) if len(t) else None
    if out[-1] == len(x) - 1:
        return None
    return float(t[out[-1] + 1])


def supervisor_fault(bag_dir: str | Path) -> dict[str, Any] | None:
    """The first faulted /supervisor/status of the bag: {t_s, reason}, or None. (A supervisor with
    a state machine says "fail_safe: <reason>": the reason is what follows.)"""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    for m in read_raw(bag_dir, {T.SUPERVISOR_STATUS.name}):
        msg = deserialize_message(m.data, DiagnosticArray)
        bad = [st for st in msg.status if st.level >= DiagnosticStatus.ERROR]
        if bad:
            why = [
                st.message.split(": ", 1)[-1] if any(kv.key == "state" for kv in st.values) else st.message
                for st in bad
            ]
            return {"t_s": stamp_ns(msg.header.stamp) / 1e9, "reason": "; ".join(why)}
    return None


def supervision(bag_dir: str | Path, dt_s: float, n_steps: int) -> dict[str, Any] | None:
    """A supervisor's statuses in the bag (its state machine: every system's supervisor):
    the steps in each state, what warned, its fail-safe {t_s, reason} (None: none), and lost_at_s:
    the step after its last status when its statuses stop before the run's last step (the node
    lost: the valves closed on it); None without a status."""
    from diagnostic_msgs.msg import DiagnosticArray

    steps = {"normal": 0, "degraded": 0, "fail_safe": 0}
    warned: set[str] = set()
    fail_safe = None
    last_ns = -1
    for m in read_raw(bag_dir, {T.SUPERVISOR_STATUS.name}):
        msg = deserialize_message(m.data, DiagnosticArray)
        last_ns = max(last_ns, stamp_ns(msg.header.stamp))
        for st in msg.status:
            state = {kv.key: kv.value for kv in st.values}.get("state")
            if state not in steps:
                continue
            steps[state] += 1
            if state == "degraded":
                warned |= {part.split(" warning")[0] for part in st.message.split(": ", 1)[1].split("; ")}
            elif state == "fail_safe" and fail_safe is None:
                fail_safe = {"t_s": stamp_ns(msg.header.stamp) / 1e9, "reason": st.message.split(": ", 1)[1]}
    if not sum(steps.values()):
        return None
    dt_ns = round(dt_s * 1e9)
    # lost: its statuses stop before the plant's - not where the run itself stopped (a node died)
    plant_ns = max(
        (stamp_ns(deserialize_message(m.data, message_type(m.type)).header.stamp)
         for m in read_raw(bag_dir, {T.PLANT_STATE.name})),
        default=n_steps * dt_ns,
    )  # fmt: skip
    lost = (last_ns + dt_ns) / 1e9 if last_ns < min(plant_ns, n_steps * dt_ns) else None
    return {"steps": steps, "warned": sorted(warned), "fail_safe": fail_safe, "lost_at_s": lost}


def supervision_text(sv: dict[str, Any]) -> str:
    n = sum(sv["steps"].values())
    pct = {k: 100.0 * v / n for k, v in sv["steps"].items()}
    text = f"normal {pct['normal']:.0f} %, degraded {pct['degraded']:.0f} %"
    if sv["warned"]:
        text += f" ({', '.join(sv['warned'])})"
    fs = sv["fail_safe"]
    # (what the system then does, in short: a system's summary sets its own - the clamping's)
    action = sv.get("action", "valves closed and holding, allocator at the pretension")
    if sv.get("lost_at_s") is not None and fs is None:
        return text + f"; LOST at {sv['lost_at_s']:.2f} s - {action}"
    if fs is None:
        return text + "; no fail-safe"
    return text + f"; FAIL-SAFE at {fs['t_s']:.2f} s: {fs['reason']} - {action}"


def _recorded_best_effort(bag_dir: Path) -> set[str]:
    """The topics the run's recorder read best effort (its parameters file in the bag)."""
    import yaml

    from hmr_runtime.node import BEST_EFFORT_PARAM

    f = bag_dir / "params" / "recorder.yaml"
    try:
        (node,) = yaml.safe_load(f.read_text()).values()
        return {t for t in str(node["ros__parameters"].get(BEST_EFFORT_PARAM, "")).split(",") if t}
    except (OSError, ValueError, KeyError, TypeError, AttributeError, yaml.YAMLError):
        return set()


def _dropped_why(dropped: dict[str, int], best_effort: set[str]) -> str:
    why = []
    if set(dropped) - best_effort:
        why.append(
            f"not taken by the recorder before its publisher's history (KEEP_LAST {T.DATA_QOS.depth}) was overwritten"
        )
    if set(dropped) & best_effort:
        lost = ", ".join(sorted(set(dropped) & best_effort))
        why.append(f"{lost}: read best effort (qos.best_effort_topics): lost on the way or overwritten")
    return "; ".join(why)


def recording_check(bag_dir: str | Path, stats_dir: Path | None) -> dict[str, Any]:
    """Per-topic counts in the bag against what each publisher says it sent. A node that left no
    count (killed: a designed fail-safe loss) makes the sums low: a topic with more in the bag than
    the counts say is then put down to it (`unreported`), not to the recording; a loss still counts."""
    bag = topic_counts(bag_dir)
    sent: dict[str, int] = {}
    rejected: dict[str, dict[str, int]] = {}  # node -> topic -> inputs it refused
    reported: set[str] = set()
    if stats_dir is not None and stats_dir.is_dir():
        for f in sorted(stats_dir.glob("*.json")):
            stats = json.loads(f.read_text())
            reported.add(stats["node"])
            for topic, n in stats["published"].items():
                sent[topic] = sent.get(topic, 0) + n
            if stats.get("rejected"):
                rejected[stats["node"]] = stats["rejected"]
    pids = Path(bag_dir) / "pids.json"
    started = set(json.loads(pids.read_text())) if pids.is_file() else set()
    unreported_nodes = sorted(started - reported) if reported else []
    mismatched = {t: {"sent": n, "in_bag": bag.get(t, 0)} for t, n in sent.items() if bag.get(t, 0) != n}
    unreported = {t: c for t, c in mismatched.items() if unreported_nodes and c["in_bag"] > c["sent"]}
    mismatched = {t: c for t, c in mismatched.items() if t not in unreported}
    dropped = {t: c["sent"] - c["in_bag"] for t, c in mismatched.items() if c["sent"] > c["in_bag"]}
    return {
        "topics": len(bag),
        "messages": int(sum(bag.values())),
        "checked_topics": len(sent),
        "complete": bool(sent) and not mismatched,
        "mismatched": mismatched,
        # published but not in the bag; why: the recorder did not take them before its publisher's
        # history (KEEP_LAST, DATA_QOS depth) was overwritten - in real time nothing waits for it -
        # or, on a topic it read best effort (qos.best_effort_topics), lost on the way as well
        "dropped": dropped,
        "dropped_why": _dropped_why(dropped, _recorded_best_effort(Path(bag_dir))),
        "rejected_inputs": rejected,
        "unreported_nodes": unreported_nodes,  # (started, left no count: killed)
        "unreported": unreported,
    }


def format_summary(s: dict[str, Any]) -> str:
    def f(v: Any, unit: str = "") -> str:
        return "n/a" if v is None else (f"{v:.3f}{unit}" if isinstance(v, float) else f"{v}{unit}")

    rows = [
        f"scenario            {s['scenario']}  (system {s['system']}, axis {s['axis']}, {s['mode']}, seed {s['seed']})",
        f"simulated           {s['duration_s']:.1f} s in {s['steps']} steps"
        + (
            f", {s['wall_s']:.1f} s wall with start-up, real-time factor {s['real_time_factor']:.1f}"
            if "wall_s" in s
            else ""
        )
        + (f" ({s['stepping_real_time_factor']:.1f} while stepping)" if s.get("stepping_real_time_factor") else ""),
        f"settled window      {s['settled_window_s'][0]:.0f} .. {s['settled_window_s'][1]:.0f} s",
        f"relative motion     max |x| {f(s['settled_max_abs_m'], ' m')}, RMS {f(s['settled_rms_m'], ' m')}  "
        + (
            f"(prescribed: tension tracking, demand {s['tracking']})"
            if s.get("tracking")
            else f"(limit {s['limit_m']} m: {'within' if s['within_limit'] else 'EXCEEDED'})"
        ),
    ]
    if "settled_amplitude_at_excitation_m" in s:
        line = f"amplitude at w      {f(s['settled_amplitude_at_excitation_m'], ' m')}"
        if "closed_form_amplitude_m" in s:
            line += f"  (closed form (B-3): {f(s['closed_form_amplitude_m'], ' m')})"
        rows.append(line)
    rows.append(
        "standard lines      min tension "
        f"{f(s['standard_lines_min_tension_kn'], ' kN')}{', WENT SLACK' if s['standard_lines_went_slack'] else ''}"
    )
    if "actuators" in s:
        c = s["controller"]
        rows.append(
            f"controller          max force demand {f(c['settled_max_force_demand_kn'], ' kN')}, allocated "
            f"{f(c['settled_max_force_allocated_kn'], ' kN')}, saturated "
            f"{100 * (c['settled_saturated_fraction'] or 0):.0f} % of steps"
        )
        for a, v in s["actuators"].items():
            rows.append(
                f"  actuator {a:<8s} tension {v['min_tension_kn']:.0f} .. {v['max_tension_kn']:.0f} kN"
                + (
                    f", error RMS {f(v['tension_error_rms_kn'], ' kN')} (max {f(v['tension_error_max_kn'], ' kN')}), "
                    f"stroke {v['piston_stroke_m']:.2f} m, "
                    f"flow peak {v['peak_flow_m3_s']:.3f} / mean {v['mean_flow_m3_s']:.4f} m3/s, power peak "
                    f"{v['peak_power_mw']:.2f} / mean {v['mean_power_mw']:.2f} MW"
                    if "piston_stroke_m" in v
                    else ""
                )
            )
        if "actuator_system" in s:
            y = s["actuator_system"]
            rows.append(
                f"  system ({y['medium']}, {y['controller']})  flow peak {y['peak_flow_m3_s']:.3f} / mean "
                f"{y['mean_flow_m3_s']:.4f} m3/s, "
                f"power peak {y['peak_power_mw']:.2f} / mean {y['mean_power_mw']:.2f} MW, energy {y['energy_mj']:.0f} "
                "MJ, "
                f"min supply {y['min_supply_pressure_bar']:.0f} bar; demand "
                f"{'met' if y['demand_met'] else 'NOT met (supply or stroke)'}; "
                f"line SWL {'EXCEEDED' if y['line_swl_exceeded'] else 'kept'}"
            )
    if "clamping" in s:
        c = s["clamping"]
        rows.append(
            f"clamping            {c['devices_per_side']} devices per side: max |x| while closing "
            f"{f(c['max_abs_while_closing_m'], ' m')}"
            + (
                f" ({c['change_while_closing_pct']:+.0f} % vs the standard system's "
                f"{c['standard_system_amplitude_m']:.3f} m)"
                if "change_while_closing_pct" in c
                else ""
            )
        )
        rows.append(
            f"  device force      peak {c['peak_device_force_kn']:.0f} kN per device, settled "
            f"{f(c['settled_peak_device_force_kn'], ' kN')}; "
            f"P1 peak {c['peak_chamber1_pressure_bar']:.0f} bar, relief valve "
            f"{'opened' if c['relief_valve_opened'] else 'shut'}; "
            f"valves at {c['final_valve_diameter_m'] * 1e3:.0f} mm at the end"
        )
        wl = c.get("within_limit_from_s")
        rows.append(
            "  within 0.15 m     " + (f"from t = {wl:.0f} s on" if wl is not None else "never (to the end of the run)")
        )
        sf = c.get("supervisor_fault")
        if s.get("supervisor") is None:  # (a bag of an older clamp supervisor: no state machine)
            rows.append(
                "  supervisor        "
                + (f"FAIL-SAFE at {sf['t_s']:.2f} s: {sf['reason']} - clamp valves closed" if sf else "no fail-safe")
            )
    if s.get("supervisor") is not None:
        rows.append("supervisor          " + supervision_text(s["supervisor"]))
    if s.get("max_line_tension_kn") is not None:
        pk = s.get("system_peak_power_mw")
        rows.append(
            f"lines (per line)    {s['min_line_tension_kn']:.0f} .. {s['max_line_tension_kn']:.0f} kN (SWL "
            f"{SWL_PER_LINE_KN:.0f} kN: "
            f"{'EXCEEDED' if s['line_swl_exceeded'] else 'kept'}{', WENT SLACK' if s['line_went_slack'] else ''})"
            + (f", below the {LINE_FLOOR_KN:.0f} kN floor" if s.get("line_below_floor") else "")
            + (
                f"; system power peak {pk:.1f} / mean {s['system_mean_power_mw']:.2f} MW (installed "
                f"{INSTALLED_POWER_MW} MW, "
                f"{s['installed_power_basis']}: {'EXCEEDED' if s['installed_power_exceeded'] else 'within'})"
                if pk is not None
                else ""
            )
        )
    if s.get("estimator", {}).get("samples"):
        e = s["estimator"]
        rows.append(
            f"estimator           NIS mean {e['nis_mean']:.2f} over {e['samples']} samples (95 % band "
            f"{e['nis_band_95'][0]:.2f} .. "
            f"{e['nis_band_95'][1]:.2f}: {'consistent' if e['nis_consistent'] else 'INCONSISTENT'}), "
            f"{e['rejected_outliers']} outliers rejected"
        )
    r = s["recording"]
    rows.append(
        f"recording           {r['messages']} messages on {r['topics']} topics; "
        + ("complete: every published message is in the bag" if r["complete"] else f"INCOMPLETE: {r['mismatched']}")
    )
    rt = s.get("realtime")
    if rt and rt.get("held") is not None:
        rows.append(("real time           held: " if rt["held"] else "DEADLINES missed    ") + realtime_text(rt))
    if rt and rt.get("input_latency_ms", {}).get("n"):
        rows.append("latency             " + latency_text(rt))
    for node, topics in r.get("rejected_inputs", {}).items():
        rows.append(
            f"REJECTED inputs     {node}: "
            + ", ".join(f"{n} on {t}" for t, n in topics.items())
            + " (not taken: failed authentication, a replay, a wrong id, a future step, out of range;"
            + " the node's log names the first of each)"
        )
    return "\n".join(rows)
