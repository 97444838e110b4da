"""The player's clock and controls (hmr.playback, issue 11 item 7), in process on a fake wall
clock: when a message is due at a rate, pause / resume / play next / seek / rate as rosbag2's
player has them, and the playback time each leaves behind."""

from __future__ import annotations

import math
import threading

import pytest

from hmr.playback import PLAY, SEEK, STOP, PlaybackControl
from hmr.player import PlayError, Selection, compile_regex, parse_remaps, recorded_qos
from hmr_runtime import topics as T

S = 1_000_000_000


class Wall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def control(**kw):
    wall = Wall()
    return PlaybackControl(0, now=wall, bounds_ns=(0, 10 * S), **kw), wall


def returns(ctl, log_ns, advance=None, wall=None):
    """wait_due in a thread; optionally move the fake wall on once it waits. Its answer, or None."""
    out = []
    t = threading.Thread(target=lambda: out.append(ctl.wait_due(log_ns, max_wait_s=0.01)))
    t.start()
    t.join(0.2)
    if t.is_alive() and advance is not None:
        wall.t += advance
        t.join(5.0)
    if t.is_alive():
        ctl.stop()
        t.join(5.0)
        return None
    return out[0]


def test_a_message_is_due_when_playback_time_reaches_it_at_the_rate():
    ctl, wall = control(rate=2.0)
    assert returns(ctl, 1 * S) is None  # not due at wall +0 (the thread was stopped)
    ctl, wall = control(rate=2.0)
    wall.t += 0.4
    assert ctl.time_ns() == pytest.approx(0.8 * S)
    assert returns(ctl, 1 * S, advance=0.1, wall=wall) == PLAY  # due at wall +0.5 s: 1 s of bag at rate 2


def test_pause_freezes_playback_time_and_resume_goes_on_from_it():
    ctl, wall = control()
    wall.t += 1.0
    ctl.pause()
    wall.t += 5.0
    assert ctl.is_paused() and ctl.time_ns() == pytest.approx(1 * S)
    assert returns(ctl, int(1.5 * S)) is None  # nothing is due while paused
    ctl, wall = control()
    wall.t += 1.0
    ctl.pause()
    wall.t += 5.0
    ctl.resume()
    wall.t += 0.25
    assert not ctl.is_paused() and ctl.time_ns() == pytest.approx(1.25 * S)
    assert ctl.toggle() is True and ctl.toggle() is False


def test_play_next_releases_one_message_while_paused_and_moves_time_to_it():
    ctl, wall = control(paused=True)
    assert ctl.play_next()
    assert returns(ctl, 3 * S) == PLAY and ctl.time_ns() == 3 * S
    assert returns(ctl, 4 * S) is None  # one grant, one message
    ctl, wall = control()
    assert not ctl.play_next()  # not paused
    ctl.pause()
    ctl.finished()
    assert not ctl.play_next()  # nothing left


def test_seek_inside_the_bag_restarts_from_there_and_outside_is_refused():
    ctl, wall = control()
    assert not ctl.seek(11 * S) and not ctl.seek(-1)
    assert ctl.seek(7 * S)
    assert returns(ctl, 1 * S) == SEEK and ctl.take_seek() == 7 * S
    assert ctl.time_ns() == 7 * S
    ctl.pause()
    assert ctl.seek(2 * S) and ctl.time_ns() == 2 * S  # paused: it stays there


def test_a_rate_change_keeps_the_time_and_changes_the_slope():
    ctl, wall = control()
    wall.t += 2.0
    assert ctl.set_rate(4.0) and ctl.get_rate() == 4.0
    assert ctl.time_ns() == pytest.approx(2 * S)
    wall.t += 0.5
    assert ctl.time_ns() == pytest.approx(4 * S)
    for bad in (0.0, -1.0, math.nan, math.inf):
        assert not ctl.set_rate(bad)
    assert ctl.get_rate() == 4.0
    with pytest.raises(ValueError, match="rate"):
        PlaybackControl(0, rate=0.0)


def test_stop_ends_a_wait():
    ctl, wall = control(paused=True)
    ctl.stop()
    assert ctl.wait_due(1 * S) == STOP


