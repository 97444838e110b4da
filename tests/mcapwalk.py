"""An independent MCAP reader for the tests (no `mcap` library): walks the file record by record
from its magic - opcode (1 byte) and length (8 bytes) then the body - takes Schema and Channel
records, and decompresses each Chunk record (zstd or none) to take the Message records inside.
It stops at the first record that is not complete in the file (a cut-off recording) or whose
chunk fails its CRC, and says where. Written from the MCAP specification
(https://mcap.dev/spec), to check what our writer leaves on disk without trusting our writer's
own library."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import zstandard

MAGIC = b"\x89MCAP0\r\n"
SCHEMA, CHANNEL, MESSAGE, CHUNK, DATA_END, FOOTER = 0x03, 0x04, 0x05, 0x06, 0x0F, 0x02


@dataclass(frozen=True)
class Msg:
    topic: str
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class Walk:
    size: int  # bytes in the file
    end: int = 0  # offset after the last complete record taken
    chunks: int = 0  # complete chunks read
    chunk_sizes: list[int] = field(default_factory=list)  # uncompressed bytes of each
    chunk_spans: list[tuple[int, int]] = field(default_factory=list)  # (first, last) log time of each
    footer: bool = False  # the file ends with a footer (a finished recording)
    stopped: str = ""  # why the walk stopped before a footer
    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)  # id -> name, encoding, data
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)  # id -> topic, schema id
    messages: list[Msg] = field(default_factory=list)


class _Body:
    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def take(self, n: int) -> bytes:
        if self.at + n > len(self.data):
            raise ValueError("field runs past its record")
        out = self.data[self.at : self.at + n]
        self.at += n
        return out

    def u(self, fmt: str) -> int:
        return struct.unpack("<" + fmt, self.take(struct.calcsize(fmt)))[0]

    def string(self) -> str:
        return self.take(self.u("I")).decode()

    def rest(self) -> bytes:
        return self.take(len(self.data) - self.at)


def _records(data: bytes, start: int):
    """(opcode, body, end offset) of each complete record of data from start; a ValueError at the
    first one that runs past the end."""
    at = start
    while at < len(data):
        if at + 9 > len(data):
            raise ValueError(f"record header at byte {at} cut off")
        opcode, length = struct.unpack_from("<BQ", data, at)
        if at + 9 + length > len(data):
            raise ValueError(f"record (opcode 0x{opcode:02x}, {length} bytes) at byte {at} cut off")
        yield opcode, data[at + 9 : at + 9 + length], at + 9 + length
        at += 9 + length


def _take(w: Walk, opcode: int, body: bytes) -> None:
    b = _Body(body)
    if opcode == SCHEMA:
        sid = b.u("H")
        name, enc = b.string(), b.string()
        w.schemas[sid] = (name, enc, b.take(b.u("I")))
    elif opcode == CHANNEL:
        cid, sid = b.u("H"), b.u("H")
        w.channels[cid] = (b.string(), sid)
    elif opcode == MESSAGE:
        cid, seq, log, pub = b.u("H"), b.u("I"), b.u("Q"), b.u("Q")
        w.messages.append(Msg(w.channels[cid][0], seq, log, pub, b.rest()))


def walk(path: str | Path) -> Walk:
    data = Path(path).read_bytes()
    w = Walk(size=len(data))
    if not data.startswith(MAGIC):
        w.stopped = "no MCAP magic"
        return w
    w.end = len(MAGIC)
    try:
        for opcode, body, end in _records(data, len(MAGIC)):
            if opcode == CHUNK:
                b = _Body(body)
                t0, t1 = b.u("Q"), b.u("Q")  # message start and end time
                size, crc = b.u("Q"), b.u("I")
                compression = b.string()
                raw = b.take(b.u("Q"))
                inner = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size) if compression else raw
                if len(inner) != size or (crc and zlib.crc32(inner) != crc):
                    raise ValueError(f"chunk at byte {w.end} fails its size or CRC")
                pending = Walk(size=0, channels=dict(w.channels), schemas=dict(w.schemas))
                for op, inner_body, _ in _records(inner, 0):
                    _take(pending, op, inner_body)
                w.channels, w.schemas = pending.channels, pending.schemas
                w.messages += pending.messages
                w.chunks += 1
                w.chunk_sizes.append(size)
                w.chunk_spans.append((t0, t1))
            elif opcode == FOOTER:
                w.footer = True
            else:
                _take(w, opcode, body)
            w.end = end
            if w.footer:
                break
    except (ValueError, zstandard.ZstdError) as e:
        w.stopped = str(e)
    return w
