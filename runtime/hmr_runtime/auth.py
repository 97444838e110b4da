"""Authenticated messages: an HMAC-SHA256 with a per-run secret and a sequence number on every
hmr_msgs message (hmr_msgs/Auth, the first field) and on every readiness announcement.

Threat model: other processes and other users on this host, or on the lab network if the DDS
profile lets traffic off it, that can join the run's ROS_DOMAIN_ID - a stray `ros2 topic pub`, a
bag replayed into the wrong domain (`hmr play --domain-id`), a second run misconfigured onto the
same domain, a program that forges a valve command or a fail-safe. Not root, and not a process of
the run's own user that reads the run's files (it could read the secret, or ptrace a node).

The launcher writes the secret (32 random bytes, hex) to BAG/.hmr-auth-key, mode 0600, before
any node starts, and removes it when the run ends; each node reads it once (its parameter
`auth_key_file` names the file; the secret itself is never a parameter, on a topic or in a log).
A publisher stamps each message with its next sequence number on the topic and the HMAC over the
topic name and the serialized message with the MAC's 32 bytes zeroed. A receiver checks both on
the serialized bytes before it deserializes: a MAC that does not match (forged, altered, from
another run, another topic) or a sequence number not above the last one taken on the topic (a
replay) is refused, counted (GraphNode.rejected -> the summary) and reported.

What it does not protect: the topics of standard message types other than the announcements -
/clock, the plant's ground truth (nav_msgs/Odometry), the excitation, the supervisor's status,
the stepper's reports - which have no field to carry a MAC (a forged /clock or supervisor fault
can stop a run or close the clamp valves - the safe side - but not open a valve); confidentiality
(nothing is encrypted); availability (a flood still costs the receivers a check per message).
Fast DDS's own DDS-Security would cover these; the wheels' Fast DDS has no security plugins
(security_plugins() looks), so this is the application-level layer only."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import stat
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

KEY_FILE = ".hmr-auth-key"  # in the bag directory, for the run's lifetime
KEY_BYTES = 32
MAC_AT = slice(4, 36)  # after the 4-byte CDR encapsulation header: hmr_msgs/Auth.mac ...
SEQ_AT = 36  # ... then Auth.seq (uint64, aligned at 8 from the payload's start)
_ZERO_MAC = bytes(32)
AUTH_PACKAGE = "hmr_msgs/"


def authenticated(type_name: str) -> bool:
    """Does a topic of this type carry hmr_msgs/Auth (every hmr_msgs message type on a topic)?"""
    return type_name.startswith(AUTH_PACKAGE)


def create_key_file(path: Path) -> Path:
    """Write a new run secret to path (mode 0600; refuses to follow or reuse an existing file)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(KEY_BYTES))
    return path


