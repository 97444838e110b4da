"""A rosbag2-style bag directory: `<name>_0.mcap` (ros2msg schemas, cdr, chunked, indexed, zstd)
plus `metadata.yaml` (rosbag2 version 9), and a reader for our own tools."""

from __future__ import annotations

import errno
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from .msgdefs import full_definition, type_hash

ROS_DISTRO = "kilted"  # the ROS 2 wheels of requirements.lock


def qos_dict(qos: Any) -> dict[str, Any]:
    """An rclpy QoSProfile as rosbag2 v9 metadata writes it."""

    def dur(d: Any) -> dict[str, int]:
        ns = int(d.nanoseconds)
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": dur(qos.deadline),
        "lifespan": dur(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": dur(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


@dataclass
class _Topic:
    name: str
    type: str
    qos: list[dict[str, Any]]
    channel_id: int
    count: int = 0
    type_hash: str = ""


class BagWriteError(RuntimeError):
    """The bag cannot be written any further (a full disk, a file-size limit, an I/O error): the
    writer has stopped; what it flushed before is on disk (`hmr bag recover` makes it a bag)."""

    def __init__(self, message: str, errno_: int | None) -> None:
        super().__init__(message)
        self.errno = errno_


def _utf8(text: str) -> int:
    return len(text.encode())


# Bytes of an MCAP record inside a chunk (opcode 1 + length 8, then its fields; spec: mcap.dev/spec).
def _message_bytes(data: bytes) -> int:
    return 9 + 2 + 4 + 8 + 8 + len(data)


def _schema_bytes(name: str, encoding: str, data: bytes) -> int:
    return 9 + 2 + 4 + _utf8(name) + 4 + _utf8(encoding) + 4 + len(data)


def _channel_bytes(topic: str, encoding: str, metadata: dict[str, str]) -> int:
    entries = sum(8 + _utf8(k) + _utf8(v) for k, v in metadata.items())
    return 9 + 2 + 2 + 4 + _utf8(topic) + 4 + _utf8(encoding) + 4 + entries


@dataclass
class BagWriter:
    """Context manager; finish() is idempotent.

    Loses at most a bounded tail: the open chunk is closed and flushed to the file (the kernel has
    it: a SIGKILL loses nothing of it) before it would exceed `chunk_size` uncompressed bytes or
    span `chunk_span_s` of log time (sim time, for the recorder), and once `chunk_wall_s` of
    `clock` time has passed since the last flush (on a write, or on tick() - a real-time or a
    stalled run). A killed writer leaves every chunk but the open one; `hmr bag recover` rebuilds
    the summary and metadata.yaml. An OSError while writing (ENOSPC, EFBIG, EIO) is a
    BagWriteError naming the file and errno; the writer stops there for good."""

    directory: Path
    compression: str = "zstd"
    chunk_size: int = 1 << 20
    chunk_span_s: float = 1.0
    chunk_wall_s: float = 1.0
    clock: Callable[[], float] = time.monotonic
    file_name: str = ""  # default: <directory name>_0.mcap
    path: Path | None = None  # where the MCAP is written (default: directory / file_name; recover: a temp file)
    _topics: dict[str, _Topic] = field(default_factory=dict)
    _schemas: dict[str, int] = field(default_factory=dict)
    _t_min: int | None = None
    _t_max: int = 0
    _done: bool = False
    failed: BagWriteError | None = field(default=None, init=False)  # the write error that stopped it
    chunks: int = field(default=0, init=False)  # chunks closed

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.file_name = self.file_name or f"{self.directory.name}_0.mcap"
        self.path = Path(self.path) if self.path is not None else self.directory / self.file_name
        self._span_ns = int(self.chunk_span_s * 1e9)
        self._open_bytes = 0  # uncompressed bytes of the open chunk
        self._open_msgs = 0
        self._open_t: tuple[int, int] | None = None  # (first, last) log time in the open chunk
        self._stream: BinaryIO = open(self.path, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[
            self.compression
        ]
        # The chunk bounds are this class's (the library's own size bound does not flush the file).
        self._writer = Writer(self._stream, chunk_size=1 << 62, compression=comp)
        self._io(lambda: self._writer.start(profile="ros2", library="hmr-recorder"))
        # rosbag2's own record (its MCAP storage writes it; `ros2 bag info` reads the distro from it)
        self._io(lambda: self._writer.add_metadata("rosbag2", {"ROS_DISTRO": ROS_DISTRO}))
        self._io(self._stream.flush)  # the header is on disk: the file is an MCAP from the start
        self._flushed_at = self.clock()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.finish()

    # --- writing ---------------------------------------------------------------------------
    def _io(self, fn: Callable[[], Any]) -> None:
        """Run fn, which writes to the file; an OSError stops the writer (BagWriteError)."""
        if self.failed is not None:
            raise self.failed
        try:
            fn()
        except OSError as e:
            self._fail(e)

    def _fail(self, e: OSError) -> None:
        code = errno.errorcode.get(e.errno, str(e.errno)) if e.errno is not None else "no errno"
        span = f", {(self._t_max - self._t_min) / 1e9:.3f} s of log time" if self._t_min is not None else ""
        self.failed = BagWriteError(
            f"{self.path}: cannot write the bag: {e.strerror or e} ({code}); recording stopped after "
            f"{sum(t.count for t in self._topics.values())} messages{span}; the {self.chunks} chunks "
            f"closed before are on disk (hmr bag recover {self.directory})",
            e.errno,
        )
        self._done = True
        try:
            self._stream.close()  # (its buffer cannot be written either; the descriptor is closed)
        except OSError:
            pass
        raise self.failed from None

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def add_topic(
        self,
        topic: str,
        type_name: str,
        offered_qos: list[dict[str, Any]],
        *,
        schema: tuple[str, bytes] | None = None,
        channel_metadata: dict[str, str] | None = None,
    ) -> None:
        """A topic of `type_name`; its schema is the type's full ros2msg definition and its
        channel's metadata the offered QoS, unless given (`hmr bag recover` copies a bag's own)."""
        if topic in self._topics:
            return
        if type_name not in self._schemas:
            encoding, data = schema or ("ros2msg", full_definition(type_name).encode())
            self._schemas[type_name] = self._writer.register_schema(name=type_name, encoding=encoding, data=data)
            self._open_bytes += _schema_bytes(type_name, encoding, data)
        if channel_metadata is None:  # (as rosbag2's MCAP storage writes a channel's)
            channel_metadata = {
                "offered_qos_profiles": yaml.safe_dump(offered_qos, sort_keys=False),
                "topic_type_hash": type_hash(type_name),
            }
        cid = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name], metadata=channel_metadata
        )
        self._open_bytes += _channel_bytes(topic, "cdr", channel_metadata)
        self._topics[topic] = _Topic(
            topic, type_name, offered_qos, cid, type_hash=channel_metadata.get("topic_type_hash", "")
        )

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
    ) -> None:
        if self.failed is not None:
            raise self.failed
        t = self._topics[topic]
        size = _message_bytes(data)
        if self._open_t is not None and (
            self._open_bytes + size > self.chunk_size
            or max(self._open_t[1], log_time_ns) - min(self._open_t[0], log_time_ns) >= self._span_ns
        ):
            self.flush()  # before this message would take the open chunk past a bound
        self._writer.add_message(
            channel_id=t.channel_id,
            log_time=log_time_ns,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            data=data,
            sequence=t.count if sequence is None else sequence,
        )
        t.count += 1
        self._open_bytes += size
        self._open_msgs += 1
        lo, hi = self._open_t or (log_time_ns, log_time_ns)
        self._open_t = (min(lo, log_time_ns), max(hi, log_time_ns))
        self._t_min = log_time_ns if self._t_min is None else min(self._t_min, log_time_ns)
        self._t_max = max(self._t_max, log_time_ns)
        if self.clock() - self._flushed_at >= self.chunk_wall_s:
            self.flush()

    def tick(self) -> None:
        """Flush the open chunk if chunk_wall_s has passed since the last flush (call it now and
        then: a run whose messages stop coming keeps no chunk open for long)."""
        if self._open_msgs and not self._done and self.clock() - self._flushed_at >= self.chunk_wall_s:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it has a message) and flush the file."""
        self._io(self._writer.flush)
        if self._open_msgs:
            self.chunks += 1
        self._open_bytes = self._open_msgs = 0
        self._open_t = None
        self._flushed_at = self.clock()

    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    def finish(self, metadata: bool = True) -> None:
        """Close the last chunk, write the summary and the footer, close the file and (metadata)
        write metadata.yaml. A writer stopped by a write error finishes nothing (BagWriteError
        was raised then)."""
        if self._done:
            return
        if self._open_msgs:
            self.chunks += 1
        self._io(self._writer.finish)
        self._done = True
        self._io(self._stream.close)
        if metadata:
            self.write_metadata()

    def write_metadata(self) -> None:
        """metadata.yaml (rosbag2 version 9) for file_name, from what was written."""
        start = self._t_min or 0
        duration = max(0, self._t_max - start)
        total = sum(t.count for t in self._topics.values())
        meta = {
            "rosbag2_bagfile_information": {
                "version": 9,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": t.name,
                            "type": t.type,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": t.qos,
                            "type_description_hash": t.type_hash,
                        },
                        "message_count": t.count,
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.file_name],
                "files": [
                    {
                        "path": self.file_name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": total,
                    }
                ],
                "custom_data": {"recorded_by": "hmr", "chunk_compression": self.compression},
                "ros_distro": ROS_DISTRO,
            }
        }
        (self.directory / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


class BagError(ValueError):
    """A bag that cannot be read: missing, empty, truncated, corrupted or not an MCAP file."""


def mcap_path(bag_dir: str | Path) -> Path:
    bag_dir = Path(bag_dir)
    files = sorted(bag_dir.glob("*.mcap")) if bag_dir.is_dir() else []
    if not files:
        raise BagError(f"{bag_dir}: no .mcap file (is it a bag directory?)")
    return files[0]


def _unreadable(path: Path, e: BaseException) -> BagError:
    size = path.stat().st_size if path.exists() else 0
    return BagError(
        f"{path} ({size} bytes) cannot be read: {type(e).__name__}: {e or 'truncated'} "
        "(a recording cut off, corrupted or not an MCAP file)"
    )


def check_readable(bag_dir: str | Path) -> None:
    """Read the whole bag once (chunk CRCs checked, nothing deserialized): a BagError now rather
    than halfway through a summary or a playback."""
    path = mcap_path(bag_dir)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            if reader.get_summary() is None:
                raise BagError(f"{path}: no MCAP summary (an unfinished recording?)")
            for _ in reader.iter_messages():
                pass
    except BagError:
        raise
    except Exception as e:  # noqa: BLE001 - every way a foreign or broken file fails the reader
        raise _unreadable(path, e) from None


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    log_time_ns: int
    data: bytes


def read_raw(bag_dir: str | Path, topics: set[str] | None = None, start_ns: int | None = None) -> Iterator[BagMessage]:
    """Every message of the bag (from log time start_ns on) in log-time order, still serialized
    (BagError if it cannot be read)."""
    path = mcap_path(bag_dir)
    with open(path, "rb") as f:
        reader = make_reader(f)
        it = reader.iter_messages(
            topics=list(topics) if topics is not None else None,  # (an empty set: no topic, not all)
            log_time_order=True,
            starting_at=start_ns,
        )
        while True:
            try:
                schema, channel, message = next(it)
            except StopIteration:
                return
            except Exception as e:  # noqa: BLE001 - every way a foreign or broken file fails the reader
                raise _unreadable(path, e) from None
            yield BagMessage(channel.topic, schema.name if schema else "", message.log_time, message.data)


def topic_counts(bag_dir: str | Path) -> dict[str, int]:
    path = mcap_path(bag_dir)
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception as e:  # noqa: BLE001 - every way a foreign or broken file fails the reader
        raise _unreadable(path, e) from None
    if summary is None or summary.statistics is None:
        raise BagError(f"{bag_dir}: MCAP has no summary statistics (not finalised?)")
    return {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
