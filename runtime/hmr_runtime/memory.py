"""The in-memory transport: a whole graph of GraphNodes in one process, no DDS, no rclpy context.

Each node is its real class - its own __init__, parameters, callbacks, fire/answer rules - made
inside a MemoryBus; its publishers, subscriptions, timers and logger live in the bus, which is
also the executor every node (and the lockstep stepper) spins:

    bus = MemoryBus()
    plant = bus.make(PlantNode, params, name="plant")   # parameters as the launcher's file gives them
    ...                                                 # every other node of the graph
    plant.run()                                         # the stepper spins the bus: routes messages
    bus.sent[topic]                                     # every message published on topic, in order

Delivery: spin_once delivers every message published so far, round by round in publish order, to
every subscriber of its topic but its sender, until nothing more is pending (DDS gives no order
across topics and writers; the lockstep nodes key their inputs by stamp, so none is needed).
Timers do not run on the wall clock here: a spin that finds nothing to deliver fires every timer
once - time only passes while the graph waits. In a lockstep run that is the start-up (the start
gates); once stepping, every spin has a state to deliver, so the wall-clock watchdogs never fire
(nothing can be lost in memory). Matched-peer
counts are the endpoints made in the bus (a test may override a topic's count in `peers`).

With cdr=True every delivered message is serialized and deserialized per subscriber, as over DDS
(the node unit tests use that); without, subscribers get the published object itself (the
in-process run, hmr.inprocess: the messages' fields are float64, so the values are the same)."""

from __future__ import annotations

import contextvars
import importlib
import sys
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

_CURRENT: contextvars.ContextVar[MemoryBus | None] = contextvars.ContextVar("hmr_memory_bus", default=None)


def current() -> MemoryBus | None:
    """The bus a GraphNode being made now belongs to (None: a DDS node)."""
    return _CURRENT.get()


def node_class(module: str) -> type:
    """The GraphNode class of a node module (each node module defines exactly one)."""
    from .node import GraphNode

    mod = importlib.import_module(module)
    found = [
        v for v in vars(mod).values() if isinstance(v, type) and issubclass(v, GraphNode) and v.__module__ == module
    ]
    if len(found) != 1:
        raise ValueError(f"node module {module}: expected one GraphNode class, found {len(found)}")
    return found[0]


class MemoryPublisher:
    def __init__(self, bus: MemoryBus, node: Any, topic: str, cls: type) -> None:
        self.bus, self.node, self.topic, self.cls = bus, node, topic, cls

    def publish(self, msg: Any) -> None:
        """msg, or a message already serialized (an authenticated one: hmr_runtime.auth)."""
        self.bus._publish(self, msg)

    def get_subscription_count(self) -> int:
        return self.bus.matched(self.topic, self.node, self.bus._subs)

    def wait_for_all_acked(self, timeout: Any = None) -> bool:
        return True  # delivered in this process or not at all


class MemorySubscription:
    def __init__(
        self, bus: MemoryBus, node: Any, topic: str, cls: type, callback: Callable[[Any], None], raw: bool = False
    ) -> None:
        self.bus, self.node, self.topic, self.cls, self.callback = bus, node, topic, cls, callback
        self.raw = raw  # the callback takes the serialized bytes

    def get_publisher_count(self) -> int:
        return self.bus.matched(self.topic, self.node, self.bus._pubs)


class MemoryTimer:
    def __init__(self, callback: Callable[[], None]) -> None:
        self.callback, self.cancelled = callback, False

    def cancel(self) -> None:
        self.cancelled = True


class MemoryLogger:
    """A node's logger in the bus: what it logs goes to bus.logs. As rclpy's, one call site logs at
    one severity (rclpy raises at a site that changes it - a node once died of that over DDS while
    its in-process run was fine)."""

    def __init__(self, bus: MemoryBus, name: str) -> None:
        self.bus, self.name = bus, name

    def _log(self, level: str, text: str) -> None:
        caller = sys._getframe(2)
        site = (caller.f_code.co_filename, caller.f_lineno)
        if self.bus.log_sites.setdefault(site, level) != level:
            raise ValueError("Logger severity cannot be changed between calls.")
        self.bus.logs.append((self.name, level, text))

    def debug(self, text: str) -> None:
        self._log("debug", text)

    def info(self, text: str) -> None:
        self._log("info", text)

    def warning(self, text: str) -> None:
        self._log("warning", text)

    warn = warning

    def error(self, text: str) -> None:
        self._log("error", text)

    def fatal(self, text: str) -> None:
        self._log("fatal", text)


