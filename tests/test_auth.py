"""Authenticated messages (hmr_runtime.auth, issue 10 item 1) without DDS: the MAC and the sequence
number on the serialized bytes, the run's secret file, the signed announcements, every node of a
graph signing and checking (fake I/O), and a node refusing what is not signed by the run. The
forger over DDS: tests/dds/test_forger.py."""

from __future__ import annotations

import os

import pytest
from conftest import SCENARIOS
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from fakeio import fake_ros
from hmr_msgs.msg import ValveCommand
from rclpy.serialization import deserialize_message
from test_nodes import build, check_fake_graph

from hmr import scenario
from hmr_runtime import auth
from hmr_runtime import topics as T
from hmr_runtime.node import to_stamp

KEY = bytes(range(32))
TOPIC = T.valve_command("front_1").name
VC = "hmr_msgs/msg/ValveCommand"


def command(x=0.5):
    m = ValveCommand(valve_id="front_1", command=x)
    m.header.stamp = to_stamp(10**9)
    return m


def test_a_signed_message_passes_once_and_any_change_fails():
    data = auth.Signer(KEY, TOPIC, VC).sign(command())
    assert len(data) % 4 == 0  # padded as Fast DDS pads: received as signed
    assert (
        deserialize_message(data, ValveCommand).command == 0.5 and deserialize_message(data, ValveCommand).auth.seq == 1
    )
    v = auth.Verifier(KEY, TOPIC)
    assert v.check(data) is None
    assert "replay" in v.check(data)  # the same message again
    for i in (0, 5, 40, 60, len(data) - 9):  # header, MAC, sequence number, stamp, value
        bad = bytearray(data)
        bad[i] ^= 0x01
        assert auth.Verifier(KEY, TOPIC).check(bytes(bad)) is not None, i
    assert "authentication failed" in auth.Verifier(KEY, T.valve_command("front_2").name).check(data)  # another topic
    assert "authentication failed" in auth.Verifier(bytes(32), TOPIC).check(data)  # another run's secret
    assert "too short" in auth.Verifier(KEY, TOPIC).check(data[:20])
    from rclpy.serialization import serialize_message

    assert "authentication failed" in auth.Verifier(KEY, TOPIC).check(serialize_message(command()))  # unsigned


def filled(cls, depth=0):
    """A message of cls with every field set to a value none of whose bytes is zero."""
    from hmr_runtime.node import message_type

    m = cls()
    for name, t in cls.get_fields_and_field_types().items():
        if t in ("double", "float"):
            setattr(m, name, -1.2345678901234567e-3 * (depth + 1))
        elif t in ("boolean",):
            setattr(m, name, True)
        elif t in ("int8", "uint8", "octet", "int16", "uint16", "int32", "uint32", "int64", "uint64"):
            setattr(m, name, {"octet": b"\x11"}.get(t, 0x11))
        elif t == "string":
            setattr(m, name, "abc"[: 1 + depth % 3])  # lengths 1..3: every alignment after it
        elif t == "sequence<string>":
            setattr(m, name, ["ab", "c", "defg"])
        elif t == "sequence<double>":
            setattr(m, name, [1.5, -2.25, 3.125])
        elif t.startswith("sequence<"):
            inner = t[len("sequence<") : -1]
            pkg, name_ = inner.split("/")
            setattr(m, name, [filled(message_type(f"{pkg}/msg/{name_}"), depth + i + 1) for i in range(3)])
        elif t.endswith("]"):
            setattr(m, name, [0x22] * int(t[:-1].rsplit("[", 1)[1]))
        elif "/" in t:
            pkg, name_ = t.split("/")
            setattr(m, name, filled(message_type(f"{pkg}/msg/{name_}"), depth + 1))
    return m


HMR_TYPES = [
    "hmr_msgs/msg/" + n
    for n in (
        "ActuatorStateArray", "ClampCommand", "DamperStateArray", "LineStateArray", "MotionEstimate",
        "PositionMeasurement", "TensionSetpoints", "ValveCommand", "ValveState",
    )
]  # fmt: skip


