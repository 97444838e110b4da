"""A recorder that loses at most a bounded tail (issue 10 item 3), without DDS.

The bag writer closes and flushes a chunk at 1 MiB, or once it spans 1 s of log (sim) time, or 1 s
of wall time after the last flush, so a killed recorder or a full disk leaves an MCAP that an
independent reader (tests/mcapwalk.py, no `mcap` library) reads up to its last complete chunk;
`hmr bag recover DIR` rebuilds a complete MCAP and metadata.yaml from it; `hmr run` refuses a run
its file system has no room for. The recording is the in-memory graph's messages in the order
they were published, each logged at the latest /clock as the recorder logs it (a stand-in for a
DDS recording: same topics, types and payloads; the DDS cases are in tests/dds/test_recorder_tail_graph.py)."""

from __future__ import annotations

import builtins
import errno
import io
import os
import pickle
import shutil
import subprocess
import sys
from collections import Counter

import pytest
import yaml
from conftest import HMR, REPO, SCENARIOS
from mcapwalk import walk
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

import hmr.recorder.bag as bag_mod
from hmr import inprocess, scenario
from hmr.bagdir import RunLock
from hmr.recorder.bag import BagWriter, qos_dict
from hmr_runtime import topics as T
from hmr_runtime.memory import MemoryBus
from hmr_runtime.node import stamp_ns, type_name

QOS = [qos_dict(T.DATA_QOS)]
SETS = ["duration_s=12", "summary.settle_after_s=6", "excitation.ramp_s=3"]
KILL_AT_NS = 9_500_000_000  # the writer is killed once it has written everything logged up to 9.5 s
S = 1_000_000_000


def record(name: str, sets: list[str]) -> tuple[scenario.Scenario, list[tuple[str, str, int, bytes]]]:
    """(topic, type, log time, payload) of every message of the in-memory graph, in publish order."""
    sc = scenario.load(SCENARIOS / name, sets)
    out: list[tuple[str, str, int, bytes]] = []
    now = [0]

    def tap(topic, msg):
        if topic == T.CLOCK.name:
            now[0] = stamp_ns(msg.clock)
        out.append((topic, type_name(type(msg)), now[0], serialize_message(msg)))

    inprocess._run(sc, MemoryBus(keep=False, tap=tap))  # (what inprocess.run does, with this tap)
    return sc, out


@pytest.fixture(scope="module")
def recording():
    return record("standard_sway.yaml", SETS)


def write(w: BagWriter, msgs) -> None:
    for topic, tname, t, data in msgs:
        if not w.has_topic(topic):
            w.add_topic(topic, tname, QOS)
        w.write(topic, data, t)


# Writes the messages with the recorder's BagWriter, then SIGKILLs itself (nothing closed, nothing
# finished: what the kernel has of the file is what a killed recorder leaves).
KILLED_WRITER = """
import os, pickle, signal, sys
from hmr.recorder.bag import BagWriter
msgs, qos = pickle.loads(open(sys.argv[1], "rb").read())
w = BagWriter(sys.argv[2])
for topic, tname, t, data in msgs:
    if not w.has_topic(topic):
        w.add_topic(topic, tname, qos)
    w.write(topic, data, t)
os.kill(os.getpid(), signal.SIGKILL)
"""


def killed_bag(tmp_path, recording, name="bag"):
    sc, msgs = recording
    written = [m for m in msgs if m[2] <= KILL_AT_NS]
    bag = tmp_path / name
    bag.mkdir()
    (bag / "scenario.yaml").write_text(sc.to_yaml())
    (tmp_path / "msgs.pickle").write_bytes(pickle.dumps((written, QOS)))
    r = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, str(tmp_path / "msgs.pickle"), str(bag)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == -9, r.stderr
    return bag, written


def hmr(*args):
    return subprocess.run(HMR + list(args), capture_output=True, text=True, cwd=REPO, timeout=120)


