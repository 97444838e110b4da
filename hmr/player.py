"""Player: publishes a bag's topics again, paced by the bag's log time (sim time), with /clock
from the bag - so a recorded run can drive the control nodes, a plot tool or a HIL bench again.

As rosbag2's player: each topic is published with the QoS its recorder saw offered (a latched
topic latched again), topics are chosen by name or regex and left out by regex, remapped, and the
playback can start paused, be paused, resumed, stepped one message, burst, sought, sped up and
stopped - from services (`/rosbag2_player/pause`, ... with rosbag2_interfaces' types: vendored in
msgs/rosbag2_interfaces) and from the keys of the terminal it runs in. `--clock HZ` publishes
/clock from the playback time instead of the bag's own. The timing and controls are
hmr.playback (pure, tested in process)."""

from __future__ import annotations

import math
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment

from .playback import PLAY, SEEK, STOP, PlaybackControl, check_rate
from .recorder.bag import check_readable, mcap_path, read_raw

NODE = "rosbag2_player"  # (rosbag2's player's name: its services /rosbag2_player/pause, ...)
SERVICES = ("pause", "resume", "toggle_paused", "is_paused", "play_next", "seek", "set_rate", "get_rate")
KEYS_HELP = "keys: space pause/resume, s or -> play next, up/down rate x1.1 / /1.1, q stop"
MIN_DEPTH = 200  # a recorded KEEP_LAST depth of 1 would drop messages a late reader has not taken yet


class PlayError(ValueError):
    """A bad option or bag, named (hmr play exits 2)."""


@dataclass(frozen=True)
class Selection:
    """Which recorded topics are played, under which names."""

    topics: set[str] | None = None  # only these (None: all)
    regex: str | None = None  # only topics matching (re.search)
    exclude: tuple[str, ...] = ()  # not topics matching any (re.search)
    remap: dict[str, str] | None = None  # recorded name -> published name

    def chosen(self, topic: str) -> bool:
        if self.topics and topic not in self.topics:
            return False
        if self.regex is not None and not re.search(self.regex, topic):
            return False
        return not any(re.search(x, topic) for x in self.exclude)

    def name(self, topic: str) -> str:
        return (self.remap or {}).get(topic, topic)


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """['/a:=/b', ...] (ROS remapping syntax) -> {'/a': '/b'}, each name checked."""
    out: dict[str, str] = {}
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not _is_topic(src) or not _is_topic(dst):
            raise PlayError(f"--remap {item!r}: expected /recorded/topic:=/new/topic (absolute topic names)")
        out[src] = dst
    return out


