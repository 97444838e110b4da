"""The scenario's injected faults (`faults:`, checked by hmr.schema.fault_list) handed to the nodes
that apply them: the sensors node the position sensor's and the load cells' (sim_nodes/models/
faults.py), the plant its own (a line that parts, a supply lost: the same module), each valve node
its own (control_nodes/core/valve.py). docs/faults.md."""

from __future__ import annotations

import json
from typing import Any

from sim_nodes.models.faults import PLANT_TARGETED, SENSOR_KINDS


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