def written_bag(tmp_path, recording, n=None):
    """An hmr bag directory (its scenario.yaml) holding the first n (all) messages of the recording."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "scenario.yaml").write_text(recording[0].to_yaml())
    with BagWriter(bag) as w:
        write(w, recording[1] if n is None else recording[1][:n])
    return bag


def snapshot(d):
    return sorted((str(p.relative_to(d)), p.stat().st_size, p.stat().st_mtime_ns) for p in d.rglob("*"))


def test_a_killed_writer_leaves_every_chunk_but_the_open_one_readable(tmp_path, recording):
    bag, written = killed_bag(tmp_path, recording)
    mcap = bag / "bag_0.mcap"
    w = walk(mcap)
    assert w.messages, f"nothing readable in {mcap} ({w.size} bytes): {w.stopped or 'no complete chunk'}"
    assert not w.footer and w.stopped == ""  # killed between writes: the file ends after a whole record
    got = [(m.topic, m.log_time, m.data) for m in w.messages]
    assert got == [(topic, t, data) for topic, _, t, data in written[: len(got)]]
    assert [m.sequence for m in w.messages if m.topic == T.CLOCK.name] == list(
        range(sum(m.topic == T.CLOCK.name for m in w.messages))
    )
    # the lost tail (the open chunk) spans less than 1 s of sim time, as every chunk does
    lost = written[len(got) :]
    assert not lost or lost[-1][2] - lost[0][2] < S
    assert all(t1 - t0 < S for t0, t1 in w.chunk_spans) and w.chunks >= 8


def test_recover_rebuilds_a_killed_bag_that_summary_then_reads(tmp_path, recording):
    bag, written = killed_bag(tmp_path, recording)
    mcap = bag / "bag_0.mcap"
    original = mcap.read_bytes()
    kept = walk(mcap).messages
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0, r.stderr
    # the original beside it, untouched, under a name no bag reader takes for a recording
    assert (bag / "bag_0.mcap.cut").read_bytes() == original and sorted(bag.glob("*.mcap")) == [mcap]
    # exactly the first K messages written: payloads, topics, log and publish times, sequences
    w = walk(mcap)
    assert w.footer and w.stopped == ""
    assert w.messages == kept and [(m.topic, m.data) for m in kept] == [(t, d) for t, _, _, d in written[: len(kept)]]
    assert {c[0] for c in w.channels.values()} >= {m.topic for m in kept}
    # what it says it recovered
    counts = Counter(m.topic for m in kept)
    assert f"{len(kept)} messages" in r.stdout and f"{T.CLOCK.name} {counts[T.CLOCK.name]}" in r.stdout
    assert f"{kept[0].log_time / S:.3f} .. {kept[-1].log_time / S:.3f} s" in r.stdout
    # metadata.yaml as the recorder writes it, and a reader that goes by it
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["message_count"] == len(kept)
    in_meta = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in in_meta.items() if n} == counts
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == len(kept)
    s = hmr("summary", str(bag))
    assert s.returncode == 0, s.stderr
    assert "relative motion" in s.stdout
    again = hmr("bag", "recover", str(bag))  # now complete: nothing to do
    assert again.returncode == 0 and "already complete" in again.stdout


def test_recover_takes_a_bag_cut_mid_record_up_to_its_last_complete_chunk(tmp_path, recording):
    bag = written_bag(tmp_path, recording)
    mcap = bag / "bag_0.mcap"
    whole = walk(mcap).messages
    cut = mcap.stat().st_size * 7 // 10
    mcap.write_bytes(mcap.read_bytes()[:cut])
    before = walk(mcap)
    assert "cut off" in before.stopped and 0 < len(before.messages) < len(whole)
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0, r.stderr
    assert walk(mcap).messages == before.messages == whole[: len(before.messages)]
    assert f"{cut - before.end} bytes dropped" in r.stdout


def test_recover_stops_at_a_chunk_that_fails_its_crc(tmp_path, recording):
    """A bag damaged in the middle: what comes before the damaged chunk is recovered, nothing after."""
    from mcap.reader import make_reader

    bag = written_bag(tmp_path, recording)
    mcap = bag / "bag_0.mcap"
    whole = walk(mcap).messages
    with open(mcap, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    bad = chunks[len(chunks) // 2]
    data = bytearray(mcap.read_bytes())
    data[bad.chunk_start_offset + bad.chunk_length - 20] ^= 0xFF  # a byte of its compressed records
    mcap.write_bytes(bytes(data))
    before = walk(mcap)
    assert 0 < len(before.messages) < len(whole) and before.chunks == len(chunks) // 2
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0, r.stderr
    assert walk(mcap).messages == before.messages == whole[: len(before.messages)]
    assert f"the chunk at byte {bad.chunk_start_offset} does not read" in r.stdout


def test_recover_leaves_a_complete_bag_as_it_is(tmp_path, recording):
    bag = written_bag(tmp_path, recording, 500)
    before = snapshot(bag)
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0 and "already complete" in r.stdout, r.stderr
    assert snapshot(bag) == before


@pytest.mark.parametrize("kind", ["not a bag", "not an MCAP", "no recording"])
def test_recover_refuses_what_is_not_a_cut_off_hmr_bag(tmp_path, kind):
    d = tmp_path / "d"
    d.mkdir()
    if kind == "not a bag":
        (d / "thesis.tex").write_text("precious")
        (d / "x_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    else:
        (d / "scenario.yaml").write_text((SCENARIOS / "standard_sway.yaml").read_text())
    if kind == "not an MCAP":
        (d / "d_0.mcap").write_text("a shopping list\n" * 50)
    before = snapshot(d)
    r = hmr("bag", "recover", str(d))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert {"not a bag": "not an hmr bag", "not an MCAP": "not an MCAP file", "no recording": "no .mcap file"}[
        kind
    ] in r.stderr
    assert snapshot(d) == before


def test_recover_refuses_a_bag_a_live_run_holds(tmp_path, recording):
    bag, _ = killed_bag(tmp_path, recording)
    lock = RunLock(bag)  # as the run recording into it holds it
    try:
        before = snapshot(bag)
        r = hmr("bag", "recover", str(bag))
    finally:
        lock.release()
    assert r.returncode == 2 and "in use by a live run" in r.stderr and "Traceback" not in r.stderr
    assert snapshot(bag) == before


def test_chunks_close_after_one_second_of_wall_time_too(tmp_path):
    """A slow or real-time run: the open chunk is flushed 1 s (of the writer's clock) after the
    last flush, on a write or on tick() (the recorder's timer) with nothing arriving."""
    now = [0.0]
    w = BagWriter(tmp_path / "b", clock=lambda: now[0])
    mcap = tmp_path / "b" / "b_0.mcap"
    w.add_topic("/x", "std_msgs/msg/String", QOS)
    w.write("/x", b"\0\1\0\0\2\0\0\0a\0", 0)
    now[0] = 0.9
    w.write("/x", b"\0\1\0\0\2\0\0\0b\0", 1)
    assert walk(mcap).messages == []  # (log time and size far from their bounds)
    now[0] = 1.0
    w.write("/x", b"\0\1\0\0\2\0\0\0c\0", 2)
    assert [m.log_time for m in walk(mcap).messages] == [0, 1, 2]
    w.write("/x", b"\0\1\0\0\2\0\0\0d\0", 3)
    now[0] = 1.9
    w.tick()
    assert len(walk(mcap).messages) == 3
    now[0] = 2.0
    w.tick()
    assert [m.log_time for m in walk(mcap).messages] == [0, 1, 2, 3]
    w.finish()
    assert walk(mcap).footer


def test_chunks_close_at_their_size_and_log_time_bounds(tmp_path):
    w = BagWriter(tmp_path / "b", chunk_size=64 << 10, chunk_span_s=0.5, clock=lambda: 0.0)
    mcap = tmp_path / "b" / "b_0.mcap"
    w.add_topic("/x", "std_msgs/msg/String", QOS)
    payload = os.urandom(1000)
    for i in range(200):  # 1 ms apart: 0.2 s of log time, 200 kB
        w.write("/x", payload, i * 1_000_000)
    sizes = walk(mcap).chunk_sizes  # closed before the message that would take one past 64 KiB
    assert len(sizes) == 3 and all((64 << 10) - 1031 < s <= 64 << 10 for s in sizes)
    for i in range(200, 1200):  # 10 ms apart, from 2 s on: closed before the one 0.5 s after the first
        w.write("/x", payload[:10], i * 10_000_000)
    spans = walk(mcap).chunk_spans[4:]  # (the fourth: what was left of the first 200)
    assert len(spans) == 19 and all(0.5 * S - 10_000_000 == t1 - t0 for t0, t1 in spans)
    w.finish()


class FullDisk(io.RawIOBase):
    """A file on a disk with `room` bytes left: writes what fits, then ENOSPC (as a real one does)."""

    def __init__(self, path, room: int) -> None:
        self.f = builtins.open(path, "wb", buffering=0)
        self.room = room

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        if (offset, whence) != (0, io.SEEK_CUR):
            raise io.UnsupportedOperation("a FullDisk only tells where it is")
        return self.f.tell()

    def write(self, b) -> int:
        if self.room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(b), self.room)
        self.f.write(bytes(memoryview(b)[:n]))
        self.room -= n
        return n

    def close(self) -> None:
        self.f.close()
        super().close()


def test_a_full_disk_stops_the_writer_with_a_clear_error_and_keeps_what_was_complete(tmp_path, recording, monkeypatch):
    sc, msgs = recording
    with BagWriter(tmp_path / "whole") as w:
        write(w, msgs)
    room = (tmp_path / "whole" / "whole_0.mcap").stat().st_size // 2  # the disk fills halfway through

    def full_disk_open(path, mode="r", *args, **kwargs):
        if "w" in mode and str(path).endswith(".mcap"):
            return io.BufferedWriter(FullDisk(path, room))
        return builtins.open(path, mode, *args, **kwargs)

    monkeypatch.setattr(bag_mod, "open", full_disk_open, raising=False)
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "scenario.yaml").write_text(sc.to_yaml())
    w = BagWriter(bag)
    with pytest.raises(bag_mod.BagWriteError) as err:
        write(w, msgs)
    text = str(err.value)
    assert str(bag / "bag_0.mcap") in text and "ENOSPC" in text and "No space left on device" in text
    assert "hmr bag recover" in text
    with pytest.raises(bag_mod.BagWriteError):  # and it stays stopped
        w.write(T.CLOCK.name, msgs[0][3], 0)
    w.finish()  # nothing more to write: no error, no metadata for a bag that is not complete
    assert not (bag / "metadata.yaml").exists()
    monkeypatch.undo()
    mcap = bag / "bag_0.mcap"
    cut = walk(mcap)
    assert mcap.stat().st_size == room and "cut off" in cut.stopped
    assert cut.messages and [m.data for m in cut.messages] == [d for _, _, _, d in msgs[: len(cut.messages)]]
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0, r.stderr
    assert walk(mcap).messages == cut.messages and f"{room - cut.end} bytes dropped" in r.stdout


