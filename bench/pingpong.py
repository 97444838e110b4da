"""DDS hop latency between two processes with the project's QoS and executor (used by the bench).

python bench/pingpong.py echo      # answers /bench/ping on /bench/pong
python bench/pingpong.py ping N    # N round trips, prints JSON {"rtt_us": [...]}"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from std_msgs.msg import Header

from hmr_runtime.node import make_executor
from hmr_runtime.topics import DATA_QOS


def main() -> None:
    role = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node(f"bench_{role}")
    ex = make_executor()
    ex.add_node(node)
    if role == "echo":
        pub = node.create_publisher(Header, "/bench/pong", DATA_QOS)
        node.create_subscription(Header, "/bench/ping", pub.publish, DATA_QOS)
        try:
            ex.spin()
        except BaseException:
            pass
        return
    n = int(sys.argv[2])
    pub = node.create_publisher(Header, "/bench/ping", DATA_QOS)
    got = [0]
    node.create_subscription(Header, "/bench/pong", lambda m: got.__setitem__(0, got[0] + 1), DATA_QOS)
    t0 = time.monotonic()
    while pub.get_subscription_count() < 1 or node.count_publishers("/bench/pong") < 1:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() - t0 > 30:
            sys.exit("pingpong: echo never matched")
    time.sleep(1.0)
    rtts = []
    for i in range(n + 50):
        want = got[0] + 1
        t = time.perf_counter()
        pub.publish(Header(frame_id=str(i)))
        while got[0] < want:
            ex.spin_once(timeout_sec=1.0)
        if i >= 50:  # warm-up excluded
            rtts.append((time.perf_counter() - t) * 1e6)
    print(json.dumps({"rtt_us": rtts}))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
