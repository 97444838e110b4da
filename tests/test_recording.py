"""Bag writer: rosbag2-style MCAP with complete ros2msg definitions, readable by independent readers."""

import re

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from hmr.recorder.bag import BagWriter, read_raw, topic_counts
from hmr.recorder.msgdefs import DELIMITER, field_types, full_definition, msg_text
from hmr_runtime import topics as T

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
    assert set(deps) == {
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3",
    }
    assert len(deps) == len(set(deps))
    # our own package's nested types, unqualified in the .msg, are named within the package
    assert "hmr_msgs/LineState" in field_types(full_definition("hmr_msgs/msg/LineStateArray"), "hmr_msgs")


def test_full_definition_is_laid_out_as_rosbag2_writes_it():
    """rosbag2_cpp's LocalMessageDefinitionSource: the text, then depth first each dependency (in
    sorted order) after the delimiter, named as the field names it."""

    def text(t):
        return msg_text(t)

    want = (
        text("geometry_msgs/msg/WrenchStamped")
        + f"\n{DELIMITER}\nMSG: geometry_msgs/Wrench\n"
        + text("geometry_msgs/msg/Wrench")
        + f"\n{DELIMITER}\nMSG: geometry_msgs/Vector3\n"
        + text("geometry_msgs/msg/Vector3")
        + f"\n{DELIMITER}\nMSG: std_msgs/Header\n"
        + text("std_msgs/msg/Header")
        + f"\n{DELIMITER}\nMSG: builtin_interfaces/Time\n"
        + text("builtin_interfaces/msg/Time")
    )
    assert full_definition("geometry_msgs/msg/WrenchStamped") == want


def strict_ros2msg_check(schema_name: str, schema: str) -> None:
    """A second ros2msg reader, strict where Foxglove's is: every section parses as a .msg
    (rosidl's own parser), and every complex field's type, as the field writes it (qualified
    with its section's package when it is not), names a section exactly."""
    from mcap_ros2._vendor.rosidl_adapter.parser import parse_message_string

    sections = schema.split(f"\n{DELIMITER}\n")
    names = [schema_name.replace("/msg/", "/")]
    for sec in sections[1:]:
        first, _, _ = sec.partition("\n")
        assert first.startswith("MSG: "), first
        names.append(first[5:])
    assert len(set(names)) == len(names), names
    for name, sec in zip(names, sections, strict=True):
        body = sec if name == names[0] else sec.partition("\n")[2]
        pkg, _, msg = name.partition("/")
        spec = parse_message_string(pkg, msg, body)
        for f in spec.fields:
            if f.type.is_primitive_type():
                continue
            ref = f"{f.type.pkg_name}/{f.type.type}"
            assert ref in names, f"{schema_name}: {name}.{f.name} is of type {ref}, which no section names"


def test_every_recorded_type_passes_a_strict_ros2msg_reader():
    types = {c.topic.type for c in T.CONTRACT} | {"rcl_interfaces/msg/Log"}
    for t in sorted(types):
        strict_ros2msg_check(t, full_definition(t))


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
        # as rosbag2's MCAP storage writes them: each channel's type hash, and its 'rosbag2' record
        hashes = {c.topic: c.metadata["topic_type_hash"] for c in summary.channels.values()}
        assert all(re.fullmatch(r"RIHS01_[0-9a-f]{64}", h) for h in hashes.values()), hashes
        assert len(set(hashes.values())) == 2
        records = [m for m in r.iter_metadata() if m.name == "rosbag2"]
        assert [m.metadata for m in records] == [{"ROS_DISTRO": "kilted"}]
    assert {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
        for t in meta["topics_with_message_count"]
    } == hashes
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


def test_bag_info_tells_what_ros2_bag_info_does(tmp_path):
    from hmr.cli import main
    from hmr.recorder.info import format_info, info

    bag = write_sample_bag(tmp_path / "b", n=11)
    i = info(bag)
    assert i["files"] == ["b_0.mcap"] and i["bag_size_bytes"] == (bag / "b_0.mcap").stat().st_size
    assert (i["messages"], i["start_ns"], i["end_ns"], i["duration_ns"]) == (22, 0, 10 * 10**9, 10 * 10**9)
    assert i["compression"] == ["zstd"] and i["chunks"] >= 1 and i["ros_distro"] == "kilted"
    t = {x["topic"]: x for x in i["topics"]}
    assert t["/odom"]["type"] == "nav_msgs/msg/Odometry" and t["/odom"]["count"] == 11
    assert t["/lines"]["offered_qos"] == QOS and t["/lines"]["type_description_hash"].startswith("RIHS01_")
    text = format_info(i)
    assert "Duration:          10.000000000s" in text and "Messages:          22" in text
    assert "| Count:     11 | cdr | QoS: reliable, volatile, keep_last 10" in text
    assert main(["bag", "info", str(bag)]) == 0


def test_bag_info_on_a_bag_cut_off_names_recover(tmp_path, capsys):
    from hmr.cli import main

    bag = write_sample_bag(tmp_path / "b")
    mcap = bag / "b_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    assert main(["bag", "info", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "hmr bag info" in err and str(mcap) in err and "hmr bag recover" in err
