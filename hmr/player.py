"""Player: publishes a bag's topics again, paced by the bag's log time (sim time), with /clock
from the bag - so a recorded run can drive the control nodes, a plot tool or a HIL bench again."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

from .recorder.bag import mcap_path, read_raw
from .ros.dds import DomainLease, ros_environment


def play(bag_dir: Path, *, rate: float = 1.0, loop: bool = False, start_s: float = 0.0, topics: list[str] | None = None,
         domain_id: int | None = None, publish_clock: bool = True, max_messages: int | None = None) -> int:
    if rate <= 0.0:
        raise ValueError(f"--rate {rate}: must be > 0")
    mcap_path(bag_dir)  # a clear error before anything starts
    lease = None
    if domain_id is None and "ROS_DOMAIN_ID" not in os.environ:
        lease = DomainLease()
        domain_id = lease.domain_id
    env = ros_environment(int(domain_id if domain_id is not None else os.environ["ROS_DOMAIN_ID"]))
    os.environ.update(env)
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from .ros.node import message_type
    rclpy.init()
    node = rclpy.create_node("player")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=200,
                     durability=DurabilityPolicy.VOLATILE)
    pubs: dict[str, Any] = {}
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *a: stop.update(flag=True))
    want = set(topics) if topics else None
    sent = 0
    print(f"hmr play {bag_dir}: ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, rate {rate:g}" + (", looping" if loop else ""), flush=True)
    try:
        while not stop["flag"]:
            t_bag0 = None
            wall0 = time.monotonic()
            for m in read_raw(bag_dir):
                if stop["flag"] or (max_messages is not None and sent >= max_messages):
                    break
                if m.log_time_ns < start_s * 1e9 or (want and m.topic not in want) or (m.topic == "/clock" and not publish_clock):
                    continue
                if m.topic not in pubs:
                    pubs[m.topic] = node.create_publisher(message_type(m.type), m.topic, qos)
                t_bag0 = m.log_time_ns if t_bag0 is None else t_bag0
                due = wall0 + (m.log_time_ns - t_bag0) / 1e9 / rate
                if (delay := due - time.monotonic()) > 0:
                    time.sleep(delay)
                pubs[m.topic].publish(m.data)  # serialized bytes: rclpy publishes them as they are
                sent += 1
            if not loop or (max_messages is not None and sent >= max_messages):
                break
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if lease:
            lease.release()
    print(f"played {sent} messages on {len(pubs)} topics", flush=True)
    return 0
