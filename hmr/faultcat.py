"""`hmr faults [DIR]`: the fault catalogue - every scenario of DIR (default ros_ws/scenarios/faults/,
one per fault kind) run in process (lockstep, bit for bit the graph's run), and for each what a
user of the control stack wants to know: when the fault starts, when the line tension supervisor
first shows it (its first warning or fault other than the motion requirement, which a fault-free
run may show too), when it fails safe and why, what the system then does, and that the run went on
to its end. docs/faults.md holds the table it prints."""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from hmr_runtime import topics as T
from hmr_runtime.node import stamp_ns
from hmr_runtime.node_faults import NODE_KINDS
from hmr_runtime.topics import contract_for

from . import inprocess, scenario
from .launcher import DEADLINES_MISSED
from .schema import ScenarioError

REPO = Path(__file__).resolve().parents[1]
CATALOGUE = REPO / "ros_ws" / "scenarios" / "faults"
(SUPERVISOR,) = contract_for(T.SUPERVISOR_STATUS.name).publisher  # (its node name)
MOTION = "relative motion"  # (the requirement: a fault-free run may warn on it; not a sign of a fault)


@dataclass
class Outcome:
    scenario: str
    kind: str
    start_s: float
    first_sign_s: float | None  # after the start: the supervisor's first warning or fault but the motion's
    first_sign: str
    fail_safe_s: float | None  # after the start
    fail_safe_reason: str
    valves_closed: bool  # every valve reports its fail-safe from the step after the fail-safe to the end
    pretension_held: bool  # every setpoint at the pretension from that step to the end
    complete: bool  # the plant stepped to the end of the run
    stopped: str = ""  # a run through the graph that stopped: why (the launcher's reason's first line)
    stopped_at_s: float | None = None  # after the start: the plant's last step
    target: str = ""  # a node fault's node
    recording_dropped: dict[str, Any] | None = None  # through the graph: topic -> published, not in the bag
    recording_complete: bool | None = None  # through the graph: every published message in the bag (None: in process)
    setpoints_to_end: bool = True  # the allocator's setpoints came to the last step (not: its node faulted)
    mode: str = "lockstep"
    deadlines: str = ""  # real time: the run's deadlines not held (the launcher's reason), "" when held


def _parts(message: str) -> list[str]:
    return message.split(": ", 1)[1].split("; ") if ": " in message else []


def _grouped(parts: list[str]) -> str:
    """The supervisor's findings joined, those that differ only in their node's name said once:
    "node a silent: x; node b silent: x" -> "nodes a, b silent: x" (a hung node's downstream)."""
    groups: dict[tuple[str, str], list[str]] = {}  # (what follows the name, that text) -> names
    for p in parts:
        words = p.split(" ", 2)
        if len(words) == 3 and words[0] == "node":
            name, colon = words[1].removesuffix(":"), ":" if words[1].endswith(":") else ""
            groups.setdefault((colon + " " + words[2], ""), []).append(name)
        else:
            groups.setdefault(("", p), [])
    return "; ".join(
        text or ("node " if len(names) == 1 else "nodes ") + ", ".join(names) + rest
        for (rest, text), names in groups.items()
    )


def _through_graph(
    sc: scenario.Scenario,
) -> tuple[dict[str, list[Any]], int, str, dict[str, Any] | None, bool | None]:
    """A scenario through the DDS graph (a node fault's: a process to kill): every recorded message
    by topic, in order, the launcher's exit code and its reason ("" on 0; a died node's log tail in it), the messages
    the recording check found missing and whether the recording is complete (None, None: no summary)."""
    import io
    import tempfile

    from rclpy.serialization import deserialize_message

    from hmr_runtime.node import message_type

    from .launcher import Launcher
    from .recorder.bag import read_raw

    with tempfile.TemporaryDirectory(prefix="hmr-faults-") as tmp:
        bag = Path(tmp) / "bag"
        result = Launcher(sc, bag, quiet=True, progress_stream=io.StringIO()).run()
        sent: dict[str, list[Any]] = {}
        for m in read_raw(bag):
            if m.topic.startswith("/hmr/") or m.topic.endswith("/transition_event") or m.topic.startswith("/ros"):
                continue
            sent.setdefault(m.topic, []).append(deserialize_message(m.data, message_type(m.type)))
    rec = result.summary["recording"] if result.summary else None
    why = "" if result.exit_code == 0 else result.reason  # (whole: a died node's log tail is in it)
    return sent, result.exit_code, why, rec["dropped"] if rec else None, bool(rec["complete"]) if rec else None