def emptied(msg):
    """msg with every sequence, nested too, emptied."""
    for name, t in msg.get_fields_and_field_types().items():
        if t.startswith("sequence<"):
            setattr(msg, name, [])
        elif "/" in t and not t.endswith("]"):
            emptied(getattr(msg, name))
    return msg


@pytest.mark.parametrize("type_name", HMR_TYPES)
def test_a_message_with_empty_sequences_is_signed_whole(type_name):
    """An empty sequence: serialize_message's buffer is longer than the message (trailing bytes)."""
    from hmr_runtime.node import message_type

    cls = message_type(type_name)
    msg = emptied(filled(cls))
    data = auth.Signer(KEY, TOPIC, type_name).sign(msg)
    assert auth.Verifier(KEY, TOPIC).check(data) is None
    got = deserialize_message(data, cls)
    got.auth = msg.auth  # (the MAC is the signer's)
    assert got == msg


@pytest.mark.parametrize("type_name", HMR_TYPES)
def test_a_signed_message_carries_no_uninitialised_padding_and_every_value(type_name):
    """rclpy's serialize_message leaves alignment bytes uninitialised: bytes that differ between
    serializations of one message are padding, and the signed bytes must not differ; every field's
    value survives (none of its bytes is zero, so zeroing one would show)."""
    from rclpy.serialization import serialize_message

    from hmr_runtime.node import message_type

    cls = message_type(type_name)
    msg = filled(cls)
    raws, signed = set(), set()
    for i in range(40):
        junk = [bytearray(os.urandom(64 + 8 * i)) for _ in range(20)]  # churn the heap between serializations
        raws.add(serialize_message(msg))
        signed.add(auth.zero_padding(type_name, serialize_message(msg)))
        del junk
    assert len(signed) == 1, f"{len(raws)} different serializations, {len(signed)} after zeroing"
    (data,) = signed
    assert len(data) % 4 == 0
    assert deserialize_message(data, cls) == msg


def test_the_padding_walk_zeroes_exactly_the_alignment_bytes_of_a_hand_laid_out_message():
    """ValveCommand, valve_id 'a', laid out by hand from the CDR rules (offsets after the 4-byte
    encapsulation header): Auth.mac 0-32, seq 32-40, stamp 40-48, frame_id length 48-52 and its
    NUL 52, pad 53-56, valve_id length 56-60 and 'a' NUL 60-62, pad 62-64, command 64-72."""
    from rclpy.serialization import serialize_message

    msg = ValveCommand(valve_id="a", command=0.5)
    raw = bytearray(serialize_message(msg))
    assert len(raw) == 4 + 72
    pads = set(range(4 + 53, 4 + 56)) | set(range(4 + 62, 4 + 64))
    for i in pads:
        raw[i] = 0xEE  # what an uninitialised heap may hold
    assert deserialize_message(bytes(raw), ValveCommand) == msg  # (they are padding indeed)
    out = auth.zero_padding(VC, bytes(raw))
    assert [i for i in range(len(raw)) if out[i] != raw[i]] == sorted(pads)
    assert len(out) == len(raw)  # 76: already a multiple of 4


def test_sequence_numbers_rise_and_an_older_one_is_a_replay():
    s, v = auth.Signer(KEY, TOPIC, VC), auth.Verifier(KEY, TOPIC)
    first, second = s.sign(command(0.1)), s.sign(command(0.2))
    assert v.check(second) is None
    assert "sequence number 1 not after 2" in v.check(first)


def test_the_run_secret_file_is_private_and_checked(tmp_path):
    path = auth.create_key_file(tmp_path / auth.KEY_FILE)
    assert os.stat(path).st_mode & 0o777 == 0o600
    assert len(auth.load_key(path)) == auth.KEY_BYTES
    with pytest.raises(FileExistsError):
        auth.create_key_file(path)  # never reuses (or follows) what is there
    os.chmod(path, 0o644)
    with pytest.raises(ValueError, match="mode 0600"):
        auth.load_key(path)
    os.chmod(path, 0o600)
    link = tmp_path / "link"
    link.symlink_to(path)
    with pytest.raises(ValueError, match="cannot open"):
        auth.load_key(link)
    bad = tmp_path / "bad"
    bad.write_text("zz" * 32)
    os.chmod(bad, 0o600)
    with pytest.raises(ValueError, match="64 hex digits"):
        auth.load_key(bad)


