"""A minimal Foxglove WebSocket client for the tests (protocol `foxglove.sdk.v1`, the subprotocol
foxglove-sdk serves): connects, subscribes to every advertised channel, and decodes what arrives -
serverInfo, advertise (JSON), messageData (opcode 1: subscription u32, log time u64, payload) and
time (opcode 2: u64). Independent of foxglove-sdk: plain websockets and struct."""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field
from typing import Any

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class Received:
    server_info: dict[str, Any] | None = None
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)  # id -> advertised channel
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)  # (topic, log time ns, payload)
    times: list[int] = field(default_factory=list)

    def of(self, topic: str) -> list[tuple[int, bytes]]:
        return [(t, d) for top, t, d in self.messages if top == topic]

    def channel(self, topic: str) -> dict[str, Any]:
        (c,) = [c for c in self.channels.values() if c["topic"] == topic]
        return c


def connect_retry(port: int, timeout_s: float) -> Any:
    t_end = time.monotonic() + timeout_s
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=5)
        except OSError:
            if time.monotonic() > t_end:
                raise
            time.sleep(0.05)


def listen(ws: Any, out: Received, *, until: Any, quiet_s: float = 2.0) -> Received:
    """Receive until `until()` is true and nothing arrived for quiet_s, or the server closes."""
    while True:
        try:
            m = ws.recv(timeout=quiet_s)
        except TimeoutError:
            if until():
                return out
            continue
        except Exception:  # (the server stopped: the connection closed)
            return out
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "serverInfo":
                out.server_info = j
            elif j["op"] == "advertise":
                new = [c for c in j["channels"] if c["id"] not in out.channels]
                out.channels.update({c["id"]: c for c in new})
                subs = [{"id": c["id"], "channelId": c["id"]} for c in new]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        elif m[0] == MESSAGE_DATA:
            sub, log_ns = struct.unpack_from("<IQ", m, 1)
            out.messages.append((out.channels[sub]["topic"], log_ns, bytes(m[13:])))
        elif m[0] == TIME:
            out.times.append(struct.unpack_from("<Q", m, 1)[0])