def run_case(path: Path, overrides: list[str] | tuple[str, ...] = (), graph: bool = False) -> Outcome:
    """One catalogue scenario, in process (a node fault, or graph=True: through the DDS graph,
    recorded to a bag, which is read back). A scenario without exactly one fault, or not a Lee
    loop (the reaction it measures is the valves' and the allocator's), is refused by name."""
    sc = scenario.load(path, list(overrides))
    if len(sc["faults"]) != 1:
        raise ScenarioError(f"{path}: a catalogue scenario holds one fault, it has {len(sc['faults'])}")
    if sc["system"] not in ("line_tension", "line_tension_ideal") or sc.tracking:
        raise ScenarioError(f"{path}: the catalogue runs Lee's loop (system line_tension or line_tension_ideal)")
    (fault,) = sc["faults"]
    start_ns = round(fault["t_s"] * 1e9)
    code, why_not, dropped, recorded = 0, "", None, None
    if graph or fault["kind"] in NODE_KINDS:
        sent, code, why_not, dropped, recorded = _through_graph(sc)
        why_not = why_not.splitlines()[0] if why_not else ""
    else:
        sent = inprocess.run_graph(sc)
    sign_ns, sign, fail_ns, why = None, "", None, ""
    for m in sent.get(T.SUPERVISOR_STATUS.name, []):
        ns = stamp_ns(m.header.stamp)
        st = m.status[0]
        if ns < start_ns:
            continue
        other = [p for p in _parts(st.message) if not p.startswith(MOTION)]
        if sign_ns is None and other:
            sign_ns, sign = ns, _grouped(other)
        if fail_ns is None and st.message.startswith("fail_safe"):
            fail_ns, why = ns, _grouped(_parts(st.message))
    # The valves close the step after a fail-safe status; a supervisor that died says nothing, and
    # then what is measured is the valves' and the allocator's own reaction, each on its own watch of
    # the lost supervisor (one may see it a step before another): the fail-safe is reached at the
    # first step from which every valve reports its fail-safe and the setpoints are the pretension
    closes_ns = None if fail_ns is None else fail_ns + round(sc.dt_s * 1e9)
    pre = [sc["allocator.min_tension_kn"] * 1e3] * len(sc.actuator_ids)
    if fail_ns is None and fault["kind"] in NODE_KINDS and fault["target"] == SUPERVISOR:
        firsts: list[int] = []
        for a in sc.actuator_ids:
            trips = [stamp_ns(m.header.stamp) for m in sent.get(T.valve_state(a).name, [])
                     if m.fail_safe and stamp_ns(m.header.stamp) >= start_ns]  # fmt: skip
            if trips:
                firsts.append(min(trips))
        if firsts and len(firsts) == len(sc.actuator_ids):
            stamps = [stamp_ns(m.header.stamp) for m in sent.get(T.SETPOINTS.name, [])]
            not_held = [
                t for t, m in zip(stamps, sent.get(T.SETPOINTS.name, []), strict=True) if list(m.tension_n) != pre
            ]
            held_from = max(not_held, default=-1) + round(sc.dt_s * 1e9)  # (the pretension from here to the end)
            fail_ns = closes_ns = max(firsts + ([held_from] if stamps and held_from <= stamps[-1] else []))
            sign_ns, sign = min(firsts), "a valve trips: its supervisor lost"
            why = (
                "every valve tripped, the allocator at the pretension: their supervisor lost (no status after its last)"
            )
    closed = held = False
    if fail_ns is not None and closes_ns is not None:
        closed = all(
            m.fail_safe == (stamp_ns(m.header.stamp) >= closes_ns)
            for a in sc.actuator_ids
            for m in sent.get(T.valve_state(a).name, [])
            if stamp_ns(m.header.stamp) >= fail_ns
        )
        held = all(
            list(m.tension_n) == pre for m in sent.get(T.SETPOINTS.name, []) if stamp_ns(m.header.stamp) >= closes_ns
        )
    dt_ns = round(sc.dt_s * 1e9)
    plant = sent.get(T.PLANT_STATE.name, [])
    complete = len(plant) == sc.n_steps + 1 and stamp_ns(plant[-1].header.stamp) == sc.n_steps * dt_ns
    # (a hung allocator publishes nothing more: its setpoints are not "at the pretension", they stop)
    setpoints = sent.get(T.SETPOINTS.name, [])
    to_end = bool(setpoints and plant) and stamp_ns(setpoints[-1].header.stamp) >= stamp_ns(plant[-1].header.stamp)
    held = held and to_end
    # the launcher's non-zero exit: a run stopped before its end, or (real time) its deadlines not held
    # (a complete run's other non-zero exit - e.g. no summary - is said as well: stopped, though complete)
    stopped = why_not if why_not and (not complete or code != DEADLINES_MISSED) else ""
    deadlines = why_not if code == DEADLINES_MISSED and complete else ""
    last_s = (stamp_ns(plant[-1].header.stamp) - start_ns) / 1e9 if plant else None
    return Outcome(
        path.stem,
        fault["kind"],
        fault["t_s"],
        None if sign_ns is None else (sign_ns - start_ns) / 1e9,
        sign,
        None if fail_ns is None else (fail_ns - start_ns) / 1e9,
        why,
        closed,
        held,
        complete,
        stopped,
        None if complete else last_s,
        fault.get("target", "") if fault["kind"] in NODE_KINDS else "",
        dropped,
        recorded,
        to_end,
        sc["mode"],
        deadlines,
    )