def test_a_signed_announcement_passes_and_a_changed_or_unsigned_one_does_not():
    def ready(pid="12"):
        return DiagnosticStatus(
            name="valve_front_1", message="ready", hardware_id=pid, values=[KeyValue(key="a", value="b")]
        )

    msg = auth.sign_status(KEY, T.READY.name, ready(), seq=1)
    v = auth.StatusVerifier(KEY, T.READY.name)
    assert v.check(msg) is None
    assert v.check(msg) is None  # the same announcement redelivered (latched, after a rediscovery)
    older = auth.sign_status(KEY, T.READY.name, ready(), seq=1)
    older.message = "ready again"
    assert "authentication failed" in v.check(older)
    replay = auth.sign_status(KEY, T.READY.name, ready(), seq=2)
    assert v.check(replay) is None and v.check(auth.sign_status(KEY, T.READY.name, ready(), seq=1)) is not None
    forged = auth.sign_status(bytes(32), T.READY.name, ready(), seq=2)
    assert "authentication failed" in auth.StatusVerifier(KEY, T.READY.name).check(forged)
    msg.hardware_id = "13"  # another process claimed
    assert "authentication failed" in auth.StatusVerifier(KEY, T.READY.name).check(msg)
    assert "no authentication" in auth.StatusVerifier(KEY, T.READY.name).check(ready())


@pytest.mark.parametrize(
    "name", ["closed_loop_beyond_lee_hydraulic.yaml", "clamping_base_5.yaml", "line_tension_tracking_pneumatic.yaml"]
)
def test_every_node_of_a_graph_signs_and_checks_and_the_run_is_the_same(name, tmp_path):
    """With the run's secret every node signs what it publishes and checks what it takes (CDR bytes
    as over DDS): nothing is refused, every step is answered, the motion is the in-process run's."""
    key = auth.create_key_file(tmp_path / auth.KEY_FILE)
    check_fake_graph(name, tmp_path, rng=None, key_file=key)


def test_a_node_refuses_what_the_run_did_not_sign_counts_it_and_takes_what_it_did(tmp_path):
    key_file = auth.create_key_file(tmp_path / auth.KEY_FILE)
    sc = scenario.load(SCENARIOS / "closed_loop_beyond_lee_hydraulic.yaml")
    state = T.valve_state("front_1").name
    with fake_ros() as io:
        _, nodes = build(io, sc, tmp_path, key_file)
        valve = nodes["valve_front_1"]
        io.deliver(TOPIC, command(1.0))  # unsigned
        io.deliver(TOPIC, auth.Signer(bytes(32), TOPIC, VC).sign(command(1.0)))  # signed with another secret
        io.route()
        assert valve.rejected == {TOPIC: 2} and io.sent.get(state, []) == []  # nothing taken, nothing done
        assert [log for log in io.logs if log[0] == "valve_front_1" and "rejected" in log[2]]
        io.deliver(TOPIC, auth.Signer(auth.load_key(key_file), TOPIC, VC).sign(command(0.5)))  # the run's
        # (and the supervisor's status of the step before, which a supervised valve acts with)
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

        status = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.OK, name="line_tension_supervisor")])
        status.header.stamp = to_stamp(10**9 - round(sc.dt_s * 1e9))
        io.deliver(T.SUPERVISOR_STATUS.name, status)
        io.route()
        assert valve.rejected == {TOPIC: 2} and len(io.sent[state]) == 1


def test_the_wheels_fast_dds_has_no_dds_security_plugins():
    """What the README says of DDS-Security (a fact of the installed Fast DDS, looked up in its
    library: this fails, and the README must change, on a Fast DDS built with security)."""
    assert auth.fastdds_libraries()
    assert auth.security_plugins() == []
