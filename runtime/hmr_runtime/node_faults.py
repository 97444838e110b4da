"""Injected faults of a node's process (issue 11 item 5): what the scenario's `faults:` list does
to the node it names (target: the node's name), at its first output stamped at or after the start
(every output of the steps before it is out).

| kind | what the node then does |
|---|---|
| node_crash | its process dies at once (SIGKILL: no flush, no stats, as a segfault or the OOM killer) |
| node_hang | it stops: takes nothing more, answers nothing more, to the end (it still stops on SIGINT) |

A node applies its own (hmr_runtime.node.GraphNode, parameter node_faults_json), so they act
through the DDS graph only: an in-process run has no processes to kill (hmr.inprocess refuses
them). Pure: the node acts on what `due` returns."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

NODE_KINDS: dict[str, tuple[str, ...]] = {"node_crash": (), "node_hang": ()}


@dataclass(frozen=True)
class NodeFault:
    kind: str
    start_ns: int


def parse(text: str) -> list[NodeFault]:
    """The node_faults_json parameter -> faults, every field checked (a parameter file is input)."""
    try:
        raw: Any = json.loads(text) if text else []
    except json.JSONDecodeError as e:
        raise ValueError(f"node_faults_json: not JSON ({e})") from None
    if not isinstance(raw, list):
        raise ValueError("node_faults_json: expected a list of faults")
    out = []
    for i, f in enumerate(raw):
        kind = f.get("kind") if isinstance(f, dict) else None
        if kind not in NODE_KINDS:
            raise ValueError(f"node_faults_json[{i}]: kind must be one of {', '.join(NODE_KINDS)}")
        start = f.get("start_s")
        if isinstance(start, bool) or not isinstance(start, int | float) or not math.isfinite(start) or start < 0:
            raise ValueError(f"node_faults_json[{i}] ({kind}): needs start_s >= 0")
        if f.get("end_s") is not None:
            raise ValueError(f"node_faults_json[{i}] ({kind}): lasts to the end of the run (no end_s)")
        if f.get("params"):
            raise ValueError(f"node_faults_json[{i}] ({kind}): takes no parameters")
        out.append(NodeFault(kind, int(round(start * 1e9))))
    return out


def due(faults: list[NodeFault], t_ns: int) -> NodeFault | None:
    """The first fault (in list order) whose start is at or before an input stamped t_ns."""
    return next((f for f in faults if f.start_ns <= t_ns), None)
