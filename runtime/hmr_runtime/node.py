"""GraphNode: the base of every hmr node - parameters, counted publishers, the start gate.

The start gate: a node announces itself on /hmr/ready only once each of its endpoints has matched
the number of peers the launcher told it to expect (parameters `peer_topics`, `peer_counts`), so the plant
starts stepping only when every publisher/subscriber pair of the graph is connected - never after
a fixed sleep (late joiners would miss the first messages)."""

from __future__ import annotations

import faulthandler
import importlib
import json
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import TimerCancelledError
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription

from . import auth, link_faults, memory, node_faults
from .join import StampJoin
from .lifecycle import ACTIVE, FINALIZED, GRAPH, STATE_LABELS, Lifecycle
from .params import INTS, STRS, ParamSpec, check_given, records, ros_type
from .timing import NodeTiming
from .topics import BEST_EFFORT_QOS, DATA_QOS, DIAGNOSTICS, LATCHED_QOS, READY, in_namespace

# Set by SIGINT/SIGTERM. Nodes stop at their next safe point (between callbacks, between plant
# steps), never in the middle of a publish: what a node counts as sent is what it sent.
STOP = threading.Event()
# A node that has not exited this long after its first SIGINT/SIGTERM (busy in a step, hung in a
# call) exits anyway: no node outlives its launcher, which may be dead already (the recorder gets
# SIGTERM when it dies: hmr.launcher). Longer than the recorder's drain (20 s) and bag finalisation.
STOP_GRACE_S = 45.0
HARD_EXIT = 137
GATE_LOG_S = 10.0  # (wall s: how often a node not yet ready logs the endpoints it waits for)


def install_stop_handlers(grace_s: float = STOP_GRACE_S) -> None:
    def on_signal(signum: int, frame: Any) -> None:
        if not STOP.is_set():
            timer = threading.Timer(grace_s, os._exit, args=(HARD_EXIT,))
            timer.daemon = True
            timer.start()
        STOP.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


# SIGUSR1 writes every thread's Python stack to stderr (a node's log): the launcher asks for it
# before it stops a node that never became ready, so a hang says where it hangs. Registered as
# this module loads (before rclpy.init: a node hung there still answers it, and is not killed).
faulthandler.register(signal.SIGUSR1, all_threads=True)


