"""Deadline statistics of a real-time run, published on /diagnostics (diagnostic_msgs, the standard
topic) and written to each node's end-of-run stats.

Two views, each measured on one clock in one process (CLOCK_MONOTONIC):

- **The chain latency** (Lockstep, in the clock owner): for every node of the barrier, the wall
  time from the owner publishing step k's state to that node's answer for step k arriving back.
  For a valve driver that is sensor sample -> estimator -> allocator -> actuator controller ->
  valve command -> valve state: the latency of the whole loop, as the plant sees it.
- **A node's own timing** (GraphNode): per output, the time from the start of the callback that
  produced it (the input's arrival) to its publication - the node's processing time - and the
  interval between successive outputs (period, and its jitter: their standard deviation).

An output or an answer later than one step period is an overrun. Each status on /diagnostics holds
the window since the last one; the end-of-run stats the whole run: p50 / p99 / max in ms. A node's
latency status also counts its answers against the steps published in the window: a node that
answers fewer is missing steps (WARN), one that answers none of two or more is silent - hung, or
its answers lost on the way - (ERROR, as a node lost: its publisher gone)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# A node's state in the clock owner's latency status (value "state"): the supervisors read it
NODE_STATES = ("ok", "late", "lost", "silent")


def distribution_ms(samples: list[float], deadline_s: float | None = None) -> dict[str, Any]:
    """p50 / p99 / max (ms) of samples in seconds, their count, and how many exceed deadline_s."""
    if not samples:
        return {"n": 0}
    a = np.asarray(samples) * 1e3
    out: dict[str, Any] = {
        "n": int(a.size),
        "p50": round(float(np.percentile(a, 50)), 3),
        "p99": round(float(np.percentile(a, 99)), 3),
        "max": round(float(a.max()), 3),
    }
    if deadline_s is not None:
        out["over_deadline"] = int(np.count_nonzero(a > deadline_s * 1e3))
    return out


def status(level: bytes, name: str, message: str, values: dict[str, Any]) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id="hmr",
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )


@dataclass
class Samples:
    """A run's samples, and where the current window starts."""

    values: list[float] = field(default_factory=list)
    window_from: int = 0

    def add(self, v: float) -> None:
        self.values.append(v)

    def window(self) -> list[float]:
        w = self.values[self.window_from :]
        self.window_from = len(self.values)
        return w


def _flat(prefix: str, d: dict[str, Any]) -> dict[str, Any]:
    return {f"{prefix}_{k}" + ("_ms" if k in ("p50", "p99", "max") else ""): v for k, v in d.items()}


class NodeTiming:
    """A node's own processing time and output period (see the module's docstring)."""

    def __init__(self, deadline_s: float) -> None:
        self.deadline_s = deadline_s
        self.callback_t0: float | None = None  # when the callback now running started
        self.processing = Samples()
        self.intervals = Samples()
        self._last: dict[str, float] = {}

    def output(self, topic: str, now: float) -> None:
        if self.callback_t0 is not None:
            self.processing.add(now - self.callback_t0)
        last = self._last.get(topic)
        if last is not None:
            self.intervals.add(now - last)
        self._last[topic] = now

    def status(self, name: str) -> DiagnosticStatus:
        proc = distribution_ms(self.processing.window(), self.deadline_s)
        iv = self.intervals.window()
        values = {**_flat("processing", proc)}
        if iv:
            values["period_ms"] = round(float(np.mean(iv)) * 1e3, 3)
            values["jitter_ms"] = round(float(np.std(iv)) * 1e3, 3)
        values["deadline_ms"] = round(self.deadline_s * 1e3, 3)
        late = proc.get("over_deadline", 0)
        msg = f"{late} outputs took longer than a step" if late else "within its deadline"
        return status(WARN if late else OK, name, msg, values)

    def stats(self) -> dict[str, Any]:
        iv = self.intervals.values
        return {
            "processing_ms": distribution_ms(self.processing.values, self.deadline_s),
            "period_ms": round(float(np.mean(iv)) * 1e3, 3) if iv else None,
            "jitter_ms": round(float(np.std(iv)) * 1e3, 3) if iv else None,
        }


class ChainTiming:
    """The clock owner's measure of each barrier node's answer latency (see the module's docstring)."""

    def __init__(self, dt_s: float, nodes: dict[str, str], inputs: set[str]) -> None:
        self.dt_s = dt_s
        self.node_of = dict(nodes)  # answer topic -> node
        self.inputs = set(inputs)  # the answer topics that are the owner's inputs (the valves)
        self.published_at: dict[int, float] = {}  # step -> when its state went out
        self.latency: dict[str, Samples] = {t: Samples() for t in nodes}
        self.window_steps = 0  # steps published since the last statuses

    def published(self, k: int, now: float) -> None:
        self.published_at[k] = now
        self.window_steps += 1
        self.published_at.pop(k - 1000, None)  # (an answer 1000 steps late is lost anyway)

    def answered(self, topic: str, k: int, now: float) -> None:
        t0 = self.published_at.get(k)
        if t0 is not None and topic in self.latency:
            self.latency[topic].add(now - t0)

    def statuses(self, owner: str, lost: set[str]) -> list[DiagnosticStatus]:
        """Each node's status over the window since the last call: ERROR lost (its publisher gone)
        or silent (no answer to any of two or more steps published); WARN answers late, or more
        than one step unanswered (the step in flight aside); OK otherwise. Values: its topic, its
        state (NODE_STATES), the latency distribution, the steps published and those it left
        unanswered in the window."""
        out = []
        steps, self.window_steps = self.window_steps, 0
        for topic, s in self.latency.items():
            node = self.node_of[topic]
            d = distribution_ms(s.window(), self.dt_s)
            late, missing = d.get("over_deadline", 0), max(0, steps - d["n"] - 1)
            if node in lost:
                state, level, msg = "lost", ERROR, "lost: no longer answers (its fail-safe applies)"
            elif d["n"] == 0 and steps >= 2:
                state, level = "silent", ERROR
                msg = f"silent: no answer to the last {steps} steps (hung, or its answers lost)"
            elif late or missing:
                words = [f"{late} answers later than a step"] if late else []
                words += [f"{missing} of {steps} steps unanswered"] if missing else []
                state, level, msg = "late", WARN, ", ".join(words)
            else:
                state, level, msg = "ok", OK, "answers within its step"
            values = {"topic": topic, "state": state, **_flat("latency", d), "steps": steps, "unanswered": missing}
            out.append(status(level, f"{owner}: latency of {node}", msg, values))
        return out

    def stats(self) -> dict[str, Any]:
        per_node = {self.node_of[t]: distribution_ms(s.values, self.dt_s) for t, s in self.latency.items()}
        pooled = [v for t, s in self.latency.items() if t in self.inputs for v in s.values]
        return {"latency_ms": per_node, "input_latency_ms": distribution_ms(pooled, self.dt_s)}
