"""The live view through the graph (issue 11 item 8): `hmr run --foxglove-port` serves the run to a
Foxglove WebSocket client while it runs, and `hmr play --foxglove-port` serves a bag; what the
client receives is what the bag holds, bit for bit, at the bag's log times, and the server's time
is sim time. The client is independent of foxglove-sdk (tests/foxglove_client.py)."""

from __future__ import annotations

import subprocess

import pytest
from conftest import HMR, REPO, Runs, stop_group
from foxglove_client import Received, connect_retry, listen
from test_live import free_port

from hmr.recorder.bag import read_raw
from hmr_runtime import topics as T

pytestmark = pytest.mark.dds
SHORT = ("duration_s=20", "summary.settle_after_s=10", "excitation.ramp_s=2")


def bag_messages(bag, topic):
    return [(m.log_time_ns, bytes(m.data)) for m in read_raw(bag, {topic})]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A 20 s standard-system run served live, and what one client received from it."""
    runs = Runs(tmp_path_factory.mktemp("live"))
    try:
        port = free_port()
        p, bag = runs.start("standard_sway.yaml", *SHORT, name="live", extra=("--foxglove-port", str(port)))
        ws = connect_retry(port, 120)
        got = listen(ws, Received(), until=lambda: p.poll() is not None)  # (until the server closes)
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        assert f"ws://127.0.0.1:{port}" in err  # (the progress header says where to connect)
        yield runs, bag, got
    finally:
        runs.cleanup()


def test_a_run_is_served_live_as_it_is_recorded(served):
    _, bag, got = served
    recorded = {m.topic for m in read_raw(bag)} - {T.RECORDER_PROGRESS.name}
    advertised = {c["topic"] for c in got.channels.values()}
    assert recorded <= advertised, recorded - advertised  # every recorded topic is a channel
    for topic in (T.RELATIVE_MOTION.name, T.MEAS_POSITION.name, T.ESTIMATE.name, T.CLOCK.name):
        want, live = bag_messages(bag, topic), got.of(topic)
        # the client connected before the first step (the start gate takes longer): every message
        # the bag holds, in order, bit for bit, at its log time
        assert live == want, f"{topic}: {len(live)} received, {len(want)} in the bag"
    steps = [t for t, _ in bag_messages(bag, T.PLANT_STATE.name)]
    assert got.times == sorted(set(got.times)) and got.times[-1] == steps[-1]  # the server's clock is sim time
    assert set(steps) <= set(got.times)


def test_a_bag_is_served_live_as_it_is_played(served):
    runs, bag, _ = served
    port = free_port()
    cmd = [*HMR, "play", str(bag), "--rate", "10", "--delay", "3", "--foxglove-port", str(port)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                         start_new_session=True)  # fmt: skip
    try:
        ws = connect_retry(port, 60)
        got = listen(ws, Received(), until=lambda: p.poll() is not None)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            stop_group(p)
    assert p.returncode == 0, err
    assert f"live view ws://127.0.0.1:{port}" in out
    for topic in (T.RELATIVE_MOTION.name, T.MEAS_POSITION.name):
        assert got.of(topic) == bag_messages(bag, topic), topic  # (the client was up during --delay)
    assert got.times[-1] == max(t for t, _ in bag_messages(bag, T.CLOCK.name))
