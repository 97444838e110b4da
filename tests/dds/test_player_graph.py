"""`hmr play` as a rosbag2 user drives it (issue 11 item 7), over DDS: started paused, its services
(is_paused, play_next, seek, set_rate, get_rate, resume), a topic remapped and others left out by
regex, /clock from the playback time (standing still while paused), each topic offered with its
recorded QoS (a latched topic latched again), --playback-duration, and the terminal's keys (a pty
as its stdin)."""

from __future__ import annotations

import os
import pty
import subprocess
import time

import pytest
import rclpy
from conftest import HMR, REPO, Runs, stop_group, wait_for
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from hmr.recorder.bag import read_raw
from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment
from hmr_runtime.node import message_type, stamp_ns

pytestmark = pytest.mark.dds
RIG = "/rig1/relative_motion"


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    runs = Runs(tmp_path_factory.mktemp("player"))
    try:
        rc, _, err, b = runs.run(
            "standard_surge.yaml", "duration_s=4", "summary.settle_after_s=2", "excitation.ramp_s=1", name="src"
        )
        assert rc == 0, err
        yield b
    finally:
        runs.cleanup()


@pytest.fixture
def domain():
    lease = DomainLease()
    saved = dict(os.environ)
    os.environ.update(ros_environment(lease.domain_id))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("player_test", context=ctx, start_parameter_services=False)
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield lease.domain_id, node, ex
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        os.environ.clear()
        os.environ.update(saved)
        lease.release()


def player(bag, domain_id, *args, stdin=subprocess.DEVNULL):
    return subprocess.Popen(
        [*HMR, "play", str(bag), "--domain-id", str(domain_id), *args],
        cwd=REPO, stdin=stdin, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip


def call(node, ex, name, req=None, timeout=30):
    from rosbag2_interfaces import srv

    typ = {"is_paused": srv.IsPaused, "play_next": srv.PlayNext, "seek": srv.Seek, "set_rate": srv.SetRate,
           "get_rate": srv.GetRate, "resume": srv.Resume, "pause": srv.Pause, "burst": srv.Burst,
           "stop": srv.Stop}[name]  # fmt: skip
    cli = node.create_client(typ, f"/rosbag2_player/{name}")  # (rosbag2's player's node name and types)
    assert cli.wait_for_service(timeout_sec=timeout), f"/rosbag2_player/{name} not offered"
    fut = cli.call_async(req or typ.Request())
    ex.spin_until_future_complete(fut, timeout_sec=timeout)
    assert fut.done(), name
    return fut.result()


def wait_keys(master):
    """Until the player reads its keys: it has put its terminal (the pty) in cbreak mode, as the
    pty's settings read from our side say."""
    import termios

    wait_for(lambda: not termios.tcgetattr(master)[3] & termios.ICANON, 30, "the player's keys")


def drain(ex, seconds=1.0):
    """Take what is still on its way to the test's subscribers for `seconds`."""
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)


def motion_played(node, bag):
    """The stamps of /sim/relative_motion as a subscriber receives them (a list that fills), and as
    the bag holds them."""
    from nav_msgs.msg import Odometry

    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)
    got: list[int] = []
    node.create_subscription(Odometry, T.RELATIVE_MOTION.name, lambda m: got.append(stamp_ns(m.header.stamp)), qos)
    recorded = [
        stamp_ns(deserialize_message(m.data, message_type(m.type)).header.stamp)
        for m in read_raw(bag, {T.RELATIVE_MOTION.name})
    ]
    return got, recorded


def test_paused_playback_is_driven_by_its_services(bag, domain):
    from nav_msgs.msg import Odometry
    from rosbag2_interfaces import srv
    from rosgraph_msgs.msg import Clock

    domain_id, node, ex = domain
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)
    got, clocks = [], []
    node.create_subscription(Odometry, RIG, lambda m: got.append(stamp_ns(m.header.stamp)), qos)
    node.create_subscription(Clock, T.CLOCK.name, lambda m: clocks.append(stamp_ns(m.clock)), qos)
    p = player(bag, domain_id, "--start-paused", "--clock", "50", "--remap", f"{T.RELATIVE_MOTION.name}:={RIG}",
               "--topics-regex", "^/sim/(relative_motion|state)$", "--exclude", "state$", "--wait-for", RIG,
               "--delay", "1", "--no-keys")  # fmt: skip
    try:
        assert call(node, ex, "is_paused").paused
        # (/clock starts with the playback, after --wait-for and --delay)
        wait_for(lambda: ex.spin_once(timeout_sec=0.05) or len(clocks) > 10, 30, "the clock while paused")
        assert not got and len(set(clocks)) == 1  # paused: nothing played, the clock stands still
        logged = [  # (log time, header stamp): seek goes by log time, the subscriber sees stamps
            (m.log_time_ns, stamp_ns(deserialize_message(m.data, message_type(m.type)).header.stamp))
            for m in read_raw(bag, {T.RELATIVE_MOTION.name})
        ]
        recorded = [s for _, s in logged]
        assert call(node, ex, "play_next").success
        wait_for(lambda: ex.spin_once(timeout_sec=0.05) or len(got) == 1, 30, "the message play_next released")
        assert got == recorded[:1]
        req = srv.Seek.Request()
        req.time.sec = 2
        assert call(node, ex, "seek", req).success
        assert call(node, ex, "play_next").success
        wait_for(lambda: ex.spin_once(timeout_sec=0.05) or len(got) == 2, 30, "the message after the seek")
        after = [s for t, s in logged if t >= 2 * 10**9]
        assert got[1] == after[0]
        assert not call(node, ex, "set_rate", srv.SetRate.Request(rate=0.0)).success
        assert call(node, ex, "set_rate", srv.SetRate.Request(rate=4.0)).success
        assert call(node, ex, "get_rate").rate == 4.0
        call(node, ex, "resume")
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            stop_group(p)
    assert p.returncode == 0, err
    drain(ex)
    assert got == recorded[:1] + after  # every message from the seek on, once, in order
    assert "played" in out and "on 1 topics" in out  # the regex and the exclusion left one topic
    # the clock ran on from the seek to about the bag's end (its last value, a 50 Hz tick past the last message)
    assert 2 * 10**9 <= max(clocks) <= logged[-1][0] + 10**9 // 10


