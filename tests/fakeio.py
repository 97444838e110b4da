"""Fake I/O for node unit tests - a test stand-in for rclpy's transport, not the real thing: node
classes run their own __init__ and callbacks, but their publishers, subscriptions, timers and
parameters live in memory. No rclpy context, no DDS participant, no traffic.

    with fake_ros() as io:
        node = io.make(ActuatorNode, params)   # parameters as the launcher's file gives them
        io.deliver(topic, msg)                 # to every node subscribed to topic
        io.sent[topic]                         # what was published on it, in order
        io.route()                             # deliver everything published so far, until quiet

Every delivered message goes through CDR serialization, as over DDS."""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Iterator
from typing import Any

import rclpy.node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message


class FakePublisher:
    def __init__(self, io: FakeRos, node: Any, topic: str, cls: type) -> None:
        self.io, self.node, self.topic, self.cls = io, node, topic, cls

    def publish(self, msg: Any) -> None:
        self.io.sent.setdefault(self.topic, []).append(msg)
        self.io.outbox.append((self.node, self.topic, self.cls, serialize_message(msg)))

    def get_subscription_count(self) -> int:
        return self.io.peers.get(self.topic, 1)

    def wait_for_all_acked(self, timeout: Any = None) -> bool:
        return True


class FakeSubscription:
    def __init__(self, io: FakeRos, node: Any, topic: str, cls: type, callback: Any) -> None:
        self.io, self.node, self.topic, self.cls, self.callback = io, node, topic, cls, callback

    def get_publisher_count(self) -> int:
        return self.io.peers.get(self.topic, 1)


class FakeTimer:
    def __init__(self, callback: Any) -> None:
        self.callback, self.cancelled = callback, False

    def cancel(self) -> None:
        self.cancelled = True


class FakeLogger:
    def __init__(self, io: FakeRos, name: str) -> None:
        self.io, self.name = io, name

    def __getattr__(self, level: str) -> Any:
        return lambda text: self.io.logs.append((self.name, level, text))


class FakeRos:
    def __init__(self) -> None:
        self.sent: dict[str, list[Any]] = {}
        self.outbox: deque[tuple[Any, str, type, bytes]] = deque()
        self.subs: list[FakeSubscription] = []
        self.timers: list[FakeTimer] = []
        self.logs: list[tuple[str, str, str]] = []
        self.peers: dict[str, int] = {}  # topic -> matched peers every endpoint on it reports (default 1)
        self._params: dict[str, Any] = {}

    def make(self, cls: type, params: dict[str, Any]) -> Any:
        self._params = dict(params)
        return cls()

    def deliver(self, topic: str, msg: Any, sender: Any = None) -> None:
        """Deliver msg on topic now (to every subscriber but the sender)."""
        self._deliver(topic, serialize_message(msg), sender)

    def _deliver(self, topic: str, data: bytes, sender: Any, rng: Any = None) -> None:
        subs = [s for s in self.subs if s.topic == topic and s.node is not sender]
        if rng is not None:
            subs = [subs[i] for i in rng.permutation(len(subs))]
        for s in subs:
            s.callback(deserialize_message(data, s.cls))

    def route(self, rng: Any = None) -> None:
        """Deliver what was published, until nothing more is: in publish order, or (rng, a
        numpy Generator) each round of pending messages and each message's subscribers shuffled,
        as DDS gives no order across topics and writers."""
        while self.outbox:
            batch = [self.outbox.popleft() for _ in range(len(self.outbox))]
            if rng is not None:
                batch = [batch[i] for i in rng.permutation(len(batch))]
            for sender, topic, _, data in batch:
                self._deliver(topic, data, sender, rng)

    def fire_timers(self) -> None:
        for t in list(self.timers):
            if not t.cancelled:
                t.callback()


@contextlib.contextmanager
def fake_ros() -> Iterator[FakeRos]:
    io = FakeRos()
    node_cls = rclpy.node.Node
    names = (
        "__init__",
        "declare_parameter",
        "get_parameter",
        "get_name",
        "get_logger",
        "create_publisher",
        "create_subscription",
        "create_timer",
        "destroy_node",
    )
    saved = {k: node_cls.__dict__[k] for k in names}

    def init(self: Any, name: str, **kw: Any) -> None:
        self._fake_name = name
        self._parameter_overrides = {k: Parameter(k, value=v) for k, v in io._params.items()}
        self._fake_values = {}

    def declare_parameter(self: Any, name: str, value: Any = None, *a: Any, **kw: Any) -> Any:
        self._fake_values[name] = self._parameter_overrides[name].value
        return self.get_parameter(name)

    def create_subscription(self: Any, cls: type, topic: str, cb: Any, qos: Any, **kw: Any) -> FakeSubscription:
        sub = FakeSubscription(io, self, topic, cls, cb)
        io.subs.append(sub)
        return sub

    def create_timer(self: Any, period: float, cb: Any, **kw: Any) -> FakeTimer:
        io.timers.append(FakeTimer(cb))
        return io.timers[-1]

    patches = {
        "__init__": init,
        "declare_parameter": declare_parameter,
        "get_parameter": lambda self, name: Parameter(name, value=self._fake_values[name]),
        "get_name": lambda self: self._fake_name,
        "get_logger": lambda self: FakeLogger(io, self._fake_name),
        "create_publisher": lambda self, cls, topic, qos, **kw: FakePublisher(io, self, topic, cls),
        "create_subscription": create_subscription,
        "create_timer": create_timer,
        "destroy_node": lambda self: None,
    }
    for k, f in patches.items():
        setattr(node_cls, k, f)
    try:
        yield io
    finally:
        for k, f in saved.items():
            setattr(node_cls, k, f)