def load_key(path: str | Path) -> bytes:
    """The run secret from path: a regular file of this user, not a link, readable by nobody else."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as e:
        raise ValueError(f"auth_key_file {path}: cannot open: {e.strerror}") from None
    with os.fdopen(fd) as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"auth_key_file {path}: not a regular file")
        if st.st_mode & 0o077 or st.st_uid != os.getuid():
            raise ValueError(f"auth_key_file {path}: must be this user's and mode 0600 (is {st.st_mode & 0o777:o})")
        text = f.read(4 * KEY_BYTES).strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise ValueError(f"auth_key_file {path}: expected {2 * KEY_BYTES} hex digits")
    return key


# --- the CDR's alignment padding --------------------------------------------------------------
# rclpy's serialize_message leaves the padding bytes that align a field uninitialised (heap bytes of
# the publisher). A signed message is serialized by us, not by the rmw, so we zero them: what goes on
# the wire, and into the bag, is then the same for the same message (a run repeats bit for bit) and
# carries nothing of the publisher's memory. The walk follows the CDR rules (XCDR1, as ROS 2 uses):
# a primitive aligned to its size, a string or a sequence's length to 4, then its elements.
_PRIMITIVE = {
    "boolean": 1, "octet": 1, "char": 1, "byte": 1, "uint8": 1, "int8": 1,
    "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float": 4, "int64": 8, "uint64": 8, "double": 8,
}  # fmt: skip
_Walk = Callable[[bytearray, int], int]  # (buffer, offset from the payload's start) -> offset after
_WALKS: dict[str, _Walk] = {}


def _align(buf: bytearray, p: int, size: int) -> int:
    q = (p + size - 1) & -size
    if q > p:
        buf[4 + p : 4 + q] = bytes(q - p)
    return q


def _u32(buf: bytearray, p: int) -> int:
    return int.from_bytes(buf[4 + p : 8 + p], "little" if buf[1] & 1 else "big")


def _walk(type_str: str) -> _Walk:
    """The padding-zeroing walk of one field type (cached)."""
    w = _WALKS.get(type_str)
    if w is None:
        w = _WALKS[type_str] = _make_walk(type_str)
    return w


def _make_walk(t: str) -> _Walk:
    t = t.strip()
    if t in _PRIMITIVE:
        size = _PRIMITIVE[t]
        return lambda buf, p: _align(buf, p, size) + size
    if t == "string" or t.startswith("string<"):

        def string(buf: bytearray, p: int) -> int:
            p = _align(buf, p, 4)
            return p + 4 + _u32(buf, p)

        return string
    if t.startswith("sequence<"):
        inner = t[len("sequence<") : -1].split(",")[0]
        if inner in _PRIMITIVE:
            size = _PRIMITIVE[inner]

            def primitive_sequence(buf: bytearray, p: int) -> int:
                p = _align(buf, p, 4)
                n = _u32(buf, p)
                p += 4
                return _align(buf, p, size) + n * size if n else p

            return primitive_sequence
        element = _walk(inner)

        def sequence(buf: bytearray, p: int) -> int:
            p = _align(buf, p, 4)
            n = _u32(buf, p)
            p += 4
            for _ in range(n):
                p = element(buf, p)
            return p

        return sequence
    if t.endswith("]"):
        inner, n_text = t[:-1].rsplit("[", 1)
        n = int(n_text)
        if inner in _PRIMITIVE:
            size = _PRIMITIVE[inner]
            return lambda buf, p: _align(buf, p, size) + n * size
        element = _walk(inner)

        def array(buf: bytearray, p: int) -> int:
            for _ in range(n):
                p = element(buf, p)
            return p

        return array
    if "/" in t:  # a nested message: its fields in order
        import importlib

        pkg, name = t.split("/")[0], t.split("/")[-1]
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        walks = [_walk(ft) for ft in cls.get_fields_and_field_types().values()]

        def message(buf: bytearray, p: int) -> int:
            for w in walks:
                p = w(buf, p)
            return p

        return message
    raise ValueError(f"CDR walk: field type {t!r} not supported")


def zero_padding(type_name: str, data: bytes) -> bytes:
    """data (a serialized message of type 'pkg/msg/Name') with every alignment byte zeroed, and
    padded with zeros to a multiple of 4 bytes as Fast DDS pads a payload it sends."""
    pkg, _, name = type_name.split("/")
    buf = bytearray(data)
    end = 4 + _walk(f"{pkg}/{name}")(buf, 0)
    # serialize_message may return a few bytes more than the message (its size estimate aligns an
    # empty sequence that the serializer then does not): they are no part of it
    if end > len(buf):
        raise ValueError(f"CDR walk of {type_name}: {end} bytes walked of {len(buf)}")
    del buf[end:]
    buf += bytes(-len(buf) % 4)
    return bytes(buf)


def canonical(type_name: str, data: bytes) -> bytes:
    """A payload as compared between runs (the digests, `hmr rehearse`): an authenticated message
    with its MAC zeroed - it is keyed by each run's own secret, so it differs from run to run by
    design; its sequence number and every other byte are kept (the signer zeroes the padding).
    Any other message with its alignment bytes zeroed: its publisher's serializer leaves in them
    whatever its buffer held (a status whose text changes length: the bytes of the last one)."""
    if authenticated(type_name):
        return data[: MAC_AT.start] + _ZERO_MAC + data[MAC_AT.stop :]
    try:
        return zero_padding(type_name, data)
    except (ValueError, IndexError, KeyError, struct.error):
        return data  # (a type the CDR walk does not know: as it is)


class Signer:
    """The publisher's side on one topic: next sequence number and the MAC, into the serialized bytes."""

    def __init__(self, key: bytes, topic: str, type_name: str) -> None:
        self._h = hmac.new(key, topic.encode() + b"\0", hashlib.sha256)
        self._type = type_name  # 'hmr_msgs/msg/Name'
        self.seq = 0

    def sign(self, msg: Any) -> bytes:
        """msg serialized, with its Auth filled (msg.auth.seq is set; msg.auth.mac is not used)."""
        self.seq += 1
        msg.auth.seq = self.seq
        # Its padding zeroed, and padded to a multiple of 4 bytes as Fast DDS pads a payload it sends
        # (the encapsulation options untouched): what the receiver gets is exactly what was signed.
        data = zero_padding(self._type, serialize_message(msg))
        head, tail = data[: MAC_AT.start], data[MAC_AT.stop :]
        h = self._h.copy()
        h.update(head)
        h.update(_ZERO_MAC)  # (whatever msg.auth.mac held)
        h.update(tail)
        return head + h.digest() + tail


