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
latency status also counts its answers against the steps that came due (published a step period
before) in the window: a due step unanswered is WARN; a node that has owed an answer for
SILENT_AFTER_S (at least SILENT_AFTER_STEPS steps) of wall time with none since is silent - hung,
or its answers lost on the way - (ERROR, as a node lost: its publisher gone). A node whose state
worsens between two statuses (ok -> late: it owes a step that came due; -> silent) does not wait
for the next: worse() says so at the step it happens, and the owner publishes at once - a status a
second apart would otherwise be what the supervisors' detection waits on."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# A node's state in the clock owner's latency status (value "state"): the supervisors read it
NODE_STATES = ("ok", "late", "lost", "silent")
SILENT_AFTER_S, SILENT_AFTER_STEPS = 0.5, 10  # silent: owing an answer this long (wall), at least that many steps
KEEP_STEPS = 1000  # the steps whose publication times the owner keeps
LATENCY_OF = (
    ": latency of "  # the owner's per-node status names: "<owner>: latency of <node>" (its readers split on it)
)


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
        self.answers: dict[str, set[int]] = {t: set() for t in nodes}  # the steps each answered (recent)
        self.last_answer: dict[str, int] = {t: -1 for t in nodes}  # the latest step each answered
        self.pending: list[int] = []  # steps published, not yet judged by a status (not yet due)
        self.latest = -1  # the latest step published (those kept: latest - KEEP_STEPS + 1 .. latest)
        # what each node owed at the last status (NODE_STATES index of _state_now; "silent" for a lost
        # one): worse() compares with it - not with the status's state, which a window's slow answer
        # alone can make "late" while the node owes nothing
        self.reported: dict[str, int] = {t: 0 for t in nodes}
        # a node that owes the answer to a step published this long ago, with none since, is silent
        self.silent_after_s = max(SILENT_AFTER_S, SILENT_AFTER_STEPS * dt_s)

    def published(self, k: int, now: float) -> None:
        self.published_at[k] = now
        self.latest = max(self.latest, k)
        self.pending.append(k)
        old = k - KEEP_STEPS  # (an answer that many steps late is lost anyway)
        self.published_at.pop(old, None)
        for a in self.answers.values():
            a.discard(old)

    def answered(self, topic: str, k: int, now: float) -> None:
        t0 = self.published_at.get(k)
        if t0 is not None and topic in self.latency:
            self.latency[topic].add(now - t0)
            self.answers[topic].add(k)
            self.last_answer[topic] = max(self.last_answer[topic], k)

    def owed_since(self, topic: str) -> float | None:
        """When the step the node owes its next answer to was published (None: it owes none)."""
        k = max(self.last_answer[topic] + 1, self.latest - KEEP_STEPS + 1)
        return self.published_at.get(k) if k <= self.latest else None

    def _state_now(self, topic: str, now: float) -> int:
        """The node's state from what it owes alone (NODE_STATES index; "lost" is the owner's word)."""
        owed = self.owed_since(topic)
        if owed is None or now - owed < self.dt_s:
            return 0
        return 3 if now - owed >= self.silent_after_s else 1

    def worse(self, now: float) -> bool:
        """Whether a node owes more now than its last status said (ok -> late, or -> silent): a
        status is due at once. Each step, in the owner, O(nodes)."""
        return any(self._state_now(t, now) > self.reported[t] for t in self.latency)

    def statuses(self, owner: str, lost: set[str], now: float | None = None) -> list[DiagnosticStatus]:
        """Each node's status at wall time `now`, over the steps that came due (published at least a
        step period before) since the last call: ERROR lost (its publisher gone) or silent (it has
        owed the answer to a step for silent_after_s, and answered nothing since - hung, or its
        answers lost); WARN answers later than a step, or a due step unanswered; OK otherwise.
        Judged on wall time from each step's publication, so neither a status just after a step
        nor one after the owner itself stalled (a burst of steps not yet answered) blames a node.
        Values: its topic, its state (NODE_STATES), the latency distribution, the steps that came
        due and those it left unanswered."""
        now = time.monotonic() if now is None else now
        due = [k for k in self.pending if self.published_at.get(k, now) <= now - self.dt_s]
        self.pending = [k for k in self.pending if k not in set(due)]
        out = []
        for topic, s in self.latency.items():
            node = self.node_of[topic]
            d = distribution_ms(s.window(), self.dt_s)
            late = d.get("over_deadline", 0)
            missing = sum(1 for k in due if k not in self.answers[topic])
            owed = self.owed_since(topic)
            if node in lost:
                state, level, msg = "lost", ERROR, "lost: no longer answers (its fail-safe applies)"
            elif owed is not None and now - owed >= self.silent_after_s:
                state, level = "silent", ERROR
                msg = f"silent: no answer for {now - owed:.2f} s while steps were due (hung, or its answers lost)"
            elif late or missing:
                words = [f"{late} answers later than a step"] if late else []
                words += [f"{missing} of {len(due)} steps unanswered"] if missing else []
                state, level, msg = "late", WARN, ", ".join(words)
            else:
                state, level, msg = "ok", OK, "answers within its step"
            self.reported[topic] = 3 if node in lost else self._state_now(topic, now)
            values = {"topic": topic, "state": state, **_flat("latency", d), "steps": len(due), "unanswered": missing}
            out.append(status(level, f"{owner}{LATENCY_OF}{node}", msg, values))
        return out

    def stats(self) -> dict[str, Any]:
        per_node = {self.node_of[t]: distribution_ms(s.values, self.dt_s) for t, s in self.latency.items()}
        pooled = [v for t, s in self.latency.items() if t in self.inputs for v in s.values]
        return {"latency_ms": per_node, "input_latency_ms": distribution_ms(pooled, self.dt_s)}
