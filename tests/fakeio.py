"""Fake I/O for node unit tests - a test stand-in for the DDS transport, not the real thing: the
in-memory bus of hmr_runtime.memory with every delivered message through CDR serialization, as over
DDS. Node classes run their own __init__ and callbacks; their publishers, subscriptions, timers and
parameters live in memory. No rclpy context, no DDS participant, no traffic.

    with fake_ros() as io:
        node = io.make(ActuatorNode, params)   # parameters as the launcher's file gives them
        io.deliver(topic, msg)                 # to every node subscribed to topic
        io.sent[topic]                         # what was published on it, in order
        io.route()                             # deliver everything published so far, until quiet
        io.peers[topic] = 0                    # every endpoint on topic now reports no peer"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from hmr_runtime.memory import MemoryBus


@contextlib.contextmanager
def fake_ros() -> Iterator[MemoryBus]:
    yield MemoryBus(cdr=True)
