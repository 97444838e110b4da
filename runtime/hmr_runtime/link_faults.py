"""Injected faults of a topic's messages (issue 11 item 5): what the scenario's `faults:` list does
to the messages of the topic it names, between its start and its end, as every subscriber of the
topic receives them (the network between the nodes, or a HIL rig's fieldbus).

| kind | what each subscriber then receives, at each message of the topic |
|---|---|
| message_delay | the message published delay_s earlier (the newest at or before now - delay_s) |
| message_loss | with the probability, nothing new: it keeps the last message it received |
| topic_blackout | nothing new, at every message: it keeps the last message it received |

Emulated at each subscriber of the control stack (hmr_runtime.node.GraphNode, parameter
link_faults_json; not the simulator's plant and sensors nodes: their inputs are the physics, not
a link), in lockstep, as a receiver that samples its inputs at each step sees its link: at every
step it has a message - the one the link delivered last - whose age (now minus the stamp it was
published with) the node knows, and whether it is one it had already (Link.repeated). So a
lockstep run does not stall on a lost message and repeats exactly: a message's loss is drawn
from (seed, the fault's index, the message's stamp), the same for every subscriber. The message
handed on is a copy stamped now (the step it is used in: a node's stamp joins fire on it); its
age is kept beside it (Link.age_ns), and a node whose input is older than max_age_ns (two
exchange steps) treats the input as stale (the managed nodes: their safe output; the supervisor:
a fault).

A delay never goes back in time: as it starts, nothing newer than the last message comes for
delay_s (the message held, its age growing a step at a time, to delay_s); as it ends, the
receiver gets the newest again. A fault's window is [start, end) in integer nanoseconds of sim
time, end none: to the end of the run; several on one topic: the first (in list order) whose
window holds the message decides. The first message of a topic is always delivered (there is
nothing older to keep). Pure."""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections import deque
from dataclasses import dataclass
from typing import Any

# kind -> its parameters (each a number; hmr.schema gives the bounds); every kind names its `topic`
LINK_KINDS: dict[str, tuple[str, ...]] = {
    "message_delay": ("delay_s",),
    "message_loss": ("probability",),
    "topic_blackout": (),
}
MAX_DELAY_S = 10.0
# An input older than this many exchange steps (control periods) is stale: the nodes' guard and the
# supervisor's age limits (the detection bound: two control periods)
MAX_AGE_STEPS = 2


def max_age_ns(dt_s: float) -> int:
    """The age past which an input is stale, in integer nanoseconds (ages are whole steps of
    round(dt_s * 1e9): compared as integers, 2 held steps are never past it at any rate)."""
    return MAX_AGE_STEPS * int(round(dt_s * 1e9))


@dataclass(frozen=True)
class LinkFault:
    kind: str
    topic: str
    index: int  # its place in the scenario's list (its loss draws' stream)
    start_ns: int
    end_ns: int | None
    delay_ns: int = 0
    probability: float = 0.0

    def holds(self, t_ns: int) -> bool:
        return self.start_ns <= t_ns and (self.end_ns is None or t_ns < self.end_ns)


def _number(f: dict[str, Any], key: str, where: str) -> float:
    x = f.get(key)
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ValueError(f"{where}: needs {key}, a finite number")
    return float(x)


FAULT_KEYS = {"kind", "topic", "index", "start_ns", "end_ns", "params"}


