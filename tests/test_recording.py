"""Bag writer: rosbag2-style MCAP with complete ros2msg definitions, readable by independent readers."""

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from hmr.recorder.bag import BagWriter, read_raw, topic_counts
from hmr.recorder.msgdefs import DELIMITER, field_types, full_definition

QOS = [
    {
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": {"sec": 0, "nsec": 0},
        "lifespan": {"sec": 0, "nsec": 0},
        "liveliness": "automatic",
        "liveliness_lease_duration": {"sec": 0, "nsec": 0},
        "avoid_ros_namespace_conventions": False,
    }
]


def test_full_definition_lists_every_dependency_once():
    d = full_definition("nav_msgs/msg/Odometry")
    deps = [line[5:] for line in d.splitlines() if line.startswith("MSG: ")]
    assert d.count(DELIMITER) == len(deps)
    assert set(deps) >= {
        "std_msgs/msg/Header",
        "builtin_interfaces/msg/Time",
        "geometry_msgs/msg/PoseWithCovariance",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/TwistWithCovariance",
        "geometry_msgs/msg/Twist",
        "geometry_msgs/msg/Vector3",
    }
    assert len(deps) == len(set(deps))
    # our own package's nested types resolve within the package
    assert "hmr_msgs/msg/LineState" in field_types(full_definition("hmr_msgs/msg/LineStateArray"), "hmr_msgs")


def write_sample_bag(path, n=25):
    from hmr_msgs.msg import LineState, LineStateArray
    from nav_msgs.msg import Odometry

    with BagWriter(path) as bag:
        bag.add_topic("/odom", "nav_msgs/msg/Odometry", QOS)
        bag.add_topic("/lines", "hmr_msgs/msg/LineStateArray", QOS)
        for k in range(n):
            o = Odometry()
            o.header.stamp.sec = k
            o.pose.pose.position.x = 0.1 * k
            bag.write("/odom", serialize_message(o), k * 1_000_000_000)
            arr = LineStateArray(lines=[LineState(name="a", direction=1, tension_n=float(k))])
            arr.header.stamp.sec = k
            bag.write("/lines", serialize_message(arr), k * 1_000_000_000)
    return path


def test_bag_round_trip_with_independent_readers(tmp_path):
    bag = write_sample_bag(tmp_path / "b")
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["message_count"] == 50
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == {
        "/odom": 25,
        "/lines": 25,
    }
    assert topic_counts(bag) == {"/odom": 25, "/lines": 25}
    # MCAP: chunked, indexed, compressed, ros2msg schemas, cdr
    with open(bag / "b_0.mcap", "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = r.get_summary()
        assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
        assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
        assert all(
            c.message_encoding == "cdr" and "offered_qos_profiles" in c.metadata for c in summary.channels.values()
        )
        xs = [m.pose.pose.position.x for _, _, _, m in r.iter_decoded_messages(topics=["/odom"])]
        assert xs[-1] == 0.1 * 24
    # rosbags: reads the directory through metadata.yaml, and decodes our own types from the stored definitions
    with AnyReader([bag]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/lines"].msgcount == 25
        last = None
        for conn, _t, raw in reader.messages(connections=[conns["/lines"]]):
            last = reader.deserialize(raw, conn.msgtype)
        assert last.lines[0].tension_n == 24.0
    assert [m.topic for m in read_raw(bag)][:2] == ["/odom", "/lines"]


def test_finish_is_idempotent(tmp_path):
    b = BagWriter(tmp_path / "x")
    b.finish()
    b.finish()
    assert (tmp_path / "x" / "metadata.yaml").is_file()
