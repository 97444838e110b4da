"""`hmr rehearse BAG --bag NEW`: the control stack alone, fed from a recorded bag, its outputs
recorded and compared with the recorded ones.

The plant and the sensors are replaced by one node, the bag source (hmr.bag_source),
which publishes what they published, step by step, and keeps the clock and the barrier; every
other node of the scenario's graph - estimator, allocator, actuator controllers, valve drivers,
supervisor, clamp valve nodes, tension demand - runs as in the recorded run, as its own process,
with the recorded scenario's parameters and any --set on the control stack's keys (a changed
controller). It is open loop: the plant does not answer the new commands, the recorded sea trial
is replayed as it was.

The comparison (compare()) pairs each output topic's messages by stamp. In lockstep an unchanged
stack gives the recorded payloads bit for bit (the MAC aside: it is keyed by each run's secret);
otherwise it names the first divergence (topic, time, field, recorded and new value) and the
distribution of the differences per field. The fed topics are compared the same way, a check of
the replay itself."""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from hmr_runtime import auth
from hmr_runtime import topics as T
from hmr_runtime.node import message_type, stamp_ns

from . import safeyaml
from .bag_source import NAME as SOURCE
from .graph import SIMULATOR, NodeSpec, node_specs
from .recorder.bag import check_readable, read_raw, topic_counts
from .scenario import Scenario, load

FEEDING = SIMULATOR  # the nodes a rehearsal replays from the bag
# Parameters of the plant that say how it runs, not what it computes (a rehearsal may change them)
# (and the plant's record of every injected fault, /sim/faults: a rehearsed valve fault changes it,
# but a rehearsal's plant is the bag - it publishes no record of its own)
HOW_IT_RUNS = {"mode", "n_steps", "lockstep_timeout_s", "startup_timeout_s", "step_budget_s", "fault_markers_json"}
REPORTS = {T.LOCKSTEP_PROGRESS, T.LOCKSTEP_FAULT}  # (the source's own stepper publishes these)
# The simulator's outputs the source does not feed: its reports, and the plant's record of the
# injected faults (/sim/faults: published at a change, not each step; no node of the stack takes it)
NOT_FED = {*REPORTS, T.FAULT_MARKERS}
# The stack's outputs not compared: those, and /diagnostics (in real time wall-clock statistics;
# a supervisor's state there is its /supervisor/status, compared step by step)
NOT_COMPARED = {*REPORTS, T.DIAGNOSTICS}
DIVERGED = 5  # exit code: a lockstep rehearsal's outputs differ from the recorded ones


class RehearsalError(ValueError):
    """The bag cannot be rehearsed as asked (the message names the bag, the key or the topic)."""


@dataclass
class Plan:
    recorded: Path
    sc: Scenario  # the rehearsal's scenario: the recorded one with the overrides
    specs: list[NodeSpec]  # the source, then the control stack (chain order)
    fed: list[T.Topic]
    outputs: list[T.Topic]
    n_steps: int
    overrides: list[str] = field(default_factory=list)
    recorded_mode: str = "lockstep"
    # nodes whose recorded parameters (params/<node>.yaml) were taken; those with none (missing files)
    recorded_params: list[str] = field(default_factory=list)
    missing_params: list[str] = field(default_factory=list)
    # recorded parameters that differ from the scenario's (a recording's --param): kept
    deviations: list[str] = field(default_factory=list)
    not_exact: str = ""  # why a difference would not be a divergence of the stack ("": it would)

    @property
    def exact(self) -> bool:
        """Is a difference a divergence of the stack (exit 5)? See not_exact."""
        return not self.not_exact

    @property
    def until_ns(self) -> int:
        return self.n_steps * int(round(self.sc.dt_s * 1e9))