def _is_topic(name: str) -> bool:
    return bool(re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", name))


def compile_regex(option: str, pattern: str) -> str:
    try:
        re.compile(pattern)
    except re.error as e:
        raise PlayError(f"{option} {pattern!r}: not a regular expression ({e})") from None
    return pattern


def recorded_qos(metadata: dict[str, str]) -> Any:
    """The QoS to publish a channel with: what its publishers offered when it was recorded (the
    channel's offered_qos_profiles, rosbag2's metadata) - reliability and durability as offered
    when every offer agrees (else reliable, volatile: what every reader matches), history
    KEEP_LAST with at least MIN_DEPTH."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    try:
        offers = yaml.safe_load(metadata.get("offered_qos_profiles", "") or "[]") or []
    except yaml.YAMLError:
        offers = []
    offers = [o for o in offers if isinstance(o, dict)]
    rel = {str(o.get("reliability", "")) for o in offers}
    dur = {str(o.get("durability", "")) for o in offers}
    depth = max([int(o.get("depth", 0) or 0) for o in offers] + [MIN_DEPTH])
    return QoSProfile(
        reliability=ReliabilityPolicy.BEST_EFFORT if rel == {"best_effort"} else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if dur == {"transient_local"} else DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
    )


def play(
    bag_dir: Path,
    *,
    rate: float = 1.0,
    loop: bool = False,
    start_s: float = 0.0,
    topics: list[str] | None = None,
    domain_id: int | None = None,
    publish_clock: bool = True,
    max_messages: int | None = None,
    wait_for: list[str] | None = None,
    wait_timeout_s: float = 30.0,
    delay_s: float = 0.0,
    foxglove_port: int = 0,
    remap: dict[str, str] | None = None,
    topics_regex: str | None = None,
    exclude: list[str] | None = None,
    clock_hz: float | None = None,
    start_paused: bool = False,
    playback_duration_s: float | None = None,
    keys: bool | None = None,
    namespace: str = "/",
) -> int:
    """Publish the bag's messages paced by log time / rate. Publishers for every topic are created
    first; `wait_for` topics must each have matched a subscriber before the first message goes out
    (otherwise, as with any DDS publisher, messages sent before discovery completes are not seen),
    then `delay_s` more passes so the subscriber's side of the match completes too. `foxglove_port`
    > 0: every played message is also served to Foxglove (hmr.live), the bag's time as the server's.
    keys: read control keys from the terminal (default: when stdin is one); namespace: the player
    node's, and every topic it publishes goes under it (as a graph started with --namespace listens)."""
    try:
        check_rate(rate)
    except ValueError as e:
        raise PlayError(f"--rate: {e}") from None
    if not (math.isfinite(start_s) and start_s >= 0.0):
        raise PlayError(f"--start {start_s}: must be a number of seconds >= 0")
    if playback_duration_s is not None and not (math.isfinite(playback_duration_s) and playback_duration_s > 0):
        raise PlayError(f"--playback-duration {playback_duration_s}: must be a number of seconds > 0")
    if clock_hz is not None and not (math.isfinite(clock_hz) and 0.0 < clock_hz <= 1000.0):
        raise PlayError(f"--clock {clock_hz}: must be a rate in Hz, 0 < HZ <= 1000")
    if clock_hz is not None and not publish_clock:
        raise PlayError("--clock with --no-clock: choose one (--clock publishes /clock from the playback time)")
    if not (math.isfinite(delay_s) and 0.0 <= delay_s <= 3600.0):
        raise PlayError(f"--delay {delay_s}: must be a number of seconds, 0 .. 3600")
    targets = list((remap or {}).values())
    if len(set(targets)) != len(targets):
        raise PlayError(f"--remap: two topics remapped to the same name ({', '.join(sorted(targets))})")
    sel = Selection(
        set(topics) if topics else None,
        compile_regex("--topics-regex", topics_regex) if topics_regex is not None else None,
        tuple(compile_regex("--exclude", x) for x in exclude or ()),
        dict(remap or {}),
    )
    check_readable(bag_dir)  # a clear error before anything starts (the whole bag read once)
    if foxglove_port:
        from .live import check_port

        check_port(foxglove_port)
    from mcap.reader import make_reader

    with open(mcap_path(bag_dir), "rb") as f:
        summ = make_reader(f).get_summary()
    if summ is None or summ.statistics is None:
        raise PlayError(f"{mcap_path(bag_dir)}: no MCAP summary (an unfinished recording? `hmr bag recover`)")
    own_clock = clock_hz is not None
    channels = {}  # recorded topic -> (type, schema text, recorded QoS)
    for ch in summ.channels.values():
        if not sel.chosen(ch.topic) or (ch.topic == T.CLOCK.name and (own_clock or not publish_clock)):
            continue
        schema = summ.schemas[ch.schema_id]
        channels[ch.topic] = (schema.name, schema.data, dict(ch.metadata))
    recorded = {ch.topic for ch in summ.channels.values()}
    for name in topics or []:
        if name not in recorded:
            raise PlayError(f"--topics {name}: the bag has no such topic (`hmr bag info` lists them)")
    if not channels:
        raise PlayError("nothing to play: no topic of the bag is left by --topics, --topics-regex and --exclude")
    for src, dst in (sel.remap or {}).items():
        if src not in channels:
            raise PlayError(f"--remap {src}:=...: the bag plays no such topic (or it is filtered out)")
        if dst in channels and dst not in (sel.remap or {}):
            raise PlayError(f"--remap {src}:={dst}: {dst} is played too (it would carry both)")
    first_ns, last_ns = int(summ.statistics.message_start_time), int(summ.statistics.message_end_time)
    start_ns = first_ns + int(round(start_s * 1e9))
    if start_ns > last_ns:
        raise PlayError(f"--start {start_s:g}: past the bag's end ({(last_ns - first_ns) / 1e9:g} s of messages)")
    end_ns = start_ns + int(round(playback_duration_s * 1e9)) if playback_duration_s is not None else last_ns

    lease = None
    if domain_id is None and "ROS_DOMAIN_ID" not in os.environ:
        lease = DomainLease()
        domain_id = lease.domain_id
    env = ros_environment(int(domain_id if domain_id is not None else os.environ["ROS_DOMAIN_ID"]))
    os.environ.update(env)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from hmr_runtime.node import message_type

    rclpy.init()
    node = rclpy.create_node(NODE, namespace=namespace, start_parameter_services=False)
    ctl = PlaybackControl(start_ns, rate=rate, paused=start_paused, bounds_ns=(first_ns, last_ns))
    for sig in (signal.SIGINT, signal.SIGTERM):  # (stopped at the next message; the keys' terminal restored)
        signal.signal(sig, lambda *a: ctl.stop())
    pubs: dict[str, Any] = {}
    for topic, (type_name, _, meta) in channels.items():
        pubs[topic] = node.create_publisher(
            message_type(type_name), T.in_namespace(sel.name(topic)), recorded_qos(meta)
        )
    clock_pub = node.create_publisher(Clock, T.in_namespace(T.CLOCK.name), 10) if own_clock else None
    _services(node, ctl)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    done = threading.Event()  # (the threads stop on it)
    threads = [threading.Thread(target=_spin, args=(executor, done), daemon=True)]
    clock = (
        threading.Thread(target=_clock, args=(clock_pub, ctl, clock_hz, done), daemon=True)
        if clock_pub is not None and clock_hz is not None
        else None
    )  # (started with the playback, not before: /clock must not run during --wait-for and --delay)
    use_keys = _foreground_terminal() if keys is None else keys
    if use_keys:
        threads.append(threading.Thread(target=_keys, args=(ctl, done), daemon=True))
    live = None
    sent = 0
    try:
        for t in threads:
            t.start()
        if foxglove_port:
            from .live import LiveView

            live = LiveView(
                foxglove_port,
                name=f"hmr play {bag_dir.name}",
                topics=[(sel.name(topic), type_name, data) for topic, (type_name, data, _) in channels.items()],
            )
        _wait_for_subscribers(pubs, sel, wait_for or [], wait_timeout_s)
        threading.Event().wait(delay_s)
        print(
            f"hmr play {bag_dir}: ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, rate {rate:g}"
            + (", looping" if loop else "")
            + (", paused" if start_paused else "")
            + (f", /clock at {clock_hz:g} Hz" if own_clock else "")
            + (f", live view ws://127.0.0.1:{foxglove_port}" if live else ""),
            flush=True,
        )
        if use_keys:
            print(KEYS_HELP, flush=True)
        ctl.restart(start_ns)
        if clock is not None:
            clock.start()
            threads.append(clock)
        pos = start_ns
        while True:
            outcome = STOP
            for m in read_raw(bag_dir, set(channels), start_ns=pos):
                if m.log_time_ns > end_ns or (max_messages is not None and sent >= max_messages):
                    outcome = "end"
                    break
                outcome = ctl.wait_due(m.log_time_ns)
                if outcome != PLAY:
                    break
                pubs[m.topic].publish(m.data)  # serialized bytes: rclpy publishes them as they are
                sent += 1
                if live is not None:
                    live.time(m.log_time_ns)
                    live.log(sel.name(m.topic), m.data, m.log_time_ns)
            else:
                outcome = "end"
            if outcome == SEEK:
                pos = ctl.take_seek()
                continue
            if outcome == STOP:
                break
            if loop and (max_messages is None or sent < max_messages):
                pos = start_ns
                ctl.restart(start_ns, again=True)
                continue
            break
        ctl.finished()
    finally:
        done.set()
        ctl.stop()
        for t in threads:
            t.join(timeout=2.0)
        if live is not None:
            live.close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        if lease:
            lease.release()
    print(f"played {sent} messages on {len(pubs)} topics", flush=True)
    return 0


def _wait_for_subscribers(pubs: dict[str, Any], sel: Selection, wait_for: list[str], timeout_s: float) -> None:

    by_name = {sel.name(t): p for t, p in pubs.items()}
    for topic in wait_for:
        if topic not in by_name:
            raise PlayError(f"--wait-for {topic}: the bag plays no such topic (or it is filtered out)")
        t0 = time.monotonic()
        while by_name[topic].get_subscription_count() < 1:
            if time.monotonic() - t0 > timeout_s:
                raise TimeoutError(f"--wait-for {topic}: no subscriber matched within {timeout_s:g} s")
            time.sleep(0.05)


def _services(node: Any, ctl: PlaybackControl) -> None:
    """~/pause, ~/resume, ... with rosbag2_interfaces' types (msgs/rosbag2_interfaces: vendored,
    rosbag2's .srv files verbatim), as rosbag2's player offers them."""
    from rosbag2_interfaces import srv

    from hmr_runtime.node import stamp_ns

    def simple(fn: Any) -> Any:
        def cb(req: Any, resp: Any) -> Any:
            fn()
            return resp

        return cb

    def is_paused(req: Any, resp: Any) -> Any:
        resp.paused = ctl.is_paused()
        return resp

    def play_next(req: Any, resp: Any) -> Any:
        resp.success = ctl.play_next()
        return resp

    def seek(req: Any, resp: Any) -> Any:
        resp.success = ctl.seek(stamp_ns(req.time))
        return resp

    def set_rate(req: Any, resp: Any) -> Any:
        resp.success = ctl.set_rate(req.rate)
        return resp

    def get_rate(req: Any, resp: Any) -> Any:
        resp.rate = ctl.get_rate()
        return resp

    def burst(req: Any, resp: Any) -> Any:
        resp.actually_burst = ctl.burst(int(req.num_messages))  # (waits until they are out, as rosbag2's)
        return resp

    for name, typ, cb in (
        ("pause", srv.Pause, simple(ctl.pause)),
        ("resume", srv.Resume, simple(ctl.resume)),
        ("toggle_paused", srv.TogglePaused, simple(ctl.toggle)),
        ("is_paused", srv.IsPaused, is_paused),
        ("play_next", srv.PlayNext, play_next),
        ("seek", srv.Seek, seek),
        ("set_rate", srv.SetRate, set_rate),
        ("get_rate", srv.GetRate, get_rate),
        ("burst", srv.Burst, burst),
        ("stop", srv.Stop, simple(ctl.stop)),
    ):
        node.create_service(typ, f"~/{name}", cb)


def _spin(executor: Any, done: threading.Event) -> None:
    while not done.is_set():
        executor.spin_once(timeout_sec=0.05)


def _clock(pub: Any, ctl: PlaybackControl, hz: float, done: Any, now: Callable[[], float] = time.monotonic) -> None:
    """--clock HZ: /clock from the playback time, tick i at t0 + i / HZ (a fixed schedule: the
    publishing's own time does not slow the rate; a tick the thread was too late for is skipped,
    not made up in a burst). done: its wait(timeout) returns True to stop."""
    from rosgraph_msgs.msg import Clock

    from hmr_runtime.node import to_stamp

    period = 1.0 / hz
    due = now() + period
    while not done.wait(max(0.0, due - now())):
        pub.publish(Clock(clock=to_stamp(ctl.time_ns())))
        due += period
        behind = now() - due
        if behind > 0:
            due += math.ceil(behind / period) * period


def _foreground_terminal() -> bool:
    """Is stdin a terminal we may put in cbreak mode: not our controlling terminal (no job
    control applies), or one whose foreground we are (a backgrounded `hmr play ... &` changing its
    controlling terminal's mode would be stopped by SIGTTOU)?"""
    if not sys.stdin.isatty():
        return False
    try:
        return os.tcgetpgrp(sys.stdin.fileno()) == os.getpgrp()
    except OSError:  # (ENOTTY: a terminal, but not our controlling one)
        return True


def _keys(ctl: PlaybackControl, done: threading.Event) -> None:
    """The terminal's keys (cbreak mode, restored at the end)."""
    import select
    import termios
    import tty

    fd = sys.stdin.fileno()
    try:
        old = termios.tcgetattr(fd)
    except termios.error:
        return
    try:
        tty.setcbreak(fd, termios.TCSANOW)  # (TCSANOW: a key typed before this is kept, not flushed)
        buf = ""
        while not done.is_set():
            if not select.select([fd], [], [], 0.1)[0]:
                continue
            buf += os.read(fd, 16).decode(errors="replace")
            while buf:
                if buf.startswith("\x1b[") and len(buf) < 3:
                    break  # (the rest of an arrow key is on its way)
                key, buf = (buf[:3], buf[3:]) if buf.startswith("\x1b[") else (buf[0], buf[1:])
                _key(ctl, key)
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)


def _key(ctl: PlaybackControl, key: str) -> None:
    if key == " ":
        print("paused" if ctl.toggle() else "playing", flush=True)
    elif key in ("s", "\x1b[C"):
        ctl.play_next()
    elif key in ("\x1b[A", "\x1b[B"):
        ctl.set_rate(ctl.get_rate() * (1.1 if key == "\x1b[A" else 1 / 1.1))
        print(f"rate {ctl.get_rate():.3g}", flush=True)
    elif key == "q":
        ctl.stop()