# --- options checked at the edge -------------------------------------------------------------
def test_remaps_regexes_and_selection():
    assert parse_remaps([f"{T.PLANT_STATE.name}:=/rig1/sim/state"]) == {T.PLANT_STATE.name: "/rig1/sim/state"}
    for bad in ("/a", "/a:=b", "a:=/b", "/a:=/b c"):
        with pytest.raises(PlayError, match="--remap"):
            parse_remaps([bad])
    with pytest.raises(PlayError, match=r"--exclude '\('"):
        compile_regex("--exclude", "(")
    sel = Selection(regex="^/sim/", exclude=("state$",), remap={T.EXCITATION.name: "/x"})
    names = (T.PLANT_STATE.name, T.EXCITATION.name, T.CLOCK.name, T.RELATIVE_MOTION.name)
    assert [t for t in names if sel.chosen(t)] == [T.EXCITATION.name, T.RELATIVE_MOTION.name]
    assert sel.name(T.EXCITATION.name) == "/x" and sel.name(T.CLOCK.name) == T.CLOCK.name


def test_the_recorded_qos_is_offered_again():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    latched = {"offered_qos_profiles": "- reliability: reliable\n  durability: transient_local\n  depth: 1\n"}
    q = recorded_qos(latched)
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL and q.reliability == ReliabilityPolicy.RELIABLE
    assert q.depth >= 200
    q = recorded_qos({"offered_qos_profiles": "- reliability: best_effort\n  durability: volatile\n  depth: 5\n"})
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.durability == DurabilityPolicy.VOLATILE
    mixed = "- {reliability: best_effort, durability: volatile}\n- {reliability: reliable, durability: volatile}\n"
    assert recorded_qos({"offered_qos_profiles": mixed}).reliability == ReliabilityPolicy.RELIABLE
    assert recorded_qos({}).reliability == ReliabilityPolicy.RELIABLE  # (nothing recorded: what every reader takes)
    assert recorded_qos({"offered_qos_profiles": "{{{"}).durability == DurabilityPolicy.VOLATILE


@pytest.mark.parametrize(
    "kw, option",
    [({"rate": 0.0}, "--rate"), ({"rate": 1e300}, "--rate"), ({"clock_hz": 0.0}, "--clock"),
     ({"clock_hz": 5000.0}, "--clock"), ({"clock_hz": 50.0, "publish_clock": False}, "--no-clock"),
     ({"delay_s": -1.0}, "--delay"), ({"remap": {"/a": "/c", "/b": "/c"}}, "same name"),
     ({"start_s": -1.0}, "--start"), ({"playback_duration_s": 0.0}, "--playback-duration"),
     ({"exclude": ["("]}, "--exclude"), ({"topics_regex": "["}, "--topics-regex")],
)  # fmt: skip
def test_bad_options_are_refused_by_name_before_anything_starts(tmp_path, kw, option):
    from hmr.player import play

    with pytest.raises(PlayError, match=option):
        play(tmp_path / "no_such_bag", **kw)  # (refused before the bag is even read)


def test_a_play_next_grant_does_not_outlive_a_resume_or_a_seek():
    ctl, wall = control(paused=True)
    assert ctl.play_next()
    ctl.resume()
    ctl.pause()
    assert returns(ctl, 5 * S) is None  # (the grant went with the resume: nothing released)
    ctl, wall = control(paused=True)  # (returns() stopped that one)
    assert ctl.play_next() and ctl.seek(2 * S)
    assert returns(ctl, 1 * S) == SEEK and ctl.take_seek() == 2 * S
    assert returns(ctl, 3 * S) is None  # (nor does it outlive a seek)


def test_a_seek_asked_before_playback_starts_wins_over_the_start():
    ctl, wall = control()
    assert ctl.seek(5 * S)
    wall.t += 3.0  # (--wait-for, --delay)
    ctl.restart(0)  # playback starts: the pending seek is not undone
    assert returns(ctl, 0) == SEEK and ctl.take_seek() == 5 * S
    assert ctl.time_ns() == 5 * S  # taken now: the time is the seek's, not start + the wait
    wall.t += 0.5
    assert ctl.time_ns() == pytest.approx(5.5 * S)