def plan(recorded: str | Path, overrides: list[str] | tuple[str, ...] = (), mode: str = "lockstep") -> Plan:
    """What a rehearsal of `recorded` runs, in `mode` whatever the recording's (RehearsalError /
    ScenarioError naming what is wrong)."""
    recorded = Path(recorded)
    scenario_file = recorded / "scenario.yaml"
    if not scenario_file.is_file():
        raise RehearsalError(f"{recorded}: no scenario.yaml (not a bag recorded by `hmr run`)")
    check_readable(recorded)
    old, new = load(scenario_file), load(scenario_file, [*overrides, f"mode={mode}"])
    old_specs, new_specs = node_specs(old), node_specs(new)
    for name in FEEDING:
        a = next((s.params for s in old_specs if s.name == name), {})
        b = next((s.params for s in new_specs if s.name == name), {})
        changed = sorted(k for k in a.keys() | b.keys() if k not in HOW_IT_RUNS and a.get(k) != b.get(k))
        if changed:
            raise RehearsalError(
                f"the overrides change the {name}'s {', '.join(changed)}: a rehearsal replays the {name} from "
                f"the bag, so only the control stack's keys can change"
            )
    fed = [t for s in old_specs if s.name in FEEDING for t in s.publishes if t not in NOT_FED]
    counts = topic_counts(recorded)
    missing = [t.name for t in fed if not counts.get(t.name)]
    if missing:
        raise RehearsalError(f"{recorded}: no {', '.join(missing)} in the bag (not a recording of its scenario?)")
    in_bag = min(counts[t.name] for t in fed) - 1  # steps 0..n: n + 1 messages per fed topic
    n = min(new.n_steps, in_bag)
    if n < 1:
        raise RehearsalError(f"{recorded}: fewer than two steps recorded; nothing to rehearse")
    stack = [s for s in new_specs if s.name not in FEEDING]
    taken, missing_params, deviations = _recorded_parameters(recorded, stack, {s.name: s for s in old_specs})
    outputs = [t for s in stack for t in s.publishes if t not in NOT_COMPARED]
    v = new.values
    source = NodeSpec(
        SOURCE,
        "hmr.bag_source",
        {
            "bag_dir": str(recorded.resolve()),
            "topics": [t.name for t in fed],
            "topic_types": [t.type for t in fed],
            "dt_s": new.dt_s,
            "n_steps": n,
            "mode": v["mode"],
            "lockstep_timeout_s": v["lockstep.timeout_s"],
            "startup_timeout_s": v["lockstep.startup_timeout_s"],
            "step_budget_s": v["lockstep.step_budget_s"],
            "input_topics": ",".join(t.name for t in new.system.plant_subscribes(new)),
        },
        fed + [T.LOCKSTEP_PROGRESS, T.LOCKSTEP_FAULT],
        list(new.system.plant_subscribes(new)),
        executable="rehearsal_source",
    )
    return Plan(
        recorded,
        new,
        [source, *stack],
        fed,
        outputs,
        n,
        list(overrides),
        old["mode"],
        taken,
        missing_params,
        deviations,
        _not_exact(recorded, old["mode"], mode),
    )


def _not_exact(recorded: Path, recorded_mode: str, mode: str) -> str:
    """Why the recorded outputs are not the stack's answer to the fed topics alone ("": they are):
    a real-time recording or rehearsal (the wall clock's holds and trips), or a recording that did
    not complete cleanly - no summary, a non-zero exit, or a node lost on the way (its outputs
    stop where the rehearsal's go on)."""
    if mode != "lockstep" or recorded_mode != "lockstep":
        return f"a {recorded_mode} recording rehearsed in {mode}: its outputs depend on the wall clock"
    try:
        rec = safeyaml.loads((recorded / "summary.json").read_text())  # (JSON is YAML)
        code = rec["exit"]["code"]
    except (OSError, safeyaml.SafeYAMLError, KeyError, TypeError):
        return "the recording has no complete summary.json (cut off, or recovered)"
    if code != 0:
        return f"the recorded run exited {code}"
    for m in read_raw(recorded, {T.LOCKSTEP_FAULT.name}):
        st = deserialize_message(m.data, DiagnosticStatus)
        if any(kv.key == "step" for kv in st.values):  # (a loss or a fault, not a refused input)
            return f"the recording lost node {st.name} on the way ({st.message})"
    return ""


