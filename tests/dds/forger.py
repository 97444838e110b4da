"""A hostile process for tests/dds/test_forger.py (a test tool, not part of the stack): joins a run's
ROS_DOMAIN_ID on this host and, until it is stopped, publishes on the run's actuation topics

  - forged messages: fresh ones, stamped at the run's current step (taken from /clock), asking for
    a valve fully open, a clamp valve open, a huge setpoint; a readiness announcement; a plant state
    of the cargo 3 m off (what the sensors measure); and on the topics of standard types no MAC can
    be on, /clock and the ground truth as Odometry, the same;
  - replays from another run: the serialized messages of a recorded bag (their MACs are another
    run's), republished as they are;
  - replays from this run: a message of this run taken off the wire and published again.

    python forger.py DOMAIN_ID OTHER_BAG_DIR COUNTS_JSON

It writes what it sent per topic to COUNTS_JSON when it stops (SIGINT/SIGTERM)."""

from __future__ import annotations

import json
import signal
import sys
import threading
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from hmr_msgs.msg import ClampCommand, PlantState, TensionSetpoints, ValveCommand, ValveState
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from hmr.recorder.bag import read_raw
from hmr_runtime import topics as T
from hmr_runtime.node import message_type

ACTUATORS = ("front_1", "front_2", "aft_1", "aft_2")
SIDES = ("pos", "neg")


def main() -> None:
    domain, other_bag, counts_path = int(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *a: stop.set())
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    rclpy.init(domain_id=domain)
    node = rclpy.create_node("forger", start_parameter_services=False)
    sent: dict[str, int] = {}
    pubs: dict[str, object] = {}
    now = {"stamp": None}
    captured: dict[str, bytes] = {}

    def pub(topic: str, cls: type, qos=T.DATA_QOS):
        if topic not in pubs:
            pubs[topic] = node.create_publisher(cls, topic, qos)
        return pubs[topic]

    def send(topic: str, cls: type, msg, qos=T.DATA_QOS) -> None:
        pub(topic, cls, qos).publish(msg)
        sent[topic] = sent.get(topic, 0) + 1

    node.create_subscription(Clock, T.CLOCK.name, lambda m: now.__setitem__("stamp", m.clock), T.DATA_QOS)
    # this run's own messages, taken off the wire to be replayed
    for a in ACTUATORS:
        topic = T.valve_state(a).name
        node.create_subscription(ValveState, topic, lambda d, t=topic: captured.setdefault(t, d), T.DATA_QOS, raw=True)
    for s in SIDES:
        topic = T.clamp_command(s).name
        node.create_subscription(
            ClampCommand, topic, lambda d, t=topic: captured.setdefault(t, d), T.DATA_QOS, raw=True
        )
    # another run's recorded messages
    wanted = {T.valve_state(a).name for a in ACTUATORS} | {T.valve_command(a).name for a in ACTUATORS}
    wanted |= {T.clamp_command(s).name for s in SIDES} | {T.SETPOINTS.name}
    replay = [m for m in read_raw(other_bag, wanted)][:400] if other_bag.is_dir() else []

    def forge() -> None:
        stamp = now["stamp"]
        if stamp is None:
            return
        for a in ACTUATORS:
            c = ValveCommand(valve_id=a, command=1.0)
            c.header.stamp = stamp
            send(T.valve_command(a).name, ValveCommand, c)
            v = ValveState(valve_id=a, command=1.0, opening=1.0, fail_safe=False)
            v.header.stamp = stamp
            v.auth.seq = 1 << 40  # far ahead of any real sequence number
            send(T.valve_state(a).name, ValveState, v)
        for s in SIDES:
            c = ClampCommand(side_id=s, control_valve_diameter_m=0.05, fail_safe=False)
            c.header.stamp = stamp
            send(T.clamp_command(s).name, ClampCommand, c)
        st = PlantState(x_m=3.0, y_m=3.0)
        st.header.stamp = stamp
        send(T.PLANT_STATE.name, PlantState, st)
        odo = Odometry()
        odo.header.stamp = stamp
        odo.pose.pose.position.x = odo.pose.pose.position.y = 3.0
        send(T.RELATIVE_MOTION.name, Odometry, odo)
        send(T.CLOCK.name, Clock, Clock(clock=stamp))
        sp = TensionSetpoints(axis="surge", actuator_ids=list(ACTUATORS), tension_n=[5e6] * 4)
        sp.header.stamp = stamp
        send(T.SETPOINTS.name, TensionSetpoints, sp)
        send(
            T.READY.name,
            DiagnosticStatus,
            DiagnosticStatus(name="plant", message="ready", hardware_id="1", values=[KeyValue(key="seq", value="9")]),
            T.LATCHED_QOS,
        )
        for topic, data in list(captured.items()):
            send(topic, message_type(T.contract_for(topic).topic.type), data)
        for m in replay[:8]:
            send(m.topic, message_type(m.type), m.data)
        replay[:8] = []

    ex = SingleThreadedExecutor()
    ex.add_node(node)
    node.create_timer(0.05, forge)
    try:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
    finally:
        counts_path.write_text(json.dumps(sent, indent=1))
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
