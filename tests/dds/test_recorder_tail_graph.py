"""A recorder that loses at most a bounded tail, over DDS (issue 10 item 3): the recorder of a real
graph SIGKILLed mid-run, or its file size limited mid-run (a stand-in for a full disk), leaves an
MCAP that an independent reader (tests/mcapwalk.py) reads up to its last complete chunk; the run
ends with exit 1 naming the recorder; `hmr bag recover` rebuilds the bag and `hmr summary` reads it.
Real ROS 2 processes on a ROS_DOMAIN_ID of their own; every one stopped by process group (conftest)."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess

import pytest
from conftest import HMR, REPO, wait_for
from mcapwalk import walk

from hmr_runtime import topics as T

pytestmark = pytest.mark.dds
SETS = ("duration_s=600", "summary.settle_after_s=1", "excitation.ramp_s=1", "lockstep.timeout_s=5")
DT_NS = 20_000_000  # standard_sway's exchange step (50 Hz)
S = 1_000_000_000


def start(runs, name: str, chunks: int):
    """A long standard_sway run, once `chunks` chunks of it are on disk and the run has stepped
    for a second of sim time in them. (Counting chunks alone is not enough: the recorder flushes its
    open chunk each second of wall time, so while the launcher arms the nodes a few chunks of
    lifecycle events and /rosout can be on disk before the first /clock.)"""
    p, bag = runs.start("standard_sway.yaml", *SETS, name=name)
    mcap = bag / f"{name}_0.mcap"

    def stepping() -> bool:
        if not mcap.is_file():
            return False
        w = walk(mcap)
        return w.chunks >= chunks and sum(m.topic == T.CLOCK.name for m in w.messages) > S // DT_NS

    wait_for(lambda: p.poll() is not None or stepping(), 180, "chunks of a stepping run on disk")
    assert p.poll() is None, p.communicate()[1][-3000:]
    return p, bag, mcap, json.loads((bag / "pids.json").read_text())["recorder"]


def hmr(*args):
    return subprocess.run(HMR + list(args), capture_output=True, text=True, cwd=REPO, timeout=120)


def recovered_and_summarised(bag, mcap, cut):
    r = hmr("bag", "recover", str(bag))
    assert r.returncode == 0, r.stderr
    assert (bag / (mcap.name + ".cut")).stat().st_size == cut.size
    w = walk(mcap)
    assert w.footer and w.messages == cut.messages  # every message read from the cut file, as it was
    s = hmr("summary", str(bag))
    assert s.returncode == 0, s.stderr
    assert "relative motion" in s.stdout


def test_a_sigkilled_recorder_leaves_a_bag_readable_to_its_last_chunk(runs):
    p, bag, mcap, pid = start(runs, "killed", chunks=3)
    os.kill(pid, signal.SIGKILL)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1 and "node recorder died" in err, err[-3000:]
    cut = walk(mcap)
    assert not cut.footer and cut.chunks >= 3 and cut.messages, cut.stopped
    # The plant steps only once the recorder has answered the step before (lockstep barrier): the
    # /clock it published last is at most one step past the last the recorder logged, and what
    # the recorder lost is its open chunk (or the one it was flushing), spanning < 1 s of sim time.
    sent = json.loads((bag / "stats" / "plant.json").read_text())["published"][T.CLOCK.name]
    last_kept = max(m.log_time for m in cut.messages if m.topic == T.CLOCK.name)
    assert (sent - 1) * DT_NS - last_kept < S + 2 * DT_NS, (sent, last_kept)
    assert all(t1 - t0 < S for t0, t1 in cut.chunk_spans)
    recovered_and_summarised(bag, mcap, cut)


def test_a_recorder_that_cannot_write_stops_the_run_with_a_clear_reason(runs):
    """A full disk, by a stand-in: RLIMIT_FSIZE set on the running recorder process (prlimit), so
    its writes past that size fail with EFBIG as a full disk's fail with ENOSPC (Python ignores
    SIGXFSZ; the error path is the same OSError). Only the recorder is limited: the launcher, the
    other nodes and the summary still write."""
    p, bag, mcap, pid = start(runs, "full", chunks=2)
    limit = mcap.stat().st_size + 100_000
    resource.prlimit(pid, resource.RLIMIT_FSIZE, (limit, limit))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1, err[-3000:]
    # the reason names the recorder, the bag file and the error
    assert "node recorder died (exit code 3)" in err and str(mcap) in err, err[-3000:]
    assert "File too large (EFBIG)" in err and "hmr bag recover" in err
    cut = walk(mcap)
    assert mcap.stat().st_size <= limit and not cut.footer and cut.chunks > 2
    assert not (bag / "metadata.yaml").exists()  # (written only for a finished bag; recover writes it)
    recovered_and_summarised(bag, mcap, cut)
