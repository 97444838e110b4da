"""Recorder node: every topic of the graph, serialized as received, into a rosbag2-style MCAP bag.

Log time is sim time: the latest step of the plant's authenticated state (/sim/state) this recorder
has seen (a /clock message is logged at its own value; /clock carries no MAC, so a forged one moves
nothing but its own entry). It subscribes to the graph's topics up front and to any other topic that
appears (with --namespace, in its namespace only, recorded under the graph's names: /rig1/sim/state
as /sim/state). In lockstep it answers each /sim/state on /recorder/progress, so the plant never runs ahead
of the recording - which is why nothing is lost. On SIGINT/SIGTERM it drains what is still in
flight, then finalises the bag (summary, indexes, metadata.yaml).

It records what the run's nodes take: a message of an authenticated type (hmr_runtime.auth) that
fails its check - a forgery, a replay - is not written to its topic but counted (self.rejected, in
the run's summary), so a forger leaves the bag as it would have been.

Killed, it loses at most the open chunk: chunks are closed and flushed at `chunk_max_bytes`, at
`chunk_span_s` of sim time and `chunk_wall_s` after the last flush (BagWriter); `hmr bag recover`
makes the rest a complete bag. A write error (a full disk) stops the recording: the error, naming
the bag and the errno, is logged, the node stops answering and exits WRITE_FAILED, which ends the
run with exit 1 and that log line as the reason (the launcher's node-died path)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from hmr_msgs.msg import PlantState
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from hmr_runtime import auth
from hmr_runtime import topics as T
from hmr_runtime.node import STOP, GraphNode, install_stop_handlers, make_executor, message_type, stamp_ns
from hmr_runtime.params import FLOAT, INT, INTS, STR, STRS, ParamSpec, records

from .bag import BagWriteError, BagWriter, qos_dict
from .msgdefs import full_definition

PROGRESS_TOPIC = T.RECORDER_PROGRESS.name
WRITE_FAILED = 3  # exit code: the bag could not be written (the log says why)
PARAMS: ParamSpec = {
    "bag_dir": STR,
    # every topic to record: name, type, and how many publishers the graph will have on it
    "topics": STRS,
    "topic_types": STRS,
    "topic_publishers": INTS,
    "compression": STR,
    # the bounds of a chunk (what a killed recorder can lose): uncompressed bytes, sim time, wall time
    "chunk_max_bytes": INT,
    "chunk_span_s": FLOAT,
    "chunk_wall_s": FLOAT,
    "drain_quiet_s": FLOAT,
    "drain_max_s": FLOAT,
    # the live view (hmr.live): serve every recorded topic to Foxglove on 127.0.0.1:port; 0: off
    "foxglove_port": INT,
}


def _sub_qos(durability: DurabilityPolicy, best_effort: bool = False) -> QoSProfile:
    """Reliable, all kept; best effort for a topic of qos.best_effort_topics (so a hardware driver's
    best-effort writer is recorded too: a reliable reader would not match it)."""
    return QoSProfile(
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_ALL,
        depth=1,
        durability=durability,
    )


class RecorderNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("recorder", PARAMS)
        if not self.p["bag_dir"]:
            raise ValueError("parameter bag_dir is empty: where should the bag go?")
        self.bag = BagWriter(
            Path(self.p["bag_dir"]),
            compression=self.p["compression"],
            chunk_size=self.p["chunk_max_bytes"],
            chunk_span_s=self.p["chunk_span_s"],
            chunk_wall_s=self.p["chunk_wall_s"],
        )
        self.write_error: BagWriteError | None = None
        # topic -> [type, number of publishers the graph will have]
        self.expected_topics: dict[str, list[Any]] = {
            t: [ty, n] for t, ty, n in records(self.get_name(), self.p, "topics", "topic_types", "topic_publishers")
        }
        self.live = None
        if self.p["foxglove_port"] > 0:
            from ..live import LiveView

            # (bound before the start gate: connect early; every expected topic a channel from the start)
            channels = [(t, ty, full_definition(ty)) for t, (ty, _) in self.expected_topics.items()]
            self.live = LiveView(self.p["foxglove_port"], topics=channels)
            self.get_logger().info(f"live view: Foxglove WebSocket on ws://127.0.0.1:{self.live.port}")
        self.sim_ns = 0
        self.last_rx = time.monotonic()
        self.received: dict[str, int] = {}
        # topic -> the check of an authenticated topic's serialized messages (None: not authenticated)
        self._checks: dict[str, Any] = {}
        self._types: dict[str, str] = {PROGRESS_TOPIC: T.RECORDER_PROGRESS.type}
        self.publisher(PROGRESS_TOPIC, Clock)
        self.bag.add_topic(PROGRESS_TOPIC, T.RECORDER_PROGRESS.type, [qos_dict(self._pubs[PROGRESS_TOPIC].qos_profile)])
        # The start gate counts, for each topic, the publishers that must have matched our reader.
        self._expected.update({t: int(n) for t, (_, n) in self.expected_topics.items()})
        for topic, (tname, _) in self.expected_topics.items():
            self._record(topic, tname)
        self.create_timer(0.2, self._discover, clock=self._wall)
        self.create_timer(0.1, self._tick, clock=self._wall)

    # --- subscriptions ---------------------------------------------------------------------
    def _record(self, topic: str, tname: str) -> None:
        if topic in self._subs or topic == PROGRESS_TOPIC:
            return
        infos = self.get_publishers_info_by_topic(self.ros_name(topic))
        try:
            contract_latched = T.contract_for(topic).latched  # (whether or not its publisher is up yet)
        except KeyError:
            contract_latched = False
        latched = contract_latched or bool(
            infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        )
        qos = _sub_qos(
            DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE, topic in self.best_effort
        )
        cls = message_type(tname)
        is_tick = topic == T.PLANT_STATE.name
        if self._key is not None and auth.authenticated(tname):
            self._checks[topic] = auth.Verifier(self._key, topic).check
        elif self._key is not None and topic == T.READY.name:
            status_check = auth.StatusVerifier(self._key, topic).check
            self._checks[topic] = lambda data: status_check(deserialize_message(data, cls))
        self._subs[topic] = self.create_subscription(
            cls, self.ros_name(topic), lambda data, t=topic, c=is_tick: self._on_raw(t, data, c), qos, raw=True
        )
        self._types[topic] = tname

    def _ensure_topic(self, topic: str) -> None:
        if not self.bag.has_topic(topic):
            offered = [qos_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(self.ros_name(topic))]
            self.bag.add_topic(topic, self._types[topic], offered)
        if self.live is not None and not self.live.has_topic(topic) and topic != PROGRESS_TOPIC:
            self.live.add_topic(topic, self._types[topic], full_definition(self._types[topic]))

    def _discover(self) -> None:
        for fq, types in self.get_topic_names_and_types():
            topic = T.graph_name(fq, self.get_namespace())  # (with --namespace: this rig's topics only)
            if topic is not None and topic not in self._subs and topic != PROGRESS_TOPIC and types:
                # (a topic seen from a subscriber's side alone - a supervisor's watch of a node's
                # ~/transition_event - waits for its publisher: its durability is the publisher's,
                # and a latched history taken volatile would be lost)
                if not self.count_publishers(fq):
                    continue
                try:
                    self._record(topic, types[0])
                except ValueError as e:
                    self.get_logger().warning(f"not recording {topic}: {e}")

    def _tick(self) -> None:
        try:
            self.bag.tick()  # the open chunk is flushed chunk_wall_s after the last, messages or not
        except BagWriteError as e:
            self._write_failed(e)

    def _write_failed(self, e: BagWriteError) -> None:
        """Stop recording: no more answers to the plant (it must not step on unrecorded), then exit."""
        if self.write_error is None:
            self.write_error = e
            self.get_logger().error(f"recording stopped: {e}")
        STOP.set()

    def _on_raw(self, topic: str, data: bytes, is_tick: bool) -> None:
        if self.write_error is not None:
            return
        try:
            self._take(topic, data, is_tick)
        except BagWriteError as e:
            self._write_failed(e)

    def _take(self, topic: str, data: bytes, is_tick: bool) -> None:
        self.last_rx = time.monotonic()
        check = self._checks.get(topic)
        if check is not None and (why := check(data)) is not None:
            self.reject_input(topic, why)
            return
        self._ensure_topic(topic)
        if is_tick:
            # The step's authenticated tick (/sim/state, checked above): the log time from here on.
            stamp = deserialize_message(data, PlantState).header.stamp
            self.sim_ns = max(self.sim_ns, stamp_ns(stamp))
            log_ns = self.sim_ns
        elif topic == T.CLOCK.name:  # logged at its own value (a forged one too: /clock carries no MAC)
            log_ns = stamp_ns(deserialize_message(data, Clock).clock)
        else:
            log_ns = self.sim_ns
        self.bag.write(topic, data, log_ns)
        if is_tick:
            # Answer the plant's barrier: everything up to this step is in the bag's hands.
            progress = Clock(clock=stamp)
            self.publish(PROGRESS_TOPIC, progress)
            self.bag.write(PROGRESS_TOPIC, serialize_message(progress), self.sim_ns)
        self.received[topic] = self.received.get(topic, 0) + 1
        if self.live is not None:  # (after the answer: the live view is never on the barrier's path)
            self._serve(topic, data, log_ns)

    def _serve(self, topic: str, data: bytes, log_ns: int) -> None:
        """Hand a recorded message to the live view; a failure there ends the view, not the recording."""
        assert self.live is not None
        try:
            self.live.time(self.sim_ns)
            self.live.log(topic, data, log_ns)
        except Exception as e:  # noqa: BLE001 - (foxglove-sdk's errors: whatever they are, the bag goes on)
            self.get_logger().error(f"live view stopped: {e} (the recording goes on)")
            live, self.live = self.live, None
            try:
                live.close()
            except Exception:  # noqa: BLE001
                pass

    # --- lifetime --------------------------------------------------------------------------
    def run(self) -> int:
        ex = make_executor()
        ex.add_node(self)
        while not STOP.is_set():
            ex.spin_once(timeout_sec=0.1)
        if self.write_error is None:
            # Drain: keep taking messages until the graph has been quiet for drain_quiet_s.
            t_end = time.monotonic() + self.p["drain_max_s"]
            while time.monotonic() - self.last_rx < self.p["drain_quiet_s"] and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
                if self.write_error is not None:
                    break
        if self.write_error is None:
            try:
                self.bag.finish()
            except BagWriteError as e:
                self._write_failed(e)
        if self.live is not None:
            self.live.close()
        if self.write_error is not None:
            print(f"BAG {self.p['bag_dir']} NOT COMPLETE: {self.write_error}", file=sys.stderr, flush=True)
            return WRITE_FAILED
        print(f"BAG {self.p['bag_dir']} messages={sum(self.bag.counts().values())}", flush=True)
        return 0

    def write_stats(self) -> None:
        try:
            super().write_stats()
        except OSError as e:  # (a full disk)
            self.get_logger().error(f"no stats written: {e}")
        try:
            self.bag.finish()  # (nothing, if it is finished or stopped)
        except BagWriteError as e:
            self.get_logger().error(f"recording stopped: {e}")


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    install_stop_handlers()
    node = None
    code = 0
    try:
        node = RecorderNode()
        code = node.run()
    finally:
        if node is not None:
            node.write_stats()
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main(sys.argv)