def _ns(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x >= 0


def on_grid(t_s: float, dt_ns: int, rate_hz: float) -> int:
    """The stamp of the first exchange step at or after t_s (stamps are k x dt_ns: a time given in
    seconds, rounded to nanoseconds, can fall a hair past its step at a rate like 30 Hz)."""
    return math.ceil(t_s * rate_hz - 1e-9) * dt_ns


def parse(text: str) -> tuple[int, int, list[LinkFault]]:
    """The link_faults_json parameter -> (max_age_ns, seed, faults), every field checked (a
    parameter file is input): {"max_age_ns": n, "seed": n, "faults": [{kind, topic, index,
    start_ns, end_ns (null: to the end), params: {delay_ns | probability}}]}, the times on the
    exchange steps' grid (hmr.graph puts them there); empty: (0, 0, [])."""
    if not text:
        return 0, 0, []
    try:
        raw: Any = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"link_faults_json: not JSON ({e})") from None
    if (
        not isinstance(raw, dict)
        or not isinstance(raw.get("faults"), list)
        or set(raw) != {"max_age_ns", "seed", "faults"}
    ):
        raise ValueError("link_faults_json: expected exactly {max_age_ns, seed, faults: [...]}")
    max_age = raw["max_age_ns"]
    if isinstance(max_age, bool) or not isinstance(max_age, int) or max_age <= 0:
        raise ValueError("link_faults_json: max_age_ns must be an integer > 0")
    seed = raw.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError("link_faults_json: seed must be an integer >= 0")
    out: list[LinkFault] = []
    for i, f in enumerate(raw["faults"]):
        kind = f.get("kind") if isinstance(f, dict) else None
        if kind not in LINK_KINDS:
            raise ValueError(f"link_faults_json.faults[{i}]: kind must be one of {', '.join(LINK_KINDS)}")
        where = f"link_faults_json.faults[{i}] ({kind})"
        if set(f) - FAULT_KEYS:
            raise ValueError(f"{where}: unknown keys {sorted(set(f) - FAULT_KEYS)}")
        topic, index = f.get("topic"), f.get("index")
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise ValueError(f"{where}: needs topic, an absolute topic name")
        if isinstance(index, bool) or not isinstance(index, int) or index < 0 or index in {g.index for g in out}:
            raise ValueError(f"{where}: needs index, an integer >= 0 of its own")
        start, end = f.get("start_ns"), f.get("end_ns")
        if not _ns(start) or (end is not None and (not _ns(end) or end <= start)):
            raise ValueError(f"{where}: needs integers 0 <= start_ns < end_ns (end_ns null: to the end)")
        params = f.get("params", {})
        want = ["delay_ns" if n == "delay_s" else n for n in LINK_KINDS[kind]]
        if not isinstance(params, dict) or set(params) != set(want):
            raise ValueError(f"{where}: params must be exactly {want}")
        delay, probability = 0, 0.0
        if kind == "message_delay":
            delay = params["delay_ns"]
            if not _ns(delay) or not 0 < delay <= MAX_DELAY_S * 1e9:
                raise ValueError(f"{where}: delay_ns must be an integer in (0, {MAX_DELAY_S:g} s]")
        if kind == "message_loss":
            probability = _number(params, "probability", where)
            if not 0 <= probability <= 1:
                raise ValueError(f"{where}: probability must be in 0 .. 1")
        out.append(LinkFault(kind, topic, index, start, end, delay, probability))
    return max_age, seed, out


def lost(seed: int, index: int, stamp_ns: int, probability: float) -> bool:
    """Is the message stamped stamp_ns lost by the fault `index` of probability p? (A uniform draw
    from a hash of (seed, index, stamp): the same at every subscriber, in every run.)"""
    if probability >= 1.0:
        return True
    h = hashlib.blake2b(f"{seed}/{index}/{stamp_ns}".encode(), digest_size=8).digest()
    return int.from_bytes(h, "little") / 2.0**64 < probability


class Link:
    """One topic's faults at one subscriber: `take(stamp_ns, msg)` -> the message to hand on (msg
    itself outside every fault; else a copy, stamped stamp_ns, of the one the link delivers) and
    sets `age_ns` (now minus the stamp it was published with), `repeated` (it is the message the
    link delivered last, again) and `kind` (the fault acting, "" none). `restamp(msg, ns)` stamps
    a copy."""

    def __init__(self, faults: list[LinkFault], seed: int, restamp: Any) -> None:
        if not faults or len({f.topic for f in faults}) != 1:
            raise ValueError("Link: needs the faults of one topic")
        self.faults = faults
        self.seed = seed
        self.restamp = restamp
        self.delay_ns = max(f.delay_ns for f in faults)
        self._past: deque[tuple[int, Any]] = deque()  # (stamp, message): the last delay_ns of them
        self._last: tuple[int, Any] | None = None  # the last delivered (its own stamp, the message)
        self.age_ns = 0
        self.repeated = False
        self.kind = ""
        self.lost = 0  # messages lost (kept the last instead)
        self.delayed = 0  # messages handed on late (or the last again, as a delay starts)

    def take(self, stamp_ns: int, msg: Any) -> Any:
        if self.delay_ns:  # (kept for the longest delay on the topic)
            self._past.append((stamp_ns, msg))
            while len(self._past) > 1 and self._past[1][0] <= stamp_ns - self.delay_ns:
                self._past.popleft()
        f = next((f for f in self.faults if f.holds(stamp_ns)), None)
        self.kind = "" if f is None else f.kind
        out: tuple[int, Any] = (stamp_ns, msg)
        last = self._last
        if f is not None and last is not None:
            if f.kind == "message_delay":
                cut = stamp_ns - f.delay_ns  # (this fault's delay: the newest published at or before it)
                due = next((m for m in reversed(self._past) if m[0] <= cut), None)
                # never back in time: as the delay starts, nothing newer than the last has come yet
                out = due if due is not None and due[0] > last[0] else last
                self.delayed += 1
            elif lost(self.seed, f.index, stamp_ns, 1.0 if f.kind == "topic_blackout" else f.probability):
                out = last
                self.lost += 1
        self.repeated = last is not None and out[0] == last[0]
        self._last = out
        self.age_ns = stamp_ns - out[0]
        return msg if out[0] == stamp_ns else self.restamp(copy.deepcopy(out[1]), stamp_ns)