def test_overwrite_takes_a_recovered_bag(tmp_path, recording):
    """The original a recovery kept (<name>_0.mcap.cut) is a run's file: --overwrite may replace it."""
    from hmr.bagdir import claim

    bag, _ = killed_bag(tmp_path, recording)
    assert hmr("bag", "recover", str(bag)).returncode == 0
    lock = claim(bag, overwrite=True)
    lock.release()
    assert sorted(p.name for p in bag.iterdir()) == [".hmr-run.lock"]


# --- disk space before the run ----------------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    [
        "standard_sway.yaml",
        "line_tension_ideal_surge.yaml",
        "closed_loop_beyond_lee_hydraulic.yaml",
        "clamping_base_5.yaml",
    ],
)
def test_the_bag_size_estimate_is_above_what_the_writer_writes(tmp_path, name):
    """The estimate (hmr.launcher.estimate_bag_bytes) against the recorder's writer on the same
    graph's messages: never below, and not so far above that it refuses runs that would fit."""
    from hmr.launcher import estimate_bag_bytes

    sc, msgs = record(name, ["duration_s=20", "summary.settle_after_s=10"])
    with BagWriter(tmp_path / "b") as w:
        write(w, msgs)
    size = (tmp_path / "b" / "b_0.mcap").stat().st_size
    need = estimate_bag_bytes(sc)
    assert size <= need <= 10 * size + (4 << 20), (size, need)
    longer = estimate_bag_bytes(scenario.load(SCENARIOS / name, ["duration_s=200", "summary.settle_after_s=10"]))
    assert need < longer < 10 * need


