"""The bag source of a rehearsal (`hmr rehearse`): stands in for the plant and the sensors.

Each step it publishes what the plant and the sensors published for that step in the recorded bag
(/clock, /sim/state, the measurements, the line, actuator and damper states), then waits for the
control stack's answers - the same stepper, barrier, start gate, timeouts and reports as the plant
(hmr_runtime.lockstep: a hardware stand-in that publishes measured states keeps the clock). In
real time it steps on the wall clock and counts the answers that miss their step's deadline.

Messages of an authenticated type are signed again with this run's secret (the recorded run's is
gone): the same bytes but the MAC. The others go out as recorded, byte for byte."""

from __future__ import annotations

import sys
from collections import deque
from pathlib import Path
from typing import Any

from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from hmr_runtime import auth
from hmr_runtime.lockstep import Answer, Lockstep
from hmr_runtime.node import GraphNode, main_for, message_type, stamp_ns
from hmr_runtime.params import BOOLS, FLOAT, INT, STR, STRS, ParamSpec, records

from .recorder.bag import read_raw

NAME = "source"
PARAMS: ParamSpec = {
    "bag_dir": STR,  # the recorded bag
    "topics": STRS,  # what it feeds, in publishing order within a step
    "topic_types": STRS,
    "dt_s": FLOAT,
    "n_steps": INT,
    "mode": STR,
    "lockstep_timeout_s": FLOAT,
    "startup_timeout_s": FLOAT,
    "step_budget_s": FLOAT,
    "barrier_nodes": STRS,
    "barrier_topics": STRS,
    "barrier_types": STRS,
    "barrier_fail_safe": BOOLS,
    "ready_nodes": STRS,
    # the answers that are the plant's inputs (their latency: state -> valve), comma-separated (a
    # params file cannot type an empty array: the standard system has none)
    "input_topics": STR,
}


class BagGap(Exception):
    """The bag does not hold one message per fed topic for a step (cut off, or messages dropped)."""


def stamp_of(msg: Any) -> int:
    return stamp_ns(msg.clock if isinstance(msg, Clock) else msg.header.stamp)


class StepFeed:
    """The recorded messages of the fed topics, step by step, read from the bag as they are needed
    (a bounded look-ahead: every fed topic has one message per step)."""

    def __init__(self, bag_dir: str | Path, topics: list[str], types: list[str], dt_ns: int) -> None:
        self.topics = list(topics)
        self.cls = {t: message_type(ty) for t, ty in zip(topics, types, strict=True)}
        self.dt_ns = dt_ns
        self._it = read_raw(bag_dir, set(topics))
        self._pending: dict[str, deque[tuple[int, Any, bytes]]] = {t: deque() for t in topics}
        self._done = False

    def _pull(self) -> None:
        m = next(self._it, None)
        if m is None:
            self._done = True
            return
        msg: Any = deserialize_message(m.data, self.cls[m.topic])
        ns = stamp_of(msg)
        k, off = divmod(ns, self.dt_ns)
        if off:
            raise BagGap(f"{m.topic}: a message stamped {ns / 1e9:.9f} s, not on a step of {self.dt_ns / 1e9:g} s")
        self._pending[m.topic].append((k, msg, m.data))

    def step(self, k: int) -> list[tuple[str, Any, bytes]]:
        """(topic, message, recorded bytes) of step k, in the order of `topics`."""
        while not self._done and any(not q or q[-1][0] <= k for q in self._pending.values()):
            self._pull()
        out = []
        for t in self.topics:
            q = self._pending[t]
            if not q or q[0][0] > k:
                raise BagGap(f"the bag has no message on {t} for step {k} (t = {k * self.dt_ns / 1e9:.3f} s)")
            s, msg, data = q.popleft()
            if s < k or (q and q[0][0] == k):
                raise BagGap(f"the bag has two messages on {t} for step {max(s, k)}")
            out.append((t, msg, data))
        return out


class SourceNode(GraphNode):
    def __init__(self) -> None:
        super().__init__(NAME, PARAMS)
        p = self.p
        self.dt_ns = int(round(p["dt_s"] * 1e9))
        topics, types = list(p["topics"]), list(p["topic_types"])
        self.signed = {t for t, ty in zip(topics, types, strict=True) if auth.authenticated(ty)}
        for t, ty in zip(topics, types, strict=True):
            self.publisher(t, message_type(ty))
        self.feed = StepFeed(p["bag_dir"], topics, types, self.dt_ns)
        barrier = [
            Answer(*row)
            for row in records(NAME, p, "barrier_nodes", "barrier_topics", "barrier_types", "barrier_fail_safe")
        ]
        self.stepper = Lockstep(
            self,
            barrier,
            list(p["ready_nodes"]),
            step_timeout_s=p["lockstep_timeout_s"],
            startup_timeout_s=p["startup_timeout_s"],
            dt_s=p["dt_s"],
            step_budget_s=p["step_budget_s"],
        )
        self.rejected = self.stepper.rejected
        self.stepper.input_topics = {t for t in p["input_topics"].split(",") if t}
        self.taken: dict[str, set[int]] = {}  # input topic -> the steps it answered (at any time)
        for t in self.stepper.input_topics:
            self.stepper.handle(t, self._taker(t))

    def _taker(self, topic: str) -> Any:
        steps = self.taken.setdefault(topic, set())

        def take(msg: Any) -> None:
            steps.add(stamp_of(msg) // self.dt_ns)

        return take

    def reject_input(self, topic: str, why: str) -> None:
        self.stepper.reject(topic, why)

    def publish_state(self, t_ns: int) -> None:
        for topic, msg, data in self.feed.step(t_ns // self.dt_ns):  # (BagGap: the run's fault, run())
            self.publish(topic, msg if topic in self.signed else data)  # (signed anew / as recorded)

    def _advance(self, k: int, t_ns: int) -> str | None:
        return None  # the next step is the bag's

    def _late(self, t_ns: int) -> int:
        """Real time: the plant's inputs (the valves' answers) of step t_ns not in by its deadline -
        what the plant counts, so that a rehearsal's deadlines mean what a run's do."""
        answers = self.stepper.answers
        live = {a.topic for a in self.stepper.barrier}
        return sum(1 for t in self.stepper.input_topics if t in live and answers.get(t, -1) < t_ns)

    def extra_stats(self) -> dict[str, Any]:
        if self.p["mode"] != "realtime":
            return {}
        rt: dict[str, Any] = self.stepper.realtime_stats()
        # an input of a step that never arrived at all (not late: lost), a lost node's aside; of the
        # steps that had a deadline (0 .. steps - 1: the last one's answer may come after the run)
        live = {a.topic for a in self.stepper.barrier}
        steps = rt["steps"]
        rt["lost_inputs"] = sum(
            steps - len({k for k in self.taken[t] if k < steps}) for t in self.stepper.input_topics if t in live
        )
        return {"realtime": rt}

    def run(self) -> int:
        try:
            return self.stepper.run(
                int(self.p["n_steps"]), self.p["mode"] == "realtime", self.publish_state, self._advance, self._late
            )
        except BagGap as e:
            return self.stepper.fault(f"{self.p['bag_dir']}: {e}", NAME)


def main(args: list[str] | None = None) -> None:
    main_for(SourceNode, args)


if __name__ == "__main__":
    main(sys.argv)