def _recorded_parameters(
    recorded: Path, stack: list[NodeSpec], old: dict[str, NodeSpec]
) -> tuple[list[str], list[str], list[str]]:
    """Give each stack node the parameters it ran with in the recording (params/<node>.yaml: also
    what `hmr run --param` set), changed only where the rehearsal's --set changes the scenario's
    value. Returns the nodes whose file was taken, those without one (the scenario's values), and
    the recorded values that differ from the scenario's (node.key: ran, scenario)."""
    taken, missing, deviations = [], [], []
    for spec in stack:
        f = recorded / "params" / f"{spec.name}.yaml"
        before = old.get(spec.name)
        if not f.is_file() or before is None:
            missing.append(spec.name)
            continue
        try:
            doc = safeyaml.load_file(f)
            # (keyed by the node's name, or its fully qualified name in a run with --namespace)
            (key,) = [k for k in doc if k == spec.name or str(k).endswith("/" + spec.name)] or [spec.name]
            ran = doc[key]["ros__parameters"]
        except (safeyaml.SafeYAMLError, KeyError, TypeError, ValueError) as e:
            raise RehearsalError(f"{f}: not the parameters of node {spec.name} ({type(e).__name__}: {e})") from None
        changed = {k for k, v in spec.params.items() if before.params.get(k) != v}  # (what --set changed)
        spec.params = {k: (v if k in changed or k not in ran else ran[k]) for k, v in spec.params.items()}
        deviations += [
            f"{spec.name}.{k}: ran {ran[k]!r}, scenario {v!r}"
            for k, v in before.params.items()
            if k in ran and ran[k] != v and k not in changed
        ]
        taken.append(spec.name)
    return taken, missing, deviations


# --- the comparison ------------------------------------------------------------------------
def _stamp(msg: Any) -> int:
    return stamp_ns(msg.clock if isinstance(msg, Clock) else msg.header.stamp)


def _messages(bag: Path, topics: list[T.Topic], until_ns: int) -> dict[str, dict[tuple[int, int], bytes]]:
    """topic -> (stamp ns, n-th message of that stamp) -> payload, for stamps up to until_ns."""
    cls = {t.name: message_type(t.type) for t in topics}
    out: dict[str, dict[tuple[int, int], bytes]] = {t.name: {} for t in topics}
    for m in read_raw(bag, set(cls)):
        ns = _stamp(deserialize_message(m.data, cls[m.topic]))
        if ns > until_ns:
            continue
        seen = out[m.topic]
        i = 0
        while (ns, i) in seen:
            i += 1
        seen[(ns, i)] = m.data
    return out


