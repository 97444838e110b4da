"""Player: publishes a bag's topics again, paced by the bag's log time (sim time), with /clock
from the bag - so a recorded run can drive the control nodes, a plot tool or a HIL bench again."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment

from .recorder.bag import check_readable, mcap_path, read_raw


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
) -> int:
    """Publish the bag's messages paced by log time / rate. Publishers for every topic are created
    first; `wait_for` topics must each have matched a subscriber before the first message goes out
    (otherwise, as with any DDS publisher, messages sent before discovery completes are not seen),
    then `delay_s` more passes so the subscriber's side of the match completes too. `foxglove_port`
    > 0: every played message is also served to Foxglove (hmr.live), the bag's time as the server's."""
    if rate <= 0.0:
        raise ValueError(f"--rate {rate}: must be > 0")
    check_readable(bag_dir)  # a clear error before anything starts (the whole bag read once)
    if foxglove_port:
        from .live import check_port

        check_port(foxglove_port)
    lease = None
    if domain_id is None and "ROS_DOMAIN_ID" not in os.environ:
        lease = DomainLease()
        domain_id = lease.domain_id
    env = ros_environment(int(domain_id if domain_id is not None else os.environ["ROS_DOMAIN_ID"]))
    os.environ.update(env)
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from hmr_runtime.node import message_type

    rclpy.init()
    node = rclpy.create_node("player")
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        depth=200,
        durability=DurabilityPolicy.VOLATILE,
    )
    pubs: dict[str, Any] = {}
    channels: dict[str, tuple[str, bytes]] = {}  # topic -> the bag's schema (name, ros2msg text)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *a: stop.update(flag=True))
    want = set(topics) if topics else None
    sent = 0
    from mcap.reader import make_reader

    with open(mcap_path(bag_dir), "rb") as f:
        summ = make_reader(f).get_summary()
    if summ is None:
        raise ValueError(f"{mcap_path(bag_dir)}: no MCAP summary (an unfinished recording?)")
    for ch in summ.channels.values():
        if (want and ch.topic not in want) or (ch.topic == T.CLOCK.name and not publish_clock):
            continue
        schema = summ.schemas[ch.schema_id]
        pubs[ch.topic] = node.create_publisher(message_type(schema.name), ch.topic, qos)
        channels[ch.topic] = (schema.name, schema.data)
    live = None
    if foxglove_port:
        from .live import LiveView

        live = LiveView(foxglove_port, name=f"hmr play {bag_dir.name}")
        for topic, (type_name, data) in channels.items():
            live.add_topic(topic, type_name, data)
    for topic in wait_for or []:
        if topic not in pubs:
            raise ValueError(f"--wait-for {topic}: the bag has no such topic (or it is filtered out)")
        t0 = time.monotonic()
        while pubs[topic].get_subscription_count() < 1:
            if time.monotonic() - t0 > wait_timeout_s:
                raise TimeoutError(f"--wait-for {topic}: no subscriber matched within {wait_timeout_s:g} s")
            time.sleep(0.05)
    time.sleep(delay_s)
    print(
        f"hmr play {bag_dir}: ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, rate {rate:g}"
        + (", looping" if loop else "")
        + (f", live view ws://127.0.0.1:{foxglove_port}" if live else ""),
        flush=True,
    )
    try:
        while not stop["flag"]:
            t_bag0 = None
            wall0 = time.monotonic()
            for m in read_raw(bag_dir):
                if stop["flag"] or (max_messages is not None and sent >= max_messages):
                    break
                if (
                    m.log_time_ns < start_s * 1e9
                    or (want and m.topic not in want)
                    or (m.topic == T.CLOCK.name and not publish_clock)
                ):
                    continue
                t_bag0 = m.log_time_ns if t_bag0 is None else t_bag0
                due = wall0 + (m.log_time_ns - t_bag0) / 1e9 / rate
                if (delay := due - time.monotonic()) > 0:
                    time.sleep(delay)
                pubs[m.topic].publish(m.data)  # serialized bytes: rclpy publishes them as they are
                if live is not None:
                    live.time(m.log_time_ns)
                    live.log(m.topic, m.data, m.log_time_ns)
                sent += 1
            if not loop or (max_messages is not None and sent >= max_messages):
                break
    finally:
        if live is not None:
            live.close()
        node.destroy_node()
        rclpy.try_shutdown()
        if lease:
            lease.release()
    print(f"played {sent} messages on {len(pubs)} topics", flush=True)
    return 0