def test_the_disk_space_check_refuses_below_the_estimate(tmp_path):
    from hmr.bagdir import BagDirError, check_disk_space

    bag = tmp_path / "new" / "bag"  # (does not exist yet: its nearest existing parent's file system)
    check_disk_space(bag, 50_000_000, free_bytes=50_000_000)
    with pytest.raises(BagDirError) as e:
        check_disk_space(bag, 50_000_000, free_bytes=49_999_999)
    msg = str(e.value)
    assert str(bag) in msg and "50.0 MB free" in msg and "about 50.0 MB" in msg
    # --overwrite: what the bag it replaces holds counts as free
    check_disk_space(bag, 50_000_000, free_bytes=30_000_000, freed_bytes=20_000_000)
    with pytest.raises(BagDirError, match=r"30.0 MB free on its file system \(\+ 19.0 MB in the bag it replaces\)"):
        check_disk_space(bag, 50_000_000, free_bytes=30_000_000, freed_bytes=19_000_000)
    check_disk_space(bag, 50_000_000)  # the real free space of tmp_path's file system (more than that)


def test_the_bytes_overwrite_would_free_are_those_of_the_bag_s_own_files(tmp_path):
    from hmr.bagdir import size_of

    bag = tmp_path / "bag"
    (bag / "logs").mkdir(parents=True)
    (bag / "a_0.mcap").write_bytes(bytes(1000))
    (bag / "logs" / "plant.log").write_bytes(bytes(234))
    (tmp_path / "elsewhere").write_bytes(bytes(10_000))
    (bag / "link").symlink_to(tmp_path / "elsewhere")  # (a link's target is not the bag's)
    assert size_of(bag) == 1234 and size_of(tmp_path / "none") == 0 and size_of(bag / "link") == 0


def test_hmr_run_refuses_a_run_its_disk_has_no_room_for(tmp_path, monkeypatch, capsys):
    """Exit 2 before the bag is claimed or a process started (the launcher is never run)."""
    from hmr import bagdir, cli, launcher

    real = shutil.disk_usage
    monkeypatch.setattr(bagdir.shutil, "disk_usage", lambda p: real(p)._replace(free=10_000_000))
    monkeypatch.setattr(launcher.Launcher, "run", lambda self: pytest.fail("the run started"))
    bag = tmp_path / "bag"
    code = cli.main(["run", str(SCENARIOS / "standard_sway.yaml"), "--bag", str(bag), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "not enough disk space" in err and "10.0 MB free" in err and str(bag) in err
    assert not bag.exists()