class LeanExecutor:
    """The loop every hmr node spins: one rcl wait set over the node's subscriptions and timers,
    then take-and-call, nothing else. rclpy's SingleThreadedExecutor builds tasks, callback-group
    checks and a generator per callback; in a lockstep graph that per-call cost, not DDS, bounds
    the step rate (the bench shows it: hops of ~160 us, steps of ~15 ms). What it gives up is
    nothing these nodes use: no clients, guard conditions, waitables (QoS event handlers) or
    coroutines; services only for a managed node's lifecycle (called synchronously). (rclpy's
    experimental EventsExecutor of these wheels was tried: a reactive node on it spun one core at
    100 % and its spin_once never returned.)

    Order within one wake-up: timers, then each subscription in creation order, every queued
    message of it in arrival order (rclpy's executor runs one callback per spin_once instead).
    Lockstep results do not depend on it: every node with several inputs keys them by stamp. The
    recorder may log a message of step k after step k+1's /clock (its log time one dt later;
    header stamps are the truth). Every GraphNode has a timer (the start gate), so the wait set
    is never empty."""

    def __init__(self) -> None:
        self._nodes: list[Node] = []
        self._key: tuple = ()
        self._subs: list[Any] = []
        self._timers: list[Any] = []
        self._srvs: list[Any] = []
        self._ws: Any = None

    def add_node(self, node: Node) -> None:
        if node not in self._nodes:
            self._nodes.append(node)
            self._key = ()

    def _entities(self) -> None:
        key = tuple(
            (id(n), tuple(map(id, n.subscriptions)), tuple(map(id, n.timers)), tuple(map(id, n.services)))
            for n in self._nodes
        )
        if key == self._key:
            return
        self._key = key
        self._subs = [s for n in self._nodes for s in n.subscriptions]
        self._timers = [t for n in self._nodes for t in n.timers]
        self._srvs = [s for n in self._nodes for s in n.services]
        context = self._nodes[0].context.handle
        if context is None:
            raise RuntimeError("LeanExecutor: the node's context is shut down")
        self._ws = _rclpy.WaitSet(len(self._subs), 0, len(self._timers), 0, len(self._srvs), 0, context)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to timeout_sec (None: forever) for work, then do all of it."""
        if not self._nodes:
            time.sleep(timeout_sec or 0.0)
            return
        self._entities()
        ws = self._ws
        ws.clear_entities()
        for s in self._subs:
            ws.add_subscription(s.handle)
        for t in self._timers:
            ws.add_timer(t.handle)
        for v in self._srvs:
            ws.add_service(v.handle)
        ws.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        if self._timers:
            ready_t = ws.get_ready_entities("timer")
            for t in self._timers:
                if t.handle.pointer in ready_t and t.handle.is_timer_ready():
                    try:
                        t.handle.call_timer_with_info()
                    except TimerCancelledError:
                        continue
                    t.callback()
        ready_s = ws.get_ready_entities("subscription")
        for s in self._subs:
            if s.handle.pointer in ready_s:
                with_info = s._callback_type is Subscription.CallbackType.WithMessageInfo
                while (taken := s.handle.take_message(s.msg_type, s.raw)) is not None:
                    if with_info:
                        s.callback(*taken)
                    else:
                        s.callback(taken[0])
        if self._srvs:  # (a managed node's lifecycle services, between its messages: never mid-step)
            ready_v = ws.get_ready_entities("service")
            for v in self._srvs:
                if v.handle.pointer in ready_v:
                    request, header = v.handle.service_take_request(v.srv_type.Request)
                    if header is not None:
                        v.send_response(v.callback(request, v.srv_type.Response()), header)

    def spin(self) -> None:
        while rclpy.ok() and not STOP.is_set():
            self.spin_once(timeout_sec=0.1)


EXECUTORS = ("lean", "rclpy")


def make_executor() -> Any:
    """The executor every hmr node spins: LeanExecutor; HMR_EXECUTOR=rclpy gives rclpy's
    SingleThreadedExecutor instead (the bench measures both in one run). In an in-memory graph
    (hmr_runtime.memory): its bus."""
    bus = memory.current()
    if bus is not None:
        return bus
    kind = os.environ.get("HMR_EXECUTOR", "lean")
    if kind not in EXECUTORS:
        raise ValueError(f"HMR_EXECUTOR={kind!r}: must be one of {', '.join(EXECUTORS)}")
    if kind == "rclpy":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return LeanExecutor()


def message_type(name: str) -> type:
    """'nav_msgs/msg/Odometry' -> the message class."""
    try:
        pkg, kind, cls = name.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ValueError, ImportError, AttributeError) as e:
        raise ValueError(f"unknown message type {name!r}: {e}") from None


def type_name(cls: type) -> str:
    mod = cls.__module__.split(".")
    return f"{mod[0]}/{mod[1]}/{cls.__name__}"


def stamp_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _stat(pid: int | str) -> list[bytes] | None:
    """/proc/<pid>/stat's fields after the command name (state first), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[1].split()
    except (OSError, IndexError):
        return None


def machine_and_pid_namespace() -> str:
    """Who can see our process ids: this boot of this kernel, and our pid namespace (a hostname is
    not enough - containers and cloned machines share one)."""
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        return f"{boot}:{os.stat('/proc/self/ns/pid').st_ino}"
    except OSError:
        return ""


def process_start(pid: int | str = "self") -> str:
    """The process's start time (clock ticks since boot): with its pid, it names one process."""
    fields = _stat(pid)
    return fields[19].decode() if fields is not None and len(fields) > 19 else ""


def process_gone(pid: int, start: str = "") -> bool:
    """Has process pid (started at `start`, if given) ended - gone, a zombie not yet reaped, or its
    pid now another process's? A stopped (paused) process has not."""
    fields = _stat(pid)
    if fields is None or fields[0] in (b"Z", b"X"):
        return True
    return bool(start) and len(fields) > 19 and fields[19].decode() != start


class PeerProcesses:
    """The nodes that have announced themselves on /hmr/ready, and the process of each that runs
    where we can see it (the announcement's pid, start time, and boot and pid namespace): there the
    end of a peer's process is a fact at once, where DDS would only drop its participant after the
    lease."""

    def __init__(self) -> None:
        self.ready: set[str] = set()
        self.pids: dict[str, tuple[int, str]] = {}
        self._here = machine_and_pid_namespace()

    def on_ready(self, msg: DiagnosticStatus) -> None:
        self.ready.add(msg.name)
        kv = {k.key: k.value for k in msg.values}
        if self._here and kv.get("machine") == self._here and msg.hardware_id.isdigit():
            pid = int(msg.hardware_id)
            if pid != os.getpid():
                self.pids[msg.name] = (pid, kv.get("start", ""))

    def gone(self, name: str) -> bool:
        """Has the process of node `name` (announced where we can see it) ended?"""
        p = self.pids.get(name)
        return p is not None and process_gone(*p)


