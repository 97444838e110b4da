"""The scenario's injected faults (`faults:`, checked by hmr.schema.fault_list) handed to the nodes
that apply them: the sensors node the position sensor's and the load cells' (sim_nodes/models/
faults.py), the plant its own (a line that parts, a supply lost: the same module), each valve node
its own (control_nodes/core/valve.py). docs/faults.md."""

from __future__ import annotations

import json
from typing import Any

from hmr_runtime.link_faults import LINK_KINDS, on_grid
from sim_nodes.models.faults import PLANT_TARGETED, POSITION_KINDS, SENSOR_KINDS

# where a fault that names no target or topic acts (its marker's hardware_id on /sim/faults)
WHERE = {**{k: "position sensor" for k in POSITION_KINDS}, "supply_loss": "supply"}


def faults_json(faults: list[dict[str, Any]], kinds: Any = SENSOR_KINDS, target: str | None = None) -> str:
    """The scenario's faults of these kinds (and, given, this target) as a node's `faults_json`
    parameter, each with its window (a fault without duration_s: end_s null, to the end): the
    sensors node takes the instruments' (the position sensor's, the load cells'), each valve node
    its own."""
    out = []
    for f in faults:
        if f["kind"] not in kinds or (target is not None and f.get("target") != target):
            continue
        end = f["t_s"] + f["duration_s"] if "duration_s" in f else None  # (null: to the end of the run)
        params = {k: v for k, v in f.items() if k not in ("kind", "t_s", "duration_s", "target")}
        g = {"kind": f["kind"], "start_s": f["t_s"], "end_s": end, "params": params}
        if "target" in f and (f["kind"] in SENSOR_KINDS or f["kind"] in PLANT_TARGETED):
            g["target"] = f["target"]  # (a load cell's, a line's: the sensors node, the plant apply it there)
        out.append(g)
    return json.dumps(out)


def markers_json(faults: list[dict[str, Any]], dt_ns: int, rate_hz: float) -> str:
    """Every fault of the scenario's list as the plant's `fault_markers_json` (sim_nodes.models.
    faults.Marker: the ground truth it publishes on /sim/faults): its index, kind, where it acts,
    its window [start_ns, end_ns) as the node that applies it reads it (a topic's faults on the
    exchange steps' grid, hmr_runtime.link_faults.on_grid; the others from the times rounded to
    nanoseconds, as faults_json and the node faults give them) and its parameters."""
    out = []
    for i, f in enumerate(faults):
        kind = f["kind"]
        where = f.get("target") or f.get("topic") or WHERE.get(kind)
        if not where:
            raise ValueError(f"faults[{i}] ({kind}): acts on no target or topic, and has no place of its own (WHERE)")
        params = {k: v for k, v in f.items() if k not in ("kind", "t_s", "duration_s", "target", "topic")}
        if kind in LINK_KINDS:
            start = on_grid(f["t_s"], dt_ns, rate_hz)
            end = on_grid(f["t_s"] + f["duration_s"], dt_ns, rate_hz) if "duration_s" in f else None
        else:
            start = int(round(f["t_s"] * 1e9))
            end = int(round((f["t_s"] + f["duration_s"]) * 1e9)) if "duration_s" in f else None
        out.append({"index": i, "kind": kind, "where": where, "start_ns": start, "end_ns": end, "params": params})
    return json.dumps(out)