class MemoryBus:
    """The transport and the executor of an in-memory graph (see the module's docstring)."""

    def __init__(self, *, cdr: bool = False, keep: bool = True, tap: Callable[[str, Any], None] | None = None) -> None:
        self.cdr = cdr
        self.keep = keep  # keep every published message in `sent` (a long run: hundreds of MB)
        self.tap = tap  # called with (topic, msg) for every message published
        self.sent: dict[str, list[Any]] = {}  # topic -> every message published on it, in order (keep)
        self.logs: list[tuple[str, str, str]] = []  # (node, level, text)
        self.log_sites: dict[tuple[str, int], str] = {}  # (file, line) -> the severity logged there
        self.peers: dict[str, int] = {}  # topic -> matched-peer count to report instead of the real one
        self.nodes: list[Any] = []
        self._pubs: dict[str, list[MemoryPublisher]] = {}
        self._subs: dict[str, list[MemorySubscription]] = {}
        self._timers: list[MemoryTimer] = []
        self._outbox: deque[tuple[MemoryPublisher, Any]] = deque()

    # --- making nodes ----------------------------------------------------------------------
    def make(self, cls: Callable[[], Any], params: dict[str, Any], name: str | None = None, arm: bool = True) -> Any:
        """Make a node of class cls with these parameters (and this node name, as the launcher's
        remapping gives it; default: the class's own). A managed node is armed (configured and
        activated, hmr_runtime.lifecycle) as the launcher arms it, unless arm is False."""
        token = _CURRENT.set(self)
        self._pending = (name, {k: Parameter(k, value=v) for k, v in params.items()})
        try:
            node = cls()
        finally:
            _CURRENT.reset(token)
        self.nodes.append(node)
        if arm and getattr(node, "lifecycle", None) is not None:
            for label in ("configure", "activate"):
                ok, why = node.change_lifecycle(0, label)
                if not ok:
                    raise RuntimeError(f"{node.get_name()}: {why}")
        return node

    def attach(self, node: Any, name: str) -> tuple[str, dict[str, Parameter]]:
        """GraphNode.__init__ of a node made in this bus: its name and parameter overrides."""
        given, overrides = self._pending
        return given or name, overrides

    # --- endpoints (GraphNode calls these for a node of this bus) --------------------------
    def publisher(self, node: Any, cls: type, topic: str) -> MemoryPublisher:
        pub = MemoryPublisher(self, node, topic, cls)
        self._pubs.setdefault(topic, []).append(pub)
        return pub

    def subscription(
        self, node: Any, cls: type, topic: str, callback: Callable[[Any], None], raw: bool = False
    ) -> MemorySubscription:
        sub = MemorySubscription(self, node, topic, cls, callback, raw)
        self._subs.setdefault(topic, []).append(sub)
        return sub

    def timer(self, callback: Callable[[], None]) -> MemoryTimer:
        self._timers.append(MemoryTimer(callback))
        return self._timers[-1]

    def logger(self, name: str) -> MemoryLogger:
        return MemoryLogger(self, name)

    def matched(self, topic: str, node: Any, endpoints: dict[str, list[Any]]) -> int:
        if topic in self.peers:
            return self.peers[topic]
        return sum(1 for e in endpoints.get(topic, ()) if e.node is not node)

    # --- delivery --------------------------------------------------------------------------
    def _publish(self, pub: MemoryPublisher, msg: Any) -> None:
        if isinstance(msg, bytes):  # serialized by its publisher (authenticated)
            data, msg = msg, deserialize_message(msg, pub.cls)
            if self.keep:
                self.sent.setdefault(pub.topic, []).append(msg)
            if self.tap is not None:
                self.tap(pub.topic, msg)
            self._outbox.append((pub, data if self.cdr else msg))
            return
        if self.keep:
            self.sent.setdefault(pub.topic, []).append(msg)
        if self.tap is not None:
            self.tap(pub.topic, msg)
        self._outbox.append((pub, serialize_message(msg) if self.cdr else msg))

    def _deliver(self, topic: str, payload: Any, sender: Any, rng: Any = None) -> None:
        subs = [s for s in self._subs.get(topic, ()) if s.node is not sender]
        if rng is not None:
            subs = [subs[i] for i in rng.permutation(len(subs))]
        for s in subs:
            if s.raw:
                s.callback(payload if isinstance(payload, bytes) else serialize_message(payload))
            else:
                s.callback(deserialize_message(payload, s.cls) if isinstance(payload, bytes) else payload)

    def deliver(self, topic: str, msg: Any, sender: Any = None) -> None:
        """Deliver msg (or serialized bytes) on topic now, to every subscriber but the sender (not
        recorded in `sent`)."""
        self._deliver(topic, serialize_message(msg) if self.cdr and not isinstance(msg, bytes) else msg, sender)

    def route(self, rng: Any = None) -> int:
        """Deliver what was published, until nothing more is: in publish order, or (rng, a numpy
        Generator) each round of pending messages and each message's subscribers shuffled.
        Returns the number of messages delivered."""
        count = 0
        outbox = self._outbox
        while outbox:
            batch = [outbox.popleft() for _ in range(len(outbox))]
            if rng is not None:
                batch = [batch[i] for i in rng.permutation(len(batch))]
            for pub, payload in batch:
                self._deliver(pub.topic, payload, pub.node, rng)
            count += len(batch)
        return count

    def fire_timers(self) -> None:
        for t in list(self._timers):
            if not t.cancelled:
                t.callback()

    def close(self) -> None:
        """Drop the nodes and their endpoints (they and the bus refer to each other)."""
        self.nodes.clear()
        self._pubs.clear()
        self._subs.clear()
        self._timers.clear()
        self._outbox.clear()

    # --- the executor interface (hmr_runtime.node.make_executor gives the bus in a bus) -----
    def add_node(self, node: Any) -> None:
        pass

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Deliver everything pending; if there was nothing, fire the timers and deliver what they sent."""
        if not self.route():
            self.fire_timers()
            self.route()