def test_recorded_qos_duration_and_keys(bag, domain):
    domain_id, node, ex = domain
    master, slave = pty.openpty()
    p = player(bag, domain_id, "--start-paused", "--playback-duration", "1", "--delay", "0", stdin=slave)
    os.close(slave)
    try:
        # the latched topic is offered latched again, the others as recorded (reliable, volatile)
        def offered(topic):
            return [i.qos_profile for i in node.get_publishers_info_by_topic(topic) if i.node_name == "rosbag2_player"]

        wait_for(lambda: offered(T.READY.name) and offered(T.RELATIVE_MOTION.name), 30, "the player's publishers")
        assert offered(T.READY.name)[0].durability == DurabilityPolicy.TRANSIENT_LOCAL
        (q,) = offered(T.RELATIVE_MOTION.name)
        assert (q.durability, q.reliability) == (DurabilityPolicy.VOLATILE, ReliabilityPolicy.RELIABLE)
        wait_for(lambda: call(node, ex, "is_paused").paused, 30, "paused")
        wait_keys(master)
        os.write(master, b" ")  # the space key: resume
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            stop_group(p)
        os.close(master)
    assert p.returncode == 0, err
    assert "playing" in out
    first = min(m.log_time_ns for m in read_raw(bag))
    n = sum(1 for m in read_raw(bag) if m.log_time_ns <= first + 10**9)
    assert f"played {n} messages" in out  # --playback-duration 1: the first second of the bag


def test_every_key_in_a_terminal_does_what_its_help_says(bag, domain):
    """The player's keys (KEYS_HELP), typed into its terminal (a pty as its stdin): s and -> each
    release one message while paused, up/down the rate x1.1 and back, space resumes, q stops the
    playback before the bag's end - each seen from outside (a subscriber, the services)."""
    from hmr.player import KEYS_HELP

    domain_id, node, ex = domain
    got, recorded = motion_played(node, bag)
    master, slave = pty.openpty()
    # (a quarter of real time: the 4 s bag would take 16 s, so q stops it well before its end)
    p = player(bag, domain_id, "--start-paused", "--rate", "0.25", "--topics", T.RELATIVE_MOTION.name,
               "--wait-for", T.RELATIVE_MOTION.name, "--delay", "0", stdin=slave)  # fmt: skip
    os.close(slave)

    def spin_until(cond, what):
        wait_for(lambda: ex.spin_once(timeout_sec=0.05) or cond(), 30, what)

    try:
        wait_keys(master)
        wait_for(lambda: call(node, ex, "is_paused").paused, 30, "paused")
        os.write(master, b"s")
        spin_until(lambda: len(got) == 1, "the message s released")
        os.write(master, b"\x1b[C")  # (right arrow)
        spin_until(lambda: len(got) == 2, "the message -> released")
        assert call(node, ex, "is_paused").paused and got == recorded[:2]
        os.write(master, b"\x1b[A")  # (up arrow)
        spin_until(lambda: call(node, ex, "get_rate").rate == pytest.approx(0.275), "the rate up")
        os.write(master, b"\x1b[B")  # (down arrow)
        spin_until(lambda: call(node, ex, "get_rate").rate == pytest.approx(0.25), "the rate down")
        os.write(master, b" ")
        spin_until(lambda: not call(node, ex, "is_paused").paused, "resumed")
        spin_until(lambda: len(got) >= 4, "messages played on")  # (10 Hz at a quarter: one every 0.4 s)
        os.write(master, b"q")
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            stop_group(p)
        os.close(master)
    assert p.returncode == 0, err
    assert KEYS_HELP in out and "rate 0.275" in out and "rate 0.25" in out and "playing" in out
    drain(ex)
    assert 4 <= len(got) < len(recorded) and got == recorded[: len(got)]  # stopped before the end, in order
    assert f"played {len(got)} messages on 1 topics" in out


def test_burst_releases_that_many_and_stop_ends_the_playback(bag, domain):
    """rosbag2's Burst (paused: the next N messages as fast as they go, answered once out, with how
    many) and Stop (the playback ends there, the player exits 0)."""
    from rosbag2_interfaces import srv

    domain_id, node, ex = domain
    got, recorded = motion_played(node, bag)
    p = player(bag, domain_id, "--start-paused", "--topics", T.RELATIVE_MOTION.name,
               "--wait-for", T.RELATIVE_MOTION.name, "--delay", "0", "--no-keys")  # fmt: skip
    try:
        assert call(node, ex, "burst", srv.Burst.Request(num_messages=3)).actually_burst == 3
        wait_for(lambda: ex.spin_once(timeout_sec=0.05) or len(got) == 3, 30, "the three burst")
        assert call(node, ex, "is_paused").paused and got == recorded[:3]
        call(node, ex, "stop")
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            stop_group(p)
    assert p.returncode == 0, err
    assert "played 3 messages on 1 topics" in out and len(recorded) > 3
