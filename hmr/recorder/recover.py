"""`hmr bag recover DIR`: a complete bag again from a recording that was cut off - the recorder
killed, the disk full - whose MCAP has no summary, no footer, perhaps half a record at its end.

Every complete record is read in order with mcap's stream reader (it does not seek, so it needs no
summary), each chunk's CRC checked; reading stops at the first record that is cut off or does not
read. What was read - the same schemas, channels with their metadata, messages in order with their
log and publish times and sequences - is written with the recorder's BagWriter to a temporary file,
which then takes the MCAP's place; the original is kept beside it as `<name>.mcap.cut` (which no bag
reader takes for a recording), and metadata.yaml is written as the recorder writes it. A bag that
is already complete is left as it is (exit 0: nothing to do). Refused (BagDirError, BagError; exit
2), nothing changed: a directory that is not an hmr bag, a bag a live run holds (its run lock), an
MCAP with nothing to recover."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from hmr_runtime.auth import KEY_FILE

from ..bagdir import BagDirError, RunLock, check_bag
from .bag import BagError, BagWriteError, BagWriter, check_readable, mcap_path, topic_counts

MAGIC = b"\x89MCAP0\r\n"
CUT_SUFFIX = ".cut"
PARTIAL_PREFIX = ".recover.partial-"  # (hmr.bagdir counts it as a run's entry)


@dataclass
class Recovery:
    mcap: Path
    complete: bool = False  # it was complete already: nothing was done
    counts: dict[str, int] = field(default_factory=dict)  # messages per topic (recovered, or in the bag)
    t_first_ns: int = 0
    t_last_ns: int = 0
    size: int = 0  # bytes of the original
    end: int = 0  # where its last complete record ends
    stopped: str = ""  # why reading stopped there ("": at the end of the file, or at its data end)
    kept_as: Path | None = None  # the original, kept

    def format(self) -> str:
        n = sum(self.counts.values())
        if self.complete:
            return (
                f"{self.mcap}: already complete ({n} messages; its summary and every chunk read): nothing to do, "
                "nothing changed"
            )
        lines = [
            f"recovered {self.mcap}: {n} messages on {len(self.counts)} topics, sim time "
            f"{self.t_first_ns / 1e9:.3f} .. {self.t_last_ns / 1e9:.3f} s",
            f"  read {self.end} of {self.size} bytes, {self.size - self.end} bytes dropped "
            f"({self.stopped or 'the file ends after its last complete record'})",
            *(f"  {topic} {count}" for topic, count in self.counts.items()),
            f"the cut-off original is kept as {self.kept_as}; metadata.yaml written",
        ]
        return "\n".join(lines)


def recover(bag_dir: str | Path) -> Recovery:
    bag_dir = Path(bag_dir)
    if bag_dir.is_symlink() or not bag_dir.is_dir():
        raise BagDirError(f"{bag_dir} is not a directory{' (a link)' if bag_dir.is_symlink() else ''}: not a bag")
    check_bag(bag_dir, "hmr bag recover works on an hmr bag only; nothing was changed")
    path = mcap_path(bag_dir)
    try:
        check_readable(bag_dir)
        complete = True
    except BagError:
        complete = False
    key = bag_dir / KEY_FILE  # a dead run's secret (its launcher was killed): no one needs it, no one
    done = Recovery(path, complete=True, counts=topic_counts(bag_dir), size=path.stat().st_size) if complete else None
    if done is not None and not key.exists():  # should get it with the bag
        return done
    if done is None:
        _check_magic(path)
    lock = RunLock(bag_dir)  # a live run's bag is refused; none can claim this one while we work
    try:
        key.unlink(missing_ok=True)
        return done if done is not None else _recover(bag_dir, path)
    except (OSError, BagWriteError) as e:
        raise BagDirError(f"{bag_dir}: cannot write the recovered bag ({e}); nothing was changed") from None
    finally:
        lock.release()


class _Stop(Exception):
    """Reading stops here (the message says why)."""


class _Rebuild:
    """What was read, written again (the BagWriter made at the first channel)."""

    def __init__(self, bag_dir: Path, path: Path, tmp: Path) -> None:
        self.bag_dir, self.path, self.tmp = bag_dir, path, tmp
        self.compression = "zstd"
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, str] = {}  # id -> topic
        self.writer: BagWriter | None = None
        self.counts: dict[str, int] = {}
        self.t: tuple[int, int] | None = None

    def take(self, record: Any) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self._channel(record)
        elif isinstance(record, Message):
            topic = self.channels.get(record.channel_id)
            if topic is None or self.writer is None:
                raise _Stop(f"a message on channel {record.channel_id}, which no channel record before declares")
            self.writer.write(topic, record.data, record.log_time, record.publish_time, record.sequence)
            self.counts[topic] = self.counts.get(topic, 0) + 1
            lo, hi = self.t or (record.log_time, record.log_time)
            self.t = (min(lo, record.log_time), max(hi, record.log_time))

    def _channel(self, ch: Channel) -> None:
        schema = self.schemas.get(ch.schema_id)
        if schema is None or ch.message_encoding != "cdr":
            raise BagError(
                f"{self.path}: channel {ch.topic} ({ch.message_encoding or 'no'} encoding, schema {ch.schema_id}) is "
                "not one the recorder writes: not an hmr recording; nothing was changed"
            )
        try:
            qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "[]"))
        except yaml.YAMLError:
            qos = None
        if self.writer is None:
            self.writer = BagWriter(self.bag_dir, compression=self.compression, file_name=self.path.name, path=self.tmp)
        self.writer.add_topic(
            ch.topic,
            schema.name,
            qos if isinstance(qos, list) else [],
            schema=(schema.encoding, schema.data),
            channel_metadata=dict(ch.metadata),
        )
        self.channels[ch.id] = ch.topic


def _check_magic(path: Path) -> None:
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(
                f"{path} ({path.stat().st_size} bytes): not an MCAP file (no MCAP magic at its start): nothing to "
                "recover, nothing was changed"
            )


def _read(path: Path, rebuild: _Rebuild) -> tuple[int, str]:
    """Feed every complete record of path to rebuild; (where the last one ends, why reading stopped)."""
    size = path.stat().st_size
    _check_magic(path)
    with open(path, "rb") as f:
        records = StreamReader(f, emit_chunks=True, record_size_limit=size).records
        end = len(MAGIC)
        while True:
            try:
                record = next(records)
            except StopIteration:
                return end, ""
            except Exception as e:  # noqa: BLE001 - every way a cut-off or broken record fails the reader
                if end == size:
                    return end, ""
                f.seek(end)
                head = f.read(9)
                if len(head) < 9 or end + 9 + int.from_bytes(head[1:], "little") > size:
                    return end, f"the record at byte {end} is cut off by the end of the file"
                return end, f"the record at byte {end} does not read: {type(e).__name__}: {e}"
            if isinstance(record, (DataEnd, Footer)):
                return f.tell(), "its data section ends there (a summary after it did not read)"
            try:
                if isinstance(record, Chunk):
                    if record.compression not in ("zstd", "lz4", ""):
                        raise _Stop(f"the chunk at byte {end} has compression {record.compression!r}")
                    if rebuild.writer is None:
                        rebuild.compression = record.compression or "none"
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as e:  # noqa: BLE001 - a bad CRC, a failed decompression, a bad record
                        raise _Stop(f"the chunk at byte {end} does not read: {type(e).__name__}: {e}") from None
                    for r in inner:
                        rebuild.take(r)
                else:
                    rebuild.take(record)
            except _Stop as e:
                return end, str(e)
            end = f.tell()


def _recover(bag_dir: Path, path: Path) -> Recovery:
    cut = path.with_name(path.name + CUT_SUFFIX)
    if cut.exists() or cut.is_symlink():
        raise BagDirError(f"{cut} exists (kept by a recovery before?): move it away first; nothing was changed")
    tmp = bag_dir / f"{PARTIAL_PREFIX}{os.getpid()}"
    rebuild = _Rebuild(bag_dir, path, tmp)
    try:
        end, stopped = _read(path, rebuild)
        size = path.stat().st_size
        if rebuild.writer is None or rebuild.t is None:
            raise BagError(
                f"{path} ({size} bytes): nothing to recover: no complete chunk with a message "
                f"({stopped or 'none in the file'}); nothing was changed"
            )
        rebuild.writer.finish(metadata=False)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.rename(path, cut)
        try:
            os.rename(tmp, path)
        except OSError:
            os.rename(cut, path)  # (as it was)
            raise
    except BaseException:
        if rebuild.writer is not None and rebuild.writer.failed is None:
            try:
                rebuild.writer.finish(metadata=False)
            except BagWriteError:
                pass
        tmp.unlink(missing_ok=True)
        raise
    rebuild.writer.write_metadata()
    return Recovery(
        path,
        counts=rebuild.counts,
        t_first_ns=rebuild.t[0],
        t_last_ns=rebuild.t[1],
        size=size,
        end=end,
        stopped=stopped,
        kept_as=cut,
    )
