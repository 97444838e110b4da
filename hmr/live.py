"""Live view over the Foxglove WebSocket protocol (foxglove-sdk): `hmr run --foxglove` and
`hmr play --foxglove` serve every topic on 127.0.0.1 (port 8765 by default) to Foxglove.

Each topic is a channel with its ros2msg schema (the bag's: hmr.recorder.msgdefs) and its CDR
payloads exactly as they were received, stamped with sim time; the server's time (the Time
capability) is the run's sim time, so Foxglove's timeline follows the simulation, not the wall.

Never in the control loop's way: the server is foxglove-sdk's (Rust, its own threads); a slow or
absent client costs nothing but its own dropped messages (a bounded backlog per client). Bound to
loopback only (the house rule: no traffic to any other address)."""

from __future__ import annotations

import errno
import socket
from collections.abc import Sequence
from typing import Any

HOST = "127.0.0.1"
DEFAULT_PORT = 8765


class LiveViewError(RuntimeError):
    pass


def check_port(port: int) -> None:
    """A clear error before anything starts: the port is out of range or already taken on HOST."""
    if not 1 <= port <= 65535:
        raise LiveViewError(f"--foxglove-port {port}: must be 1..65535")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((HOST, port))
        except OSError as e:
            why = "in use" if e.errno == errno.EADDRINUSE else e.strerror
            raise LiveViewError(f"--foxglove-port {port}: {HOST}:{port} is {why} (choose another port)") from None


class LiveView:
    """One Foxglove WebSocket server on HOST:port, its own foxglove Context (nothing else logs to it).
    `topics` (topic, type, schema): its channels from the start - made before the server starts, so
    a client that connects at once finds them all (a channel added while a client subscribes races
    in foxglove-sdk: "attempted to subscribe to unknown channel", and that client gets nothing of
    it - seen once in CI); add_topic adds the ones found later."""

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        name: str = "hmr",
        topics: Sequence[tuple[str, str, bytes | str]] = (),
    ) -> None:
        import foxglove

        self._fg = foxglove
        self._ctx = foxglove.Context()
        self._channels: dict[str, Any] = {}
        for topic, type_name, schema_text in topics:
            self.add_topic(topic, type_name, schema_text)
        try:
            self.server = foxglove.start_server(
                name=name,
                host=HOST,
                port=port,
                capabilities=[foxglove.Capability.Time],
                context=self._ctx,
            )
        except Exception as e:  # noqa: BLE001 - (taken since check_port, say: foxglove-sdk's own error type)
            raise LiveViewError(f"--foxglove-port {port}: cannot serve on {HOST}:{port}: {e}") from None
        self.port = int(self.server.port)
        self._time_ns = -1

    def add_topic(self, topic: str, type_name: str, schema_text: bytes | str) -> None:
        if topic in self._channels:
            return
        data = schema_text.encode() if isinstance(schema_text, str) else bytes(schema_text)
        self._channels[topic] = self._fg.Channel(
            topic,
            schema=self._fg.Schema(name=type_name, encoding="ros2msg", data=data),
            message_encoding="cdr",
            context=self._ctx,
        )

    def has_topic(self, topic: str) -> bool:
        return topic in self._channels

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        ch = self._channels.get(topic)
        if ch is not None:
            ch.log(bytes(data), log_time=int(log_time_ns))

    def time(self, sim_ns: int) -> None:
        """The server's clock: broadcast when sim time changes (a looping player's goes back)."""
        if sim_ns != self._time_ns:
            self._time_ns = sim_ns
            self.server.broadcast_time(int(sim_ns))

    def close(self) -> None:
        for ch in self._channels.values():
            ch.close()
        self._channels.clear()
        self.server.stop()