def test_the_rate_is_bounded():
    ctl, wall = control()
    assert not ctl.set_rate(1e300) and ctl.get_rate() == 1.0
    assert ctl.set_rate(1e6)


def test_the_clock_ticks_at_its_rate_on_a_fixed_schedule_and_skips_what_it_was_late_for():
    """--clock HZ (issue 11 item 7): tick i at t0 + i / HZ on the (fake) wall clock - the time the
    publishing and the wake-up take does not slow it (waiting 1/HZ after each publication did:
    2.3 ms a tick here, 115 ms over 50 ticks); after a stall the ticks missed are skipped, not made
    up in a burst; each tick publishes the playback time."""
    from hmr.player import _clock

    ctl, wall = control()
    sent: list[tuple[float, int]] = []

    class Pub:
        def publish(self, msg):
            assert msg.clock.sec * S + msg.clock.nanosec == ctl.time_ns()  # (the playback time, now)
            sent.append((wall.t, ctl.time_ns()))
            wall.t += 0.002  # (each publication takes 2 ms)

    class Done:
        def wait(self, timeout):
            wall.t += timeout + 0.0003  # (each wake-up 0.3 ms late)
            if len(sent) == 20:
                wall.t += 0.5  # (a stall of half a second)
            return len(sent) >= 60

    t0 = wall.t
    _clock(Pub(), ctl, 50.0, Done(), now=wall)
    times = [t for t, _ in sent]
    assert len(sent) == 60
    for i, t in enumerate(times[:20]):  # (on schedule: the wake-up's lateness only, never accumulated)
        assert t - (t0 + (i + 1) / 50.0) == pytest.approx(0.0003, abs=1e-9)
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert min(gaps) >= 0.02 - 1e-9  # (after the stall: no burst)
    assert 0.5 <= gaps[19] < 0.5 + 2 * 0.02  # (the stall; the next tick on the schedule again)
    for t in times[21:]:
        k = round((t - t0 - 0.0003) * 50.0)
        assert t - (t0 + k / 50.0) == pytest.approx(0.0003, abs=1e-9)
    assert all(b > a for (_, a), (_, b) in zip(sent, sent[1:], strict=False))  # (playing: it runs on)


def test_burst_releases_that_many_while_paused_and_says_how_many_went_out():
    """rosbag2's Burst: paused, the next n grants (0: all that are left) taken as fast as the player
    asks, burst() answering once they are out with how many; not paused: 0, nothing released; the
    bag's end (finished) before n: the number that went out."""
    ctl, wall = control(paused=True)
    out = []

    def player(n_msgs):
        for k in range(n_msgs):
            if ctl.wait_due(k * S // 10) != PLAY:
                return
            out.append(k)
        ctl.finished()

    t = threading.Thread(target=player, args=(8,))
    t.start()
    assert ctl.burst(3, timeout_s=10) == 3
    assert ctl.is_paused() and wall.t == 100.0  # (no wall time needed: they go as fast as they are taken)
    assert ctl.burst(0, timeout_s=10) == 5  # (all that are left: the bag's end says when)
    t.join(10)
    assert out == list(range(8))
    ctl, _ = control()
    assert ctl.burst(3, timeout_s=0.1) == 0  # (playing: not a burst)


def test_a_burst_of_the_whole_bag_ends_at_the_bag_s_end_when_looping_too():
    """burst(0) in a looping player: the rest of this pass, answered at the loop's restart - not
    the bag again and again with the services blocked (the player's executor waits on it)."""
    ctl, _ = control(paused=True)
    out = []

    def player():  # (a looping player: two passes of 5 messages, then stopped)
        for _ in range(2):
            for k in range(5):
                if ctl.wait_due(k * S // 10, max_wait_s=0.01) != PLAY:
                    break
                out.append(k)
            ctl.restart(0, again=True)
        ctl.stop()

    t = threading.Thread(target=player)
    t.start()
    assert ctl.burst(2, timeout_s=10) == 2
    assert ctl.burst(0, timeout_s=10) == 3  # (the rest of the pass: 2, 3, 4)
    ctl.stop()
    t.join(10)
    assert out[:5] == [0, 1, 2, 3, 4]