class Verifier:
    """The receiver's side on one topic: check() a serialized message; None, or why it is refused."""

    def __init__(self, key: bytes, topic: str) -> None:
        self._h = hmac.new(key, topic.encode() + b"\0", hashlib.sha256)
        self.last_seq = 0

    def check(self, data: bytes) -> str | None:
        if len(data) < SEQ_AT + 8:
            return f"{len(data)} bytes: too short to carry its authentication"
        h = self._h.copy()
        h.update(data[: MAC_AT.start])
        h.update(_ZERO_MAC)
        h.update(data[MAC_AT.stop :])
        if not hmac.compare_digest(h.digest(), data[MAC_AT]):
            return "authentication failed (forged, altered, or from another run or topic)"
        (seq,) = struct.unpack_from("<Q" if data[1] & 1 else ">Q", data, SEQ_AT)
        if seq <= self.last_seq:
            return f"sequence number {seq} not after {self.last_seq} (a replay)"
        self.last_seq = seq
        return None


# --- the readiness announcements (diagnostic_msgs/DiagnosticStatus: seq and mac as key/values) -----
# The MAC is over the fields as text, not over a serialization: rclpy's serialize_message leaves the
# CDR's alignment padding uninitialised, so a message serialized twice need not give the same bytes
# (the Signer above signs, and the Verifier checks, the one serialization that goes on the wire).
def _status_mac(key: bytes, topic: str, msg: DiagnosticStatus) -> str:
    text = json.dumps(
        [topic, int.from_bytes(msg.level, "little"), msg.name, msg.message, msg.hardware_id]
        + [[kv.key, kv.value] for kv in msg.values]
    )
    return hmac.new(key, text.encode(), hashlib.sha256).hexdigest()


def sign_status(key: bytes, topic: str, msg: DiagnosticStatus, seq: int) -> DiagnosticStatus:
    """msg with key/values seq and mac appended (the MAC over the topic and msg with seq, before mac)."""
    msg.values.append(KeyValue(key="seq", value=str(seq)))
    msg.values.append(KeyValue(key="mac", value=_status_mac(key, topic, msg)))
    return msg


class StatusVerifier:
    """Checks signed announcements on one topic; sequence numbers per announcing node (msg.name)."""

    def __init__(self, key: bytes, topic: str) -> None:
        self.key, self.topic = key, topic
        self.last_seq: dict[str, int] = {}
        self.last: dict[str, tuple[int, str]] = {}  # node -> (seq, mac) of its last announcement

    def check(self, msg: DiagnosticStatus) -> str | None:
        if len(msg.values) < 2 or msg.values[-1].key != "mac" or msg.values[-2].key != "seq":
            return "no authentication"
        mac = msg.values[-1].value
        body = DiagnosticStatus(
            level=msg.level, name=msg.name, message=msg.message, hardware_id=msg.hardware_id, values=msg.values[:-1]
        )
        if not hmac.compare_digest(_status_mac(self.key, self.topic, body), mac):
            return "authentication failed (forged, altered, or from another run or topic)"
        seq = int(msg.values[-2].value) if msg.values[-2].value.isdigit() else 0
        if (seq, mac) == self.last.get(msg.name):
            return None  # the same announcement again (a latched one redelivered after a rediscovery)
        if seq <= self.last_seq.get(msg.name, 0):
            return f"sequence number {seq} of {msg.name!r} not after {self.last_seq.get(msg.name, 0)} (a replay)"
        self.last_seq[msg.name] = seq
        self.last[msg.name] = (seq, mac)
        return None


def verified(check: Callable[[Any], str | None], on_reject: Callable[[str], None], cb: Callable[[Any], None]) -> Any:
    """A callback that passes on what check() accepts and hands the reason for the rest to on_reject."""

    def wrapper(x: Any) -> None:
        why = check(x)
        if why is None:
            cb(x)
        else:
            on_reject(why)

    return wrapper


def security_plugins() -> list[str]:
    """The DDS-Security builtin plugins the loaded Fast DDS library was built with (by their names
    in its binary): [] for the PyPI wheels of this project."""
    names = (b"builtin.PKI-DH", b"builtin.AES-GCM-GMAC", b"builtin.Access-Permissions")
    found: set[str] = set()
    for lib in fastdds_libraries():
        try:
            blob = lib.read_bytes()
        except OSError:
            continue
        found.update(n.decode() for n in names if n in blob)
    return sorted(found)


def fastdds_libraries() -> list[Path]:
    """The Fast DDS shared libraries of this environment (under the interpreter's prefix)."""
    import sys

    found: set[Path] = set()
    for root in {Path(sys.prefix), Path(sys.base_prefix)}:
        for sub in ("lib", "lib64"):
            for pattern in ("libfastdds.so*", "libfastrtps.so*"):
                found.update(p.resolve() for p in (root / sub).glob(pattern))
    return sorted(found)