def flatten(msg: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(field path, value) of every leaf of a ROS message; lists indexed (lines[2].tension_n)."""
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        path = prefix + name
        if hasattr(v, "get_fields_and_field_types"):
            yield from flatten(v, path + ".")
        elif isinstance(v, str | bytes) or not hasattr(v, "__len__"):
            yield path, v
        else:
            for i, e in enumerate(v):
                if hasattr(e, "get_fields_and_field_types"):
                    yield from flatten(e, f"{path}[{i}].")
                else:
                    yield f"{path}[{i}]", e


SKIPPED_FIELDS = ("auth.mac",)  # keyed by each run's own secret


def field_differences(type_name: str, recorded: bytes, new: bytes) -> list[tuple[str, Any, Any]]:
    """(field, recorded value, new value) of every leaf that differs, in field order."""
    cls = message_type(type_name)
    a = dict(flatten(deserialize_message(recorded, cls)))
    b = dict(flatten(deserialize_message(new, cls)))
    out = []
    for k in list(a) + [k for k in b if k not in a]:
        if k.startswith(SKIPPED_FIELDS):
            continue
        va, vb = a.get(k), b.get(k)
        if not _same(va, vb):
            out.append((k, va, vb))
    return out


def _same(a: Any, b: Any) -> bool:
    """Equal, and floats equal to the bit (0.0 is not -0.0; a NaN is the same NaN)."""
    if isinstance(a, float | np.floating) and isinstance(b, float | np.floating):
        return struct.pack("<d", float(a)) == struct.pack("<d", float(b))
    return bool(a == b)


def _canonical(type_name: str, data: bytes) -> tuple[bytes, bool]:
    """The payload as compared: MAC zeroed (auth.canonical) and CDR padding zeroed (a standard
    type's publisher may leave it uninitialised); and whether the padding could be found."""
    try:
        return auth.canonical(type_name, auth.zero_padding(type_name, data)), True
    except (ValueError, IndexError, struct.error):
        return auth.canonical(type_name, data), False  # (not walkable: compared as it is)


def describe(type_name: str, data: bytes, n: int = 6) -> str:
    """A message in one line: its type and first fields (the header and the MAC aside)."""
    leaves = [
        (k, v)
        for k, v in flatten(deserialize_message(data, message_type(type_name)))
        if not k.startswith(("auth.", "header."))
    ]
    text = " ".join(f"{k}={_plain(v)!r}" for k, v in leaves[:n])
    return f"{type_name.rsplit('/', 1)[-1]}({text}{' ...' if len(leaves) > n else ''})"


def _number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


def _plain(v: Any) -> Any:
    """A value as JSON takes it."""
    if isinstance(v, np.generic):
        return v.item()
    if v is None or isinstance(v, bool | int | float | str):
        return v
    return repr(v)


def compare(recorded: Path, new: Path, topics: list[T.Topic], until_ns: int) -> dict[str, Any]:
    """Each topic's messages of the two bags, paired by stamp (see the module's docstring)."""
    rec, got = _messages(recorded, topics, until_ns), _messages(new, topics, until_ns)
    per_topic: dict[str, Any] = {}
    first: dict[str, Any] | None = None
    dist: list[dict[str, Any]] = []
    for t in topics:
        a, b = rec[t.name], got[t.name]
        common = sorted(a.keys() & b.keys())
        missing, extra = sorted(a.keys() - b.keys()), sorted(b.keys() - a.keys())
        diffs: dict[str, list[Any]] = {}  # field -> |new - recorded| (None: not a finite number), differing pairs
        first_t: dict[str, float] = {}
        differing = 0
        for key in common:
            (x, walked), (y, _) = _canonical(t.type, a[key]), _canonical(t.type, b[key])
            if x == y:
                continue
            # every field that differs, or (none: the same values, other bytes) the bytes themselves -
            # unless the padding could not be zeroed: then other bytes may be padding alone
            fields = field_differences(t.type, a[key], b[key])
            if not fields and not walked:
                continue
            fields = fields or [("<serialized bytes>", a[key].hex(), b[key].hex())]
            differing += 1
            for name, va, vb in fields:
                d = abs(float(vb) - float(va)) if _number(va) and _number(vb) else None
                d = d if d is not None and math.isfinite(d) else None
                diffs.setdefault(name, []).append(d)
                first_t.setdefault(name, key[0] / 1e9)
            if first is None or key[0] < first["t_ns"]:
                name, va, vb = fields[0]
                first = {"t_ns": key[0], "topic": t.name, "field": name, "recorded": _plain(va), "new": _plain(vb)}
        for key, side in [(k, a) for k in missing[:1]] + [(k, b) for k in extra[:1]]:
            if first is None or key[0] < first["t_ns"]:
                shown = describe(t.type, side[key])
                first = {
                    "t_ns": key[0],
                    "topic": t.name,
                    "field": None,
                    "recorded": shown if side is a else "none",
                    "new": shown if side is b else "none",
                }
        per_topic[t.name] = {
            "recorded": len(a),
            "new": len(b),
            "compared": len(common),
            "differing": differing,
            "missing": len(missing),
            "extra": len(extra),
        }
        for name, ds in diffs.items():
            row: dict[str, Any] = {
                "topic": t.name,
                "field": name,
                "compared": len(common),
                "differing": len(ds),
                "first_t_s": first_t[name],
            }
            nums = [d for d in ds if d is not None]
            row["not_numeric"] = len(ds) - len(nums)  # (NaN or infinity against a number; strings, bools, bytes)
            if nums:  # over the pairs compared whose difference is a number: the equal ones differ by 0
                allv = np.concatenate([np.asarray(nums), np.zeros(len(common) - len(ds))])
                row.update(
                    p50_abs=float(np.percentile(allv, 50)),
                    p99_abs=float(np.percentile(allv, 99)),
                    max_abs=float(allv.max()),
                )
            dist.append(row)
    if first is not None:
        first["t_s"] = first.pop("t_ns") / 1e9
    identical = first is None
    return {
        "identical": identical,
        "topics": per_topic,
        "messages": sum(p["compared"] for p in per_topic.values()),
        "first_divergence": first,
        "differences": dist,
    }


def format_comparison(what: str, c: dict[str, Any]) -> str:
    n_topics = len(c["topics"])
    if c["identical"]:
        return f"{what:<10}IDENTICAL: {c['messages']:,} messages on {n_topics} topics, bit for bit (MACs aside)"
    bad = [t for t, p in c["topics"].items() if p["differing"] or p["missing"] or p["extra"]]
    lines = [f"{what:<10}DIFFER on {len(bad)} of {n_topics} topics ({c['messages']:,} message pairs compared)"]
    f = c["first_divergence"]
    lines.append(
        f"  first divergence  {f['topic']} at t = {f['t_s']:.3f} s: "
        + (
            f"{f['field']} recorded {f['recorded']!r}, new {f['new']!r}"
            if f["field"]
            else f"recorded {f['recorded']}, new {f['new']}"
        )
    )
    for t in bad:
        p = c["topics"][t]
        if p["missing"] or p["extra"]:
            lines.append(f"  {t}: {p['missing']} recorded messages not published, {p['extra']} published not recorded")
    if c["differences"]:
        lines.append(f"  {'topic / field':<58}{'differ':>9}{'of':>7}{'p50 |d|':>11}{'p99 |d|':>11}{'max |d|':>11}")
        for r in c["differences"]:
            name = f"{r['topic']} {r['field']}"
            nums = "".join(f"{r[k]:>11.4g}" for k in ("p50_abs", "p99_abs", "max_abs")) if "max_abs" in r else ""
            odd = f"  ({r['not_numeric']} with no numeric difference)" if r.get("not_numeric") else ""
            lines.append(f"  {name:<58}{r['differing']:>9}{r['compared']:>7}{nums}{odd}")
        lines.append("  (|d| = |new - recorded| over the pairs compared with a numeric difference, the equal ones 0)")
    return "\n".join(lines)


# --- the run ---------------------------------------------------------------------------------
def summarise(p: Plan, bag: Path, wall_s: float) -> dict[str, Any]:
    """The rehearsal's summary: what ran, whether it held real time and recorded everything, and
    the two comparisons (outputs; and the fed topics, the replay's own check)."""
    from . import summary

    stats = bag / "stats"
    v = p.sc.values
    out: dict[str, Any] = {
        "rehearsal_of": str(p.recorded),
        "scenario": p.sc.name,
        "system": v["system"],
        "mode": v["mode"],
        "overrides": p.overrides,
        "recorded_mode": p.recorded_mode,
        "exact": p.exact,  # (a difference is a divergence of the stack, exit 5; else not_exact says why not)
        "not_exact": p.not_exact,
        "recorded_deviations": p.deviations,
        "recorded_params": p.recorded_params,
        "params_not_recorded": p.missing_params,
        "steps": p.n_steps,
        "duration_s": p.until_ns / 1e9,
        "wall_s": round(wall_s, 2),
        "recording": summary.recording_check(bag, stats),
        "outputs": compare(p.recorded, bag, p.outputs, p.until_ns),
        "fed": compare(p.recorded, bag, p.fed, p.until_ns),
    }
    if v["mode"] == "realtime":
        out["realtime"] = summary.realtime_check(p.sc, stats, owner=SOURCE)
    return out


def judge(p: Plan) -> Any:
    """The launcher's last word on a rehearsal (before summary.json is written): exit DIVERGED when
    the outputs of an exact rehearsal (Plan.exact) differ from the recorded ones."""

    def on(result: Any) -> None:
        s = result.summary
        if result.exit_code == 0 and s is not None and p.exact and not s["outputs"]["identical"]:
            result.exit_code = DIVERGED
            result.reason = "the outputs differ from the recorded ones (in lockstep: the control stack changed)"

    return on


def format_summary(s: dict[str, Any]) -> str:
    from .summary import latency_text, realtime_text

    lines = [
        f"rehearsal of {s['rehearsal_of']} ({s['scenario']}, {s['system']}), {s['mode']}, {s['steps']} steps "
        f"({s['duration_s']:.2f} s) in {s['wall_s']:.1f} s wall"
        + (f"; overrides: {' '.join(s['overrides'])}" if s["overrides"] else ""),
        format_comparison("outputs", s["outputs"]),
        *(
            [f"          ({s['not_exact']}: differences are expected, not a divergence of the stack)"]
            if not s["exact"] and not s["outputs"]["identical"]
            else []
        ),
        *[f"          (kept as recorded: {d}; --param changes it)" for d in s["recorded_deviations"]],
        *(
            [f"          (no recorded parameters for {', '.join(s['params_not_recorded'])}: the scenario's taken)"]
            if s["params_not_recorded"]
            else []
        ),
        format_comparison("fed", s["fed"]),
    ]
    rt = s.get("realtime")
    if rt is not None and rt.get("held") is not None:
        lines.append(("real time held: " if rt["held"] else "DEADLINES missed: ") + realtime_text(rt))
    if rt is not None and rt.get("input_latency_ms", {}).get("n"):
        lines.append("latency   " + latency_text(rt))
    return "\n".join(lines)
