"""A rosbag2-style bag directory: `<name>_0.mcap` (ros2msg schemas, cdr, chunked, indexed, zstd)
plus `metadata.yaml` (rosbag2 version 9), and a reader for our own tools."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from .msgdefs import full_definition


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


@dataclass
class BagWriter:
    """Context manager; finish() is idempotent."""

    directory: Path
    compression: str = "zstd"
    chunk_size: int = 1 << 20
    _topics: dict[str, _Topic] = field(default_factory=dict)
    _schemas: dict[str, int] = field(default_factory=dict)
    _t_min: int | None = None
    _t_max: int = 0
    _done: bool = False

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.directory.name}_0.mcap"
        self._stream: BinaryIO = open(self.directory / self.file_name, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[
            self.compression
        ]
        self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=comp)
        self._writer.start(profile="ros2", library="hmr-recorder")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.finish()

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def add_topic(self, topic: str, type_name: str, offered_qos: list[dict[str, Any]]) -> None:
        if topic in self._topics:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=full_definition(type_name).encode()
            )
        qos_yaml = yaml.safe_dump(offered_qos, sort_keys=False)
        cid = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml},
        )
        self._topics[topic] = _Topic(topic, type_name, offered_qos, cid)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        t = self._topics[topic]
        self._writer.add_message(
            channel_id=t.channel_id,
            log_time=log_time_ns,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            data=data,
            sequence=t.count,
        )
        t.count += 1
        self._t_min = log_time_ns if self._t_min is None else min(self._t_min, log_time_ns)
        self._t_max = max(self._t_max, log_time_ns)

    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    def finish(self) -> None:
        if self._done:
            return
        self._done = True
        self._writer.finish()
        self._stream.close()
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
                            "type_description_hash": "",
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
                "ros_distro": "kilted",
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


def read_raw(bag_dir: str | Path, topics: set[str] | None = None) -> Iterator[BagMessage]:
    """Every message of the bag in log-time order, still serialized (BagError if it cannot be read)."""
    path = mcap_path(bag_dir)
    with open(path, "rb") as f:
        reader = make_reader(f)
        it = reader.iter_messages(topics=list(topics) if topics else None, log_time_order=True)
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