AUTH_PARAM = "auth_key_file"  # every node's: the run's secret (hmr_runtime.auth), or "" (none)
# every node's, real-time mode: publish deadline statistics on /diagnostics this often (wall), 0: not
# at all; and the step period they are judged against (hmr_runtime.timing)
DIAGNOSTICS_PARAM = "diagnostics_period_s"
# every node's: the topics its data subscriptions take best effort (comma-joined; the scenario's
# qos.best_effort_topics), so a hardware driver's best-effort writer matches them too
BEST_EFFORT_PARAM = "best_effort_topics"
NODE_FAULTS_PARAM = "node_faults_json"  # every node's: its injected process faults (hmr_runtime.node_faults)
LINK_FAULTS_PARAM = "link_faults_json"  # every node's: the injected faults of topics it takes (hmr_runtime.link_faults)
DEADLINE_PARAM = "diagnostics_deadline_s"

# The start gate's table: topic -> matched peers to wait for (every node has at least one endpoint).
PEER_PARAMS: ParamSpec = {"peer_topics": STRS, "peer_counts": INTS}


def peer_params(peers: dict[str, int]) -> dict[str, Any]:
    """The start gate's parameters of a node expecting `peers` (topic -> matched peers)."""
    return {"peer_topics": list(peers), "peer_counts": [int(n) for n in peers.values()]}


