"""The live view (issue 11 item 8, in process): foxglove-sdk's server as hmr.live runs it, read by
an independent WebSocket client (tests/foxglove_client.py) - channels with the bag's ros2msg
schemas, CDR payloads that decode to what was logged, the server's time; the port checked before a
run starts; the shipped Foxglove layout is the generated one and every path in it names a real
topic and field. (A whole run served live: tests/dds/test_live_graph.py.)"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import threading

import pytest
from conftest import HMR, REPO, SCENARIOS
from foxglove_client import Received, connect_retry, listen
from rclpy.serialization import deserialize_message, serialize_message
from test_recording import strict_ros2msg_check

from hmr.live import LiveView, LiveViewError, check_port
from hmr.recorder.msgdefs import full_definition
from hmr_runtime import topics as T
from hmr_runtime.node import message_type


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_taken_or_invalid_port_is_refused_by_name():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(LiveViewError, match=f"{port}.*in use"):
            check_port(port)
        # hmr run refuses it before any process starts (exit 2, the port named)
        rc = subprocess.run(
            [*HMR, "run", str(SCENARIOS / "standard_sway.yaml"), "--bag", "/nonexistent/never", "--foxglove-port",
             str(port)],
            capture_output=True, text=True, cwd=REPO, timeout=120,
        )  # fmt: skip
        assert rc.returncode == 2 and f"--foxglove-port {port}" in rc.stderr and "in use" in rc.stderr, rc.stderr
    for bad in (0, 70000):
        with pytest.raises(LiveViewError, match="1..65535"):
            check_port(bad)
    # --foxglove-port 0 is refused too, not taken for "no live view"
    rc = subprocess.run(
        [*HMR, "play", str(REPO / "no_such_bag"), "--foxglove-port", "0"],
        capture_output=True, text=True, cwd=REPO, timeout=120,
    )  # fmt: skip
    assert rc.returncode == 2 and "--foxglove-port 0: must be 1..65535" in rc.stderr, rc.stderr


def test_a_client_gets_every_channel_with_its_schema_and_the_logged_messages():
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    port = free_port()
    live = LiveView(port)
    try:
        topics = {T.RELATIVE_MOTION.name: T.RELATIVE_MOTION.type, T.DAMPER_STATES.name: T.DAMPER_STATES.type}
        for topic, type_name in topics.items():
            live.add_topic(topic, type_name, full_definition(type_name))
        ws = connect_retry(port, 10)
        out = Received()
        done = threading.Event()
        t = threading.Thread(target=listen, args=(ws, out), kwargs={"until": done.is_set, "quiet_s": 0.2})
        t.start()
        # until the client has subscribed (the server sends only to subscribers): a probe channel's
        # messages, logged until one arrives
        live.add_topic("/probe", T.CLOCK.type, full_definition(T.CLOCK.type))
        for _ in range(400):
            if any(top == "/probe" for top, _, _ in out.messages):
                break
            live.log("/probe", serialize_message(Clock()), 0)
            threading.Event().wait(0.025)
        sent = []
        for k in range(5):
            o = Odometry()
            o.header.stamp.sec, o.pose.pose.position.y = k, 0.01 * k
            live.time(k * 1_000_000_000)
            live.log(T.RELATIVE_MOTION.name, data := serialize_message(o), k * 1_000_000_000)
            sent.append((k * 1_000_000_000, data))
        done.set()
        t.join(10)
        ws.close()
    finally:
        live.close()
    assert out.server_info is not None and "time" in out.server_info["capabilities"]
    for topic, type_name in topics.items():
        c = out.channel(topic)
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == ("cdr", type_name, "ros2msg")
        assert c["schema"] == full_definition(type_name)
        strict_ros2msg_check(type_name, c["schema"])
    got = out.of(T.RELATIVE_MOTION.name)
    assert got == sent  # every message, bit for bit, at its log time
    assert [deserialize_message(d, Odometry).pose.pose.position.y for _, d in got] == [0.0, 0.01, 0.02, 0.03, 0.04]
    assert out.times == [k * 1_000_000_000 for k in range(5)]  # the server's clock: sim time


# --- the shipped layout ------------------------------------------------------------------------
LAYOUT = REPO / "docs" / "foxglove" / "hmr_layout.json"


def test_the_shipped_layout_is_the_generated_one():
    rc = subprocess.run([sys.executable, str(REPO / "tools" / "foxglove_layout.py"), "--check"], capture_output=True,
                        text=True, timeout=60)  # fmt: skip
    assert rc.returncode == 0, rc.stdout + rc.stderr


def _paths(node) -> list[str]:
    if isinstance(node, dict):
        return [v for k, v in node.items() if k in ("value", "topicToRender") and isinstance(v, str)] + [
            p for v in node.values() for p in _paths(v)
        ]
    if isinstance(node, list):
        return [p for v in node for p in _paths(v)]
    return []


def _topic_type(topic: str) -> str | None:
    try:
        return T.contract_for(topic).topic.type  # (a topic of the graph's contract, patterns too)
    except KeyError:
        return None


def _field_type(cls, name: str) -> str:
    fields = cls.get_fields_and_field_types()
    assert name in fields, f"{cls.__name__} has no field {name!r} (has {sorted(fields)})"
    return fields[name]


def _message_class(ros_type: str):
    pkg, _, name = ros_type.partition("/")
    return message_type(f"{pkg}/msg/{name}")


def test_every_path_in_the_layout_names_a_topic_and_a_field():
    doc = json.loads(LAYOUT.read_text())
    scripts = [s["sourceCode"] for s in doc["userScripts"].values()]
    paths = _paths(doc["content"])
    assert len(paths) > 30
    for path in paths:
        topic, _, rest = path.partition(".")
        if topic.startswith("/studio_script/"):
            assert any(f'output = "{topic}"' in s for s in scripts), path
            continue
        type_name = _topic_type(topic)
        assert type_name is not None, f"{path}: {topic} is not a topic of hmr_runtime.topics"
        cls = message_type(type_name)
        for part in [p for p in rest.split(".") if p] if rest else []:
            m = re.fullmatch(r"([a-z_0-9]+)(\[[^\]]*\])?(\{([a-z_]+)==[^}]+\})?", part)
            assert m, f"{path}: cannot read {part!r}"
            ftype = _field_type(cls, m.group(1))
            inner = re.fullmatch(r"sequence<(.+)>|(.+)\[\d*\]", ftype)
            if m.group(2):
                assert inner, f"{path}: {m.group(1)} is not an array ({ftype})"
                ftype = inner.group(1) or inner.group(2)
            if "/" in ftype:
                cls = _message_class(ftype)
                if m.group(4):
                    _field_type(cls, m.group(4))  # the filter's field exists
            else:
                cls = None
