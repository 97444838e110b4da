"""A ring of N processes relaying one message per step (the hops of a lockstep step, no physics):
what rclpy on this machine allows a graph of that depth. Run by bench/lockstep_bench.py.

    python bench/ring.py node I N      # relays /bench/ring_{I-1} -> /bench/ring_{I}
    python bench/ring.py lead N STEPS  # node 0: starts each step, prints JSON {"steps_per_s": ...}"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from std_msgs.msg import Header

from hmr_runtime.node import STOP, install_stop_handlers, make_executor
from hmr_runtime.topics import DATA_QOS


def main() -> None:
    role, n = sys.argv[1], int(sys.argv[2] if sys.argv[1] == "lead" else sys.argv[3])
    rclpy.init()
    install_stop_handlers()
    ex = make_executor()
    if role == "node":
        i = int(sys.argv[2])
        node = rclpy.create_node(f"ring_{i}")
        pub = node.create_publisher(Header, f"/bench/ring_{i}", DATA_QOS)
        node.create_subscription(Header, f"/bench/ring_{i - 1}", pub.publish, DATA_QOS)
        ex.add_node(node)
        while not STOP.is_set():
            ex.spin_once(timeout_sec=0.1)
        return
    steps = int(sys.argv[3])
    node = rclpy.create_node("ring_0")
    pub = node.create_publisher(Header, "/bench/ring_0", DATA_QOS)
    got = [0]
    node.create_subscription(Header, f"/bench/ring_{n - 1}", lambda m: got.__setitem__(0, got[0] + 1), DATA_QOS)
    ex.add_node(node)
    t0 = time.monotonic()
    while pub.get_subscription_count() < 1 or node.count_publishers(f"/bench/ring_{n - 1}") < 1:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() - t0 > 60:
            sys.exit("ring: the ring never closed")
    time.sleep(1.0)
    for k in range(steps + 50):
        if k == 50:  # warm-up excluded
            t = time.perf_counter()
        want = got[0] + 1
        pub.publish(Header(frame_id=str(k)))
        while got[0] < want:
            ex.spin_once(timeout_sec=1.0)
    print(json.dumps({"hops": n, "steps": steps, "steps_per_s": steps / (time.perf_counter() - t)}))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