def table(outcomes: list[Outcome]) -> str:
    rows = [
        "| fault | injected | first sign (after the start) | fail-safe (after the start) | reaction | run complete |",
        "|---|---|---|---|---|---|",
    ]
    for o in outcomes:
        sign = f"{o.first_sign_s:.2f} s: {o.first_sign}" if o.first_sign_s is not None else "none"
        fs = f"{o.fail_safe_s:.2f} s: {o.fail_safe_reason}" if o.fail_safe_s is not None else "none"
        if o.fail_safe_s is None:
            reaction = "none (the loop runs on)"
        elif o.valves_closed and o.pretension_held:
            reaction = "every valve closed and holding, the allocator at the pretension"
        elif o.valves_closed and not o.setpoints_to_end and o.target:
            reaction = f"every valve closed and holding; no setpoint after its {o.kind} (the {o.target})"
        else:
            reaction = "INCOMPLETE: " + ", ".join(
                w for w, ok in (("valves", o.valves_closed), ("pretension", o.pretension_held)) if not ok
            )
        if o.stopped and o.complete:  # (it ran to its end and exited non-zero all the same)
            reaction += f"; but the run exits non-zero: {o.stopped}"
        elif o.stopped:  # (a node fault the graph stops on: the stepper names the node)
            reaction = f"the run stops at {o.stopped_at_s:.2f} s: {o.stopped}"
        name = f"`{o.kind}`" + (f" of {o.target}" if o.target else "")
        name += "" if o.scenario == o.kind else f" ({o.scenario})"
        name += " in real time" if o.mode == "realtime" else ""
        done = "yes" if o.complete else ("stopped, bag complete to there" if o.stopped else "NO")
        if o.recording_complete is not None:
            done += ", bag complete" if o.recording_complete else ", BAG INCOMPLETE"
        if o.deadlines:
            done += f"; {o.deadlines.split(': ', 1)[0]}"
        rows.append(f"| {name} | {o.start_s:g} s | {sign} | {fs} | {reaction} | {done} |")
    return "\n".join(rows)


def main(directory: str | None, overrides: list[str], as_json: bool, graph: bool = False) -> int:
    d = Path(directory) if directory else CATALOGUE
    files = sorted(d.glob("*.yaml")) if d.is_dir() else []
    if not files:
        print(f"hmr faults: {d}: no scenario (*.yaml) to run", file=sys.stderr)
        return 2
    outcomes = []
    try:
        for i, f in enumerate(files):
            if not as_json:
                print(f"  [{i + 1}/{len(files)}] {f.stem} ...", file=sys.stderr, flush=True)
            outcomes.append(run_case(f, overrides, graph))
    except ScenarioError as e:
        print(f"hmr faults: {e}", file=sys.stderr)
        return 2
    if as_json:
        print(json.dumps([asdict(o) for o in outcomes], indent=1))
    else:
        print(table(outcomes))
    bad = [
        o.scenario
        for o in outcomes
        if (
            not o.complete and not (o.target and o.stopped.startswith(f"node {o.target} "))
        )  # (a node fault may stop it, naming it)
        or (o.complete and bool(o.stopped))
        or (o.fail_safe_s is not None and not o.valves_closed)
        or o.recording_complete is False
    ]
    return 1 if bad else 0