class GraphNode(Node):
    """Declares `params` (name -> type, hmr_runtime.params) as ROS parameters, each required from
    the launcher's params file with that type; counts what it publishes per topic, and runs the
    start gate on a wall-clock timer.

    Made inside an in-memory bus (hmr_runtime.memory.MemoryBus.make), the node is no rclpy node:
    no context, no DDS; the rclpy calls below go to the bus instead (a call to any other rclpy
    Node method fails loudly: the node would need DDS)."""

    def __init__(self, name: str, params: ParamSpec, *, managed: bool = False) -> None:
        self._bus = memory.current()
        if self._bus is None:
            # No parameter services: parameters come from the launcher's file and never change at run
            # time, and six services per node make every executor wait set (and so every callback) slower.
            super().__init__(name, start_parameter_services=False)
        else:
            self._bus_name, self._parameter_overrides = self._bus.attach(self, name)
            self._bus_values: dict[str, Any] = {}
        self.p: dict[str, Any] = {}
        self.declare_params({**PEER_PARAMS, **params})
        self._expected: dict[str, int] = dict(records(self.get_name(), self.p, *PEER_PARAMS))
        for key in PEER_PARAMS:
            del self.p[key]
        # The run's secret (hmr_runtime.auth): every hmr_msgs message this node publishes is signed,
        # every one it takes is checked first. Without a key file (an in-process run, a unit test
        # that gives none) nothing is signed or checked.
        self.declare_parameter(AUTH_PARAM, "")
        key_file = self.get_parameter(AUTH_PARAM).value
        self._key: bytes | None = auth.load_key(key_file) if key_file else None
        if self._key is None and self._bus is None:
            self.get_logger().warning("no auth_key_file: messages are neither signed nor checked")
        # injected faults of this node's process (hmr_runtime.node_faults: crash, hang), DDS only
        self.declare_parameter(NODE_FAULTS_PARAM, "")
        self._node_faults = node_faults.parse(str(self.get_parameter(NODE_FAULTS_PARAM).value))
        if self._node_faults and self._bus is not None:
            raise ValueError(f"{self.get_name()}: node faults (crash, hang) need a process of its own (the DDS graph)")
        # injected faults of the topics it takes (hmr_runtime.link_faults: delay, loss, blackout): one
        # Link per faulted topic, made as the node subscribes; an input older than the max age is stale
        self.declare_parameter(LINK_FAULTS_PARAM, "")
        self._link_max_age_ns, self._link_seed, self._link_faults = link_faults.parse(
            str(self.get_parameter(LINK_FAULTS_PARAM).value)
        )
        self.links: dict[str, link_faults.Link] = {}
        self._stale: set[str] = set()
        self._stale_episodes: dict[str, int] = {}  # topic -> times it went stale
        self.declare_parameter(BEST_EFFORT_PARAM, "")
        self.best_effort = {t for t in str(self.get_parameter(BEST_EFFORT_PARAM).value).split(",") if t}
        self.declare_parameter(DIAGNOSTICS_PARAM, 0.0)
        self.declare_parameter(DEADLINE_PARAM, 0.0)
        diag_period = float(self.get_parameter(DIAGNOSTICS_PARAM).value)
        # (hmr_runtime.timing: its own processing time and period, and what the owner's stepper adds)
        self.timing: NodeTiming | None = None
        self._diag_stamp = Time()  # the latest input's stamp (sim time), for /diagnostics
        self.diagnostic_sources: list[Callable[[], list[DiagnosticStatus]]] = []
        self._signers: dict[str, auth.Signer] = {}
        self._pubs: dict[str, Any] = {}
        self._subs: dict[str, Any] = {}
        self.published: dict[str, int] = {}
        self.rejected: dict[str, int] = {}  # topic -> inputs refused (forged, replayed, out of range, ...)
        self._joins: list[StampJoin] = []  # (their steps dropped incomplete go to the stats)
        self.ready = False
        self._ready_pub = self.create_publisher(DiagnosticStatus, self.ros_name(READY.name), LATCHED_QOS)
        self.published[READY.name] = 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._gate_t0 = time.monotonic()
        self._gate_next_log = GATE_LOG_S
        # A managed node (hmr_runtime.lifecycle) starts unconfigured and is ready only once active.
        self.lifecycle: Lifecycle | None = Lifecycle(self._on_transition) if managed else None
        if self.lifecycle is not None and self._bus is None:
            self._serve_lifecycle()
        self._gate_timer = self.create_timer(0.05, self._check_gate, clock=self._wall)
        if diag_period > 0:
            self.timing = NodeTiming(float(self.get_parameter(DEADLINE_PARAM).value))
            self.publisher(DIAGNOSTICS.name, DiagnosticArray)
            self.create_timer(diag_period, self.publish_diagnostics, clock=self._wall)

    def declare_params(self, params: ParamSpec) -> None:
        """Declare more required parameters (a node whose parameters depend on one of them, e.g. the
        plant's on its plant_type); their values join self.p."""
        # A silently used default is how a node ends up on another time step than its peers.
        check_given(self.get_name(), params, self._parameter_overrides)
        for key, ptype in params.items():
            self.declare_parameter(key, ros_type(ptype))
            self.p[key] = self.get_parameter(key).value

    @property
    def over_dds(self) -> bool:
        """Is this node on DDS (a process of the graph), not on an in-process run's memory bus?"""
        return self._bus is None

    @property
    def run_key(self) -> bytes | None:
        """The run's secret (hmr_runtime.auth), or None (a run without one)."""
        return self._key

    # --- the rclpy Node calls, in an in-memory bus ------------------------------------------
    def get_name(self) -> str:
        return super().get_name() if self._bus is None else self._bus_name

    def get_logger(self) -> Any:
        return super().get_logger() if self._bus is None else self._bus.logger(self._bus_name)

    def declare_parameter(self, name: str, *args: Any, **kw: Any) -> Any:
        if self._bus is None:
            return super().declare_parameter(name, *args, **kw)
        given = self._parameter_overrides.get(name)
        value = given.value if given is not None else args[0]  # (not given: its default)
        self._bus_values[name] = list(value) if isinstance(value, list) else value  # (a copy, as from a file)
        return self.get_parameter(name)

    def get_parameter(self, name: str) -> Any:
        if self._bus is None:
            return super().get_parameter(name)
        return Parameter(name, value=self._bus_values[name])

    # (positional: msg_type, topic, [callback,] qos, as the rclpy calls; *args keeps mypy's override check)
    def create_publisher(self, *args: Any, **kw: Any) -> Any:
        if self._bus is None:
            return super().create_publisher(*args, **kw)
        msg_type, topic = args[:2]
        return self._bus.publisher(self, msg_type, topic)

    def create_subscription(self, *args: Any, **kw: Any) -> Any:
        if self._bus is None:
            return super().create_subscription(*args, **kw)
        msg_type, topic, callback = args[:3]
        return self._bus.subscription(self, msg_type, topic, callback, raw=kw.get("raw", False))

    def create_timer(self, *args: Any, **kw: Any) -> Any:
        if self._bus is None:
            return super().create_timer(*args, **kw)
        return self._bus.timer(args[1])

    def destroy_node(self) -> None:
        if self._bus is None:
            super().destroy_node()

    def ros_name(self, topic: str) -> str:
        """The name to give rclpy for a graph topic: its relative form, so that the node's namespace
        (-r __ns:=/rig1) moves it (topics.in_namespace); in a bus, the topic as it is. (rclpy's own
        endpoints, /parameter_events and /rosout, keep their absolute names.)"""
        return topic if self._bus is not None else in_namespace(topic)

    # --- endpoints -------------------------------------------------------------------------
    def publisher(self, topic: str, msg_type: type, qos: QoSProfile = DATA_QOS) -> None:
        self._pubs[topic] = self.create_publisher(msg_type, self.ros_name(topic), qos)
        self.published.setdefault(topic, 0)
        if self._key is not None and auth.authenticated(type_name(msg_type)):
            self._signers[topic] = auth.Signer(self._key, topic, type_name(msg_type))

    def publish(self, topic: str, msg: Any) -> None:
        if self._node_faults and topic != DIAGNOSTICS.name:
            self._node_fault_due(msg)
        signer = self._signers.get(topic)
        self._pubs[topic].publish(msg if signer is None else signer.sign(msg))
        self.published[topic] += 1
        if self.timing is not None and topic != DIAGNOSTICS.name:
            self.timing.output(topic, time.monotonic())

    def sim_diagnostics(self) -> Callable[[Any, list[DiagnosticStatus], bool], None]:
        """A supervisor's statuses on /diagnostics in lockstep too, as a ROS diagnostics user
        (rqt_robot_monitor, a diagnostic aggregator) reads them: call in __init__; the function it
        returns publishes (stamp, statuses, changed) on a change of state and at the first status
        of each second of sim time (so a lockstep run repeats exactly). In real time it does
        nothing: there the statuses join the node's deadline statistics by its wall-clock timer
        (diagnostic_sources)."""
        if self.timing is not None:
            return lambda stamp, statuses, changed: None
        if DIAGNOSTICS.name not in self._pubs:
            self.publisher(DIAGNOSTICS.name, DiagnosticArray)
        last = [-1]  # the second of sim time of the last one published

        def publish(stamp: Any, statuses: list[DiagnosticStatus], changed: bool) -> None:
            second = stamp_ns(stamp) // 1_000_000_000
            if changed or second != last[0]:
                last[0] = second
                arr = DiagnosticArray()
                arr.header.stamp = stamp
                arr.status = list(statuses)
                self.publish(DIAGNOSTICS.name, arr)

        return publish

    def publish_diagnostics(self) -> None:
        """Real time: this node's deadline statistics since the last, and its sources' (the stepper's)."""
        if self.timing is None or not self.ready:
            return
        arr = DiagnosticArray()
        arr.header.stamp = self._diag_stamp
        arr.status = [self.timing.status(self.get_name())]
        for source in self.diagnostic_sources:
            arr.status.extend(source())
        self.publish(DIAGNOSTICS.name, arr)

    def subscription(
        self, topic: str, msg_type: type, callback: Callable[[Any], None], qos: QoSProfile = DATA_QOS
    ) -> None:
        """Subscribe; a topic of an authenticated type is taken serialized and checked before it is
        deserialized for the callback (a refused message counts in self.rejected, reject_input)."""
        if topic in self.best_effort and qos is DATA_QOS:
            qos = BEST_EFFORT_QOS
        checked = self._key is not None and auth.authenticated(type_name(msg_type))
        faults = [f for f in self._link_faults if f.topic == topic]
        if faults:
            callback = self._linked(topic, faults, callback)
        timing = self.timing
        if timing is not None:
            callback = self._noting(callback, start=not checked)
        if not checked:
            self._subs[topic] = self.create_subscription(msg_type, self.ros_name(topic), callback, qos)
            return
        check = auth.Verifier(self._key, topic).check  # type: ignore[arg-type]

        def on_raw(data: bytes) -> None:
            if timing is not None:
                timing.callback_t0 = time.monotonic()  # (the check is part of the processing)
            try:
                why = check(data)
                if why is None:
                    callback(deserialize_message(data, msg_type))
                else:
                    self.reject_input(topic, why)
            finally:
                if timing is not None:
                    timing.callback_t0 = None

        self._subs[topic] = self.create_subscription(msg_type, self.ros_name(topic), on_raw, qos, raw=True)

    def _noting(self, callback: Callable[[Any], None], start: bool) -> Callable[[Any], None]:
        """Real time: note the input's stamp (the /diagnostics header) and, with start, when the
        callback starts and ends (its outputs' processing time; an output outside a callback - the
        clock owner's state - counts in the period only)."""
        timing = self.timing
        assert timing is not None

        def noted(msg: Any) -> None:
            stamp = getattr(getattr(msg, "header", None), "stamp", None)
            if stamp is not None:
                self._diag_stamp = stamp
            if not start:
                callback(msg)
                return
            timing.callback_t0 = time.monotonic()
            try:
                callback(msg)
            finally:
                timing.callback_t0 = None

        return noted

    def _linked(
        self, topic: str, faults: list[link_faults.LinkFault], callback: Callable[[Any], None]
    ) -> Callable[[Any], None]:
        """The callback behind the topic's injected link faults: it gets what the link delivers,
        stamped now, and the node notes the age of what it got (stale past the max age)."""

        def restamp(msg: Any, ns: int) -> Any:
            msg.header.stamp = to_stamp(ns)
            return msg

        link = self.links[topic] = link_faults.Link(faults, self._link_seed, restamp)

        def linked(msg: Any) -> None:
            t_ns = stamp_ns(msg.header.stamp)
            out = link.take(t_ns, msg)
            if link.age_ns > self._link_max_age_ns and topic not in self._stale:
                self._stale.add(topic)
                n = self._stale_episodes[topic] = self._stale_episodes.get(topic, 0) + 1
                if n == 1:  # (the first time: a lossy link flips often; every time is in the stats)
                    self.get_logger().warning(
                        f"input {topic} stale at {t_ns / 1e9:.3f} s: its message {link.age_ns / 1e9:.3f} s old, "
                        f"above {self._link_max_age_ns / 1e9:.3f} s (an injected {link.kind}): taken as stale"
                    )
            elif link.age_ns <= self._link_max_age_ns and topic in self._stale:
                self._stale.discard(topic)
                if self._stale_episodes[topic] == 1:
                    self.get_logger().info(f"input {topic} fresh again at {t_ns / 1e9:.3f} s")
                if not self._stale and self.lifecycle is not None and self.lifecycle.active:
                    self.on_lifecycle("activate", ACTIVE)  # (a restart, as on activation: a fresh controller)
            callback(out)

        return linked

    def input_age_s(self, topic: str) -> float:
        """How old the message last taken on topic was when taken (sim time; 0 but under an
        injected link fault: in lockstep a message is taken at the step it is stamped)."""
        link = self.links.get(topic)
        return 0.0 if link is None else link.age_ns / 1e9

    def stale(self, topic: str) -> bool:
        """Is the last message taken on topic older than the max age (an injected link fault)?"""
        return topic in self._stale

    def repeated(self, topic: str) -> bool:
        """Is the last message taken on topic one it had taken already (held by a link fault)?"""
        link = self.links.get(topic)
        return link is not None and link.repeated

    def _node_fault_due(self, msg: Any) -> None:
        """Before an output stamped at or after an injected node fault's start (so every output of the
        steps before it is out): this process dies (node_crash) or takes and answers nothing more
        until it is stopped (node_hang)."""
        stamp = msg.header.stamp if hasattr(msg, "header") else getattr(msg, "clock", None)
        f = node_faults.due(self._node_faults, stamp_ns(stamp)) if stamp is not None else None
        if f is None:
            return
        t_s = stamp_ns(stamp) / 1e9
        if f.kind == "node_crash":
            self.get_logger().error(f"injected node_crash at {t_s:.3f} s: this process dies now (SIGKILL)")
            os.kill(os.getpid(), signal.SIGKILL)
        self.get_logger().error(f"injected node_hang at {t_s:.3f} s: this node takes and answers nothing more")
        while not STOP.is_set():
            time.sleep(0.05)
        raise ExternalShutdownException()  # (stopped while hung: nothing more is published)

    def reject_input(self, topic: str, why: str) -> None:
        """Count a refused input on topic; its first refusal is logged (the plant also reports it)."""
        n = self.rejected.get(topic, 0) + 1
        self.rejected[topic] = n
        if n == 1:
            self.get_logger().warning(f"rejected a message on {topic}: {why} (every rejection is counted)")

    # --- start gate ------------------------------------------------------------------------
    def unmatched(self) -> dict[str, tuple[int, int]]:
        """topic -> (matched, expected) for every endpoint still short of its peers."""
        short = {}
        for topic, want in self._expected.items():
            if topic in self._pubs:
                have = self._pubs[topic].get_subscription_count()
            elif topic in self._subs:
                have = self._subs[topic].get_publisher_count()
            else:
                have = 0
            if have < want:
                short[topic] = (have, want)
        return short

    def _check_gate(self) -> None:
        if self.ready:
            return
        short = self.unmatched()
        unarmed = self.lifecycle is not None and not self.lifecycle.active
        if short or unarmed:
            # A node still short of its peers, or not yet activated, says so every GATE_LOG_S of
            # wall time: a start-up that times out in the stepper then names what never came.
            waited = time.monotonic() - self._gate_t0
            if waited >= self._gate_next_log:
                self._gate_next_log += GATE_LOG_S
                text = ", ".join(f"{t} {a}/{b}" for t, (a, b) in sorted(short.items()))
                why = f"endpoints short of peers: {text}" if short else ""
                if unarmed:
                    assert self.lifecycle is not None
                    why += ("; " if why else "") + f"lifecycle state {self.lifecycle.label} (not activated)"
                self.get_logger().warning(f"not ready after {waited:.0f} s: {why}")
            return
        self.ready = True
        self._gate_timer.cancel()
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK,
            name=self.get_name(),
            message="ready",
            hardware_id=str(os.getpid()),  # (the stepper watches a fail-safe node's process on its host)
            values=[
                KeyValue(key="endpoints", value=str(len(self._expected))),
                KeyValue(key="host", value=socket.gethostname()),
                KeyValue(key="machine", value=machine_and_pid_namespace()),
                KeyValue(key="start", value=process_start()),
            ],
        )
        if self._key is not None:
            auth.sign_status(self._key, READY.name, status, seq=1)  # (one announcement per node)
        self._ready_pub.publish(status)
        self.published[READY.name] += 1
        self.on_ready()

    def on_ready(self) -> None:
        """Hook: called once, when every endpoint has its peers (and a managed node is active)."""

    # --- lifecycle (a managed node: hmr_runtime.lifecycle) ------------------------------------
    @property
    def active(self) -> bool:
        """May this node act on what it is given? Not while it is not active (a managed node), nor
        while an input of it is stale (hmr_runtime.link_faults): it gives its safe output then."""
        return (self.lifecycle is None or self.lifecycle.active) and not self._stale

    def on_lifecycle(self, label: str, goal: int) -> str | None:
        """Hook: this node's part of a transition (label) to state goal; None, or why it refuses."""
        return None

    def _on_transition(self, label: str, start: int, goal: int) -> str | None:
        why = self.on_lifecycle(label, goal)
        if why is None:
            self.get_logger().info(f"lifecycle: {label}: {STATE_LABELS[start]} -> {STATE_LABELS[goal]}")
        return why

    def change_lifecycle(self, tid: int, label: str = "") -> tuple[bool, str]:
        """Take a lifecycle transition (by id, or by label with id 0); published on ~/transition_event."""
        if self.lifecycle is None:
            return False, f"{self.get_name()} is not a managed node"
        seen = len(self.lifecycle.history)
        ok, why = self.lifecycle.trigger(tid, label)
        if not ok:
            self.get_logger().warning(f"lifecycle: {why}")
        if self._bus is None:  # every transition taken, through its transition state, as rcl publishes them
            from lifecycle_msgs.msg import State, Transition, TransitionEvent

            for taken, name, start, goal in self.lifecycle.history[seen:]:
                self._transition_pub.publish(
                    TransitionEvent(
                        timestamp=time.time_ns(),
                        transition=Transition(id=taken, label=name),
                        start_state=State(id=start, label=STATE_LABELS[start]),
                        goal_state=State(id=goal, label=STATE_LABELS[goal]),
                    )
                )
            if self.lifecycle.state == FINALIZED:  # (shut down: the process ends, as a lost node)
                STOP.set()
        return ok, why

    def _serve_lifecycle(self) -> None:
        """The standard managed-node interface (the services `ros2 lifecycle get/set/list` call)."""
        from lifecycle_msgs.msg import State, Transition, TransitionDescription, TransitionEvent
        from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState

        lc = self.lifecycle
        assert lc is not None

        def state(i: int) -> State:
            return State(id=i, label=STATE_LABELS[i])

        def change_state(req: Any, resp: Any) -> Any:
            resp.success = self.change_lifecycle(int(req.transition.id), str(req.transition.label))[0]
            return resp

        def get_state(req: Any, resp: Any) -> Any:
            resp.current_state = state(lc.state)
            return resp

        def get_available_states(req: Any, resp: Any) -> Any:
            resp.available_states = [state(i) for i in STATE_LABELS]
            return resp

        def descriptions(tids: list[int]) -> list[Any]:
            return [
                TransitionDescription(
                    transition=Transition(id=t, label=GRAPH[t][0]),
                    start_state=state(GRAPH[t][1]),
                    goal_state=state(GRAPH[t][2]),
                )
                for t in tids
            ]

        def get_available_transitions(req: Any, resp: Any) -> Any:
            resp.available_transitions = descriptions(lc.available())
            return resp

        def get_transition_graph(req: Any, resp: Any) -> Any:
            resp.available_transitions = descriptions(list(GRAPH))
            return resp

        self.create_service(ChangeState, "~/change_state", change_state)
        self.create_service(GetState, "~/get_state", get_state)
        self.create_service(GetAvailableStates, "~/get_available_states", get_available_states)
        self.create_service(GetAvailableTransitions, "~/get_available_transitions", get_available_transitions)
        self.create_service(GetAvailableTransitions, "~/get_transition_graph", get_transition_graph)
        # (latched, as the contract's announcements: the recorder, which subscribes to what it
        # discovers, gets the arming too)
        self._transition_pub = self.create_publisher(TransitionEvent, "~/transition_event", LATCHED_QOS)

    def stamp_join(self, inputs: list[str]) -> StampJoin:
        """The fire rule of a node with several inputs per step (hmr_runtime.join), counted in the stats."""
        join = StampJoin(inputs)
        self._joins.append(join)
        return join

    def watch_peer_processes(self) -> PeerProcesses:
        """Subscribe to /hmr/ready: who has announced itself (authenticated), and on this host, its process."""
        peers = PeerProcesses()
        cb = peers.on_ready
        if self._key is not None:
            cb = auth.verified(
                auth.StatusVerifier(self._key, READY.name).check, lambda why: self.reject_input(READY.name, why), cb
            )
        self.create_subscription(DiagnosticStatus, self.ros_name(READY.name), cb, LATCHED_QOS)
        return peers

    def on_publisher_lost(self, topic: str, node_name: str, on_lost: Callable[[], None]) -> None:
        """Call on_lost() once, when `topic` (subscribed already) has no publisher left or, on this
        host, node `node_name`'s process has ended - checked every 0.2 s of wall time once ready."""
        peers = self.watch_peer_processes()
        lost = [False]

        def check() -> None:
            if not self.ready or lost[0]:
                return
            if self._subs[topic].get_publisher_count() == 0 or peers.gone(node_name):
                lost[0] = True
                on_lost()

        self.create_timer(0.2, check, clock=self._wall)

    # --- end of run ------------------------------------------------------------------------
    def write_stats(self) -> None:
        run_dir = os.environ.get("HMR_RUN_DIR")
        if not run_dir:
            return
        d = Path(run_dir) / "stats"
        d.mkdir(parents=True, exist_ok=True)
        stats: dict[str, Any] = {"node": self.get_name(), "published": self.published, "rejected": self.rejected}
        if self._joins:  # steps that never got all their inputs (an input lost: real time)
            stats["incomplete_steps"] = sum(j.dropped for j in self._joins)
        if self.timing is not None:  # (real time: its processing time and output period)
            stats["timing"] = self.timing.stats()
        if self.links:  # (injected link faults: what each faulted input lost and got late)
            stats["links"] = {
                t: {"lost": k.lost, "delayed": k.delayed, "stale_episodes": self._stale_episodes.get(t, 0)}
                for t, k in self.links.items()
            }
        (d / f"{self.get_name()}.json").write_text(json.dumps({**stats, **self.extra_stats()}, indent=1))

    def extra_stats(self) -> dict[str, Any]:
        """Hook: more end-of-run counts of this node, for its stats file."""
        return {}

    def flush(self, timeout_s: float = 2.0) -> None:
        """Before the node goes: wait (bounded) until every reader has acknowledged what this node
        published, so a message sent just before a stop is not lost with the writer."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        for pub in [*self._pubs.values(), self._ready_pub]:
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                return

    def run(self) -> int:
        """Default: purely reactive, spin until shut down."""
        ex = make_executor()
        ex.add_node(self)
        while not STOP.is_set():
            ex.spin_once(timeout_sec=0.1)
        return 0


def main_for(node_cls: Callable[[], GraphNode], args: list[str] | None = None) -> None:
    """A node process's main(): init, run until SIGINT/SIGTERM, always write stats, destroy, shut down."""
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    install_stop_handlers()
    node = None
    code = 0
    profiler = None
    if os.environ.get("HMR_PROFILE") and os.environ.get("HMR_RUN_DIR"):
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    try:
        node = node_cls()
        code = node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if profiler is not None:
            profiler.disable()
            d = Path(os.environ["HMR_RUN_DIR"]) / "profile"
            d.mkdir(exist_ok=True)
            profiler.dump_stats(str(d / f"{node.get_name() if node else node_cls.__name__}.prof"))
        if node is not None:
            node.flush()
            node.write_stats()
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
