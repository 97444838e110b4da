"""`hmr rehearse` in process: what it plans from a bag, how it compares two bags, how its bag source
reads one (the graph runs are in tests/dds/test_rehearse_graph.py and test_graph.py)."""

from __future__ import annotations

import json
import shutil
import struct

import pytest
import yaml
from conftest import REPO
from hmr_msgs.msg import PositionMeasurement, ValveState
from rclpy.serialization import serialize_message

from hmr import graph, rehearse, scenario
from hmr.bag_source import BagGap, StepFeed
from hmr.recorder.bag import BagWriter
from hmr_runtime import auth
from hmr_runtime import topics as T
from hmr_runtime.node import message_type, to_stamp, type_name

DT_NS = 50_000_000
SCENARIOS = REPO / "ros_ws" / "scenarios"
VALVE = T.valve_state("front_1")


def valve(k: int, opening: float, vid: str = "front_1") -> ValveState:
    m = ValveState(valve_id=vid, command=opening, opening=opening)
    m.header.stamp = to_stamp(k * DT_NS)
    return m


def write_bag(path, topics: dict, key: bytes = b"k" * 32):
    """A bag of `topics`: topic -> (type name, [messages]), signed (with `key`) where authenticated."""
    with BagWriter(path) as w:
        for topic, (tname, msgs) in topics.items():
            w.add_topic(topic, tname, [])
            signer = auth.Signer(key, topic, tname) if auth.authenticated(tname) else None
            for m in msgs:
                data = signer.sign(m) if signer else serialize_message(m)
                stamp = m.clock if hasattr(m, "clock") else m.header.stamp
                w.write(topic, data, stamp.sec * 10**9 + stamp.nanosec)
    return path


def test_identical_outputs_are_identical_whatever_the_runs_secrets(tmp_path):
    msgs = [valve(k, 0.1 * k) for k in range(5)]
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, msgs)}, key=b"a" * 32)
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, [valve(k, 0.1 * k) for k in range(5)])}, key=b"b" * 32)
    c = rehearse.compare(a, b, [VALVE], until_ns=10 * DT_NS)
    assert c["identical"] and c["messages"] == 5 and c["first_divergence"] is None
    assert c["topics"][VALVE.name] == {
        "recorded": 5,
        "new": 5,
        "compared": 5,
        "differing": 0,
        "missing": 0,
        "extra": 0,
    }


def test_the_first_divergence_names_topic_time_field_and_both_values(tmp_path):
    rec = [valve(k, 0.1 * k) for k in range(10)]
    new = [valve(k, 0.1 * k + (0.02 if k >= 6 else 0.0) + (0.5 if k == 9 else 0.0)) for k in range(10)]
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, rec)})
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, new)})
    c = rehearse.compare(a, b, [VALVE], until_ns=10 * DT_NS)
    assert not c["identical"]
    f = c["first_divergence"]
    assert (f["topic"], f["t_s"], f["field"]) == (VALVE.name, pytest.approx(0.3), "command")
    assert f["recorded"] == rec[6].command and f["new"] == new[6].command
    rows = {r["field"]: r for r in c["differences"]}
    assert set(rows) == {"command", "opening"}
    r = rows["opening"]
    assert (r["compared"], r["differing"], r["first_t_s"]) == (10, 4, pytest.approx(0.3))
    # over every pair compared (6 equal: |d| = 0): the median 0, the largest the step at k = 9
    assert r["p50_abs"] == 0.0 and r["max_abs"] == pytest.approx(0.52)
    assert 0.02 < r["p99_abs"] <= 0.52
    text = rehearse.format_comparison("outputs", c)
    assert "DIFFER on 1 of 1 topics" in text and f"{VALVE.name} at t = 0.300 s: command" in text


def test_a_message_missing_or_extra_is_a_divergence_shown_with_its_content(tmp_path):
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, [valve(k, 0.0) for k in range(4)])})
    extra = [valve(k, 0.0) for k in range(4)] + [ValveState(valve_id="front_1", fail_safe=True)]
    extra[-1].header.stamp = to_stamp(3 * DT_NS)  # a second message of the last step: a fail-safe trip
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, extra)})
    c = rehearse.compare(a, b, [VALVE], until_ns=10 * DT_NS)
    assert c["topics"][VALVE.name]["extra"] == 1 and not c["identical"]
    f = c["first_divergence"]
    assert f["field"] is None and f["recorded"] == "none" and "fail_safe=True" in f["new"]
    c = rehearse.compare(b, a, [VALVE], until_ns=10 * DT_NS)  # the other way round: missing
    assert c["topics"][VALVE.name]["missing"] == 1 and c["first_divergence"]["new"] == "none"


def test_a_sequence_number_out_of_step_is_a_divergence_the_mac_is_not(tmp_path):
    msgs = [valve(k, 0.0) for k in range(3)]
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, msgs)})
    signer = auth.Signer(b"k" * 32, VALVE.name, VALVE.type)
    signer.seq = 7  # a publisher that sent 7 messages before these
    with BagWriter(tmp_path / "b") as w:
        w.add_topic(VALVE.name, VALVE.type, [])
        for k, m in enumerate(msgs):
            w.write(VALVE.name, signer.sign(m), k * DT_NS)
    c = rehearse.compare(a, tmp_path / "b", [VALVE], until_ns=10 * DT_NS)
    assert {r["field"] for r in c["differences"]} == {"auth.seq"}


def test_only_messages_up_to_the_rehearsed_step_are_compared(tmp_path):
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, [valve(k, 0.0) for k in range(10)])})
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, [valve(k, 0.0) for k in range(5)])})
    assert rehearse.compare(a, b, [VALVE], until_ns=4 * DT_NS)["identical"]
    assert not rehearse.compare(a, b, [VALVE], until_ns=5 * DT_NS)["identical"]


def recorded_bag(tmp_path, name="line_tension_ideal_surge", steps=5, drop=None):
    """A stand-in for a recorded bag (labelled: synthetic): the scenario's file, and a message per
    fed topic (plant and sensors) per step, all zeros but the stamps."""
    bag = tmp_path / "rec"
    sc = scenario.load(SCENARIOS / f"{name}.yaml", ["duration_s=10"])
    specs = graph.node_specs(sc)
    fed = [t for s in specs[:2] for t in s.publishes if t not in rehearse.NOT_FED]
    topics = {}
    for t in fed:
        msgs = []
        for k in range(steps + 1):
            if drop == (t.name, k):
                continue
            m = message_type(t.type)()
            if hasattr(m, "clock"):
                m.clock = to_stamp(k * int(round(sc.dt_s * 1e9)))
            else:
                m.header.stamp = to_stamp(k * int(round(sc.dt_s * 1e9)))
            msgs.append(m)
        topics[t.name] = (t.type, msgs)
    write_bag(bag, topics)
    (bag / "scenario.yaml").write_text(sc.to_yaml())
    return bag, sc, fed


def test_the_plan_replaces_plant_and_sensors_by_the_bag_source_and_keeps_the_control_stack(tmp_path):
    bag, sc, fed = recorded_bag(tmp_path)
    p = rehearse.plan(bag, ["controller.kp_kn_m=2500"])
    names = [s.name for s in p.specs]
    assert names[0] == "source" and "plant" not in names and "sensors" not in names
    assert names[1:] == [s.name for s in graph.node_specs(sc)[2:]]
    assert p.fed == fed and p.specs[0].params["topics"] == [t.name for t in fed]
    assert p.n_steps == 5  # the bag's, shorter than the scenario's
    assert p.sc["controller.kp_kn_m"] == 2500 and p.sc["mode"] == "lockstep"
    assert T.SETPOINTS in p.outputs and T.valve_state("aft_2") in p.outputs and T.MEAS_POSITION not in p.outputs


@pytest.mark.parametrize(
    ("key", "named"),
    [("plant.mass_t=70000", "plant's total_mass_kg"), ("seed=5", "seed"), ("sensors.position_noise_m=0.01", "sensors")],
)
def test_an_override_of_what_the_bag_replays_is_refused_naming_it(tmp_path, key, named):
    bag, _, _ = recorded_bag(tmp_path)
    with pytest.raises(rehearse.RehearsalError, match=named):
        rehearse.plan(bag, [key])


def test_a_sensor_fault_is_refused_in_a_rehearsal_and_a_valve_fault_is_rehearsed(tmp_path):
    """Issue 11 item 5: the sensors are the bag's, so a sensor fault cannot be rehearsed; a valve's
    fault is applied by its valve node, a node of the stack (open loop: only its state changes)."""
    bag, _, _ = recorded_bag(tmp_path)
    with pytest.raises(rehearse.RehearsalError, match="sensors's faults_json"):
        rehearse.plan(bag, ["faults=[{kind: position_freeze, t_s: 1}]"])
    p = rehearse.plan(bag, ["faults=[{kind: valve_stuck, t_s: 1, target: front_1}]"])
    (valve,) = [s for s in p.specs if s.name == "valve_front_1"]
    assert json.loads(valve.params["faults_json"])[0]["kind"] == "valve_stuck"
    assert all(json.loads(s.params["faults_json"]) == [] for s in p.specs if s.name.startswith("valve_aft"))


def test_a_bag_without_its_scenario_or_a_fed_topic_is_refused(tmp_path):
    bag, _, fed = recorded_bag(tmp_path)
    (bag / "scenario.yaml").unlink()
    with pytest.raises(rehearse.RehearsalError, match="no scenario.yaml"):
        rehearse.plan(bag)
    shutil.rmtree(bag)
    bag, sc, fed = recorded_bag(tmp_path, name="standard_sway")
    other = SCENARIOS / "line_tension_ideal_surge.yaml"
    (bag / "scenario.yaml").write_text(scenario.load(other).to_yaml())  # another scenario's file
    with pytest.raises(rehearse.RehearsalError, match=T.MEAS_TENSIONS.name):
        rehearse.plan(bag)


def test_the_bag_source_feeds_one_message_per_topic_per_step_and_names_a_gap(tmp_path):
    bag, sc, fed = recorded_bag(tmp_path, steps=4, drop=(T.MEAS_POSITION.name, 2))
    feed = StepFeed(bag, [t.name for t in fed], [t.type for t in fed], int(round(sc.dt_s * 1e9)))
    for k in range(2):
        got = feed.step(k)
        assert [t for t, _, _ in got] == [t.name for t in fed]
    with pytest.raises(BagGap, match=rf"no message on {T.MEAS_POSITION.name} for step 2 \(t = 0.100 s\)"):
        feed.step(2)


def test_the_bag_source_names_a_step_with_two_messages(tmp_path):
    dup = PositionMeasurement()
    dup.header.stamp = to_stamp(DT_NS)
    bag = write_bag(tmp_path / "dup", {T.MEAS_POSITION.name: (T.MEAS_POSITION.type, [PositionMeasurement(), dup, dup])})
    feed = StepFeed(bag, [T.MEAS_POSITION.name], [T.MEAS_POSITION.type], DT_NS)
    feed.step(0)
    with pytest.raises(BagGap, match="two messages on /sensors/relative_position for step 1"):
        feed.step(1)


def test_a_sign_or_a_nan_payload_is_a_difference_bit_for_bit(tmp_path):
    a = write_bag(tmp_path / "a", {VALVE.name: (VALVE.type, [valve(0, 0.0), valve(1, float("nan"))])})
    neg = valve(0, 0.0)
    neg.opening = -0.0
    other_nan = valve(1, 0.0)
    other_nan.command = other_nan.opening = struct.unpack("<d", struct.pack("<Q", 0x7FF8000000000001))[0]
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, [neg, other_nan])})
    c = rehearse.compare(a, b, [VALVE], until_ns=10 * DT_NS)
    assert not c["identical"] and c["topics"][VALVE.name]["differing"] == 2
    assert c["first_divergence"]["field"] == "opening" and c["first_divergence"]["t_s"] == 0.0
    rows = {r["field"]: r for r in c["differences"]}
    assert rows["opening"]["not_numeric"] == 1  # (NaN against NaN: no number to take the difference of)


def test_the_first_divergence_is_the_earliest_whichever_topic_is_listed_first(tmp_path):
    other = T.valve_state("aft_1")
    late = [valve(k, 0.1 if k >= 5 else 0.0) for k in range(8)]
    early = [valve(k, 0.1 if k >= 2 else 0.0, "aft_1") for k in range(8)]
    a = write_bag(
        tmp_path / "a",
        {
            VALVE.name: (VALVE.type, [valve(k, 0.0) for k in range(8)]),
            other.name: (other.type, [valve(k, 0.0, "aft_1") for k in range(8)]),
        },
    )
    b = write_bag(tmp_path / "b", {VALVE.name: (VALVE.type, late), other.name: (other.type, early)})
    c = rehearse.compare(a, b, [VALVE, other], until_ns=10 * DT_NS)  # VALVE listed first, diverging later
    assert (c["first_divergence"]["topic"], c["first_divergence"]["t_s"]) == (other.name, pytest.approx(0.1))


def test_the_stack_takes_the_parameters_it_ran_with_and_what_set_changes(tmp_path):
    bag, sc, fed = recorded_bag(tmp_path)
    alloc = next(s for s in graph.node_specs(sc) if s.name == "allocator")
    ran = {**alloc.params, "ki_n_m_s": 12345.0, "peer_topics": ["/x"], "use_sim_time": False}  # (--param ki)
    (bag / "params").mkdir()
    (bag / "params" / "allocator.yaml").write_text(yaml.safe_dump({"allocator": {"ros__parameters": ran}}))
    p = rehearse.plan(bag, ["controller.kp_kn_m=2500"])
    got = next(s for s in p.specs if s.name == "allocator").params
    assert got["ki_n_m_s"] == 12345.0  # as it ran (a --param of the recording)
    assert got["kp_n_m"] == 2.5e6  # as --set changes it
    assert set(got) == set(alloc.params)  # the runtime's own parameters stay the launcher's
    assert p.recorded_params == ["allocator"] and "estimator" in p.missing_params
    (bag / "params" / "allocator.yaml").write_text("other_node: {ros__parameters: {}}\n")
    with pytest.raises(rehearse.RehearsalError, match="not the parameters of node allocator"):
        rehearse.plan(bag)


def test_only_a_lockstep_rehearsal_of_a_lockstep_recording_is_judged_exact(tmp_path):
    import json

    bag, sc, _ = recorded_bag(tmp_path)
    (bag / "summary.json").write_text(json.dumps({"exit": {"code": 0}}))
    assert rehearse.plan(bag).exact and not rehearse.plan(bag, mode="realtime").exact
    (bag / "scenario.yaml").write_text(
        scenario.load(SCENARIOS / f"{sc.name}.yaml", ["duration_s=10", "mode=realtime"]).to_yaml()
    )
    assert not rehearse.plan(bag).exact  # a real-time recording: its outputs hang on its wall clock


@pytest.mark.parametrize("name", ["standard_sway", "line_tension_ideal_surge", "clamping_base_5"])
def test_the_bag_source_is_given_exactly_its_parameters_with_their_types(tmp_path, name):
    """As every shipped node is (tests/test_systems.py): a params file cannot type an empty array."""
    from hmr.bag_source import PARAMS
    from hmr.launcher import graph_with_recorder

    bag, _, _ = recorded_bag(tmp_path, name=name)
    p = rehearse.plan(bag)
    given = graph_with_recorder(p.sc, tmp_path / "new", p.specs)[0][0].params  # (the barrier: the launcher's)
    assert set(given) == set(PARAMS)
    for k, t in PARAMS.items():
        v = given[k]
        if isinstance(v, list):
            assert v and all(isinstance(e, t.__args__[0]) for e in v), (k, v)
        else:
            assert isinstance(v, t) and not isinstance(v, bool) or t is bool, (k, v)


def test_a_recording_that_did_not_complete_cleanly_is_not_judged_exact(tmp_path):
    import json

    bag, _, _ = recorded_bag(tmp_path)
    assert "no complete summary.json" in rehearse.plan(bag).not_exact  # (cut off, or recovered)
    (bag / "summary.json").write_text(json.dumps({"exit": {"code": 1}}))
    assert rehearse.plan(bag).not_exact == "the recorded run exited 1"
    (bag / "summary.json").write_text(json.dumps({"exit": {"code": 0}}))
    assert rehearse.plan(bag).exact


def test_a_recorded_parameter_off_the_scenario_is_kept_and_said(tmp_path):
    import json

    bag, sc, _ = recorded_bag(tmp_path)
    (bag / "summary.json").write_text(json.dumps({"exit": {"code": 0}}))
    alloc = next(s for s in graph.node_specs(sc) if s.name == "allocator")
    (bag / "params").mkdir()
    ran = {**alloc.params, "kp_n_m": 3.0e6}
    (bag / "params" / "allocator.yaml").write_text(yaml.safe_dump({"allocator": {"ros__parameters": ran}}))
    p = rehearse.plan(bag)
    assert next(s for s in p.specs if s.name == "allocator").params["kp_n_m"] == 3.0e6
    assert p.deviations == [f"allocator.kp_n_m: ran 3000000.0, scenario {alloc.params['kp_n_m']!r}"]


def test_a_bag_being_rehearsed_cannot_be_overwritten_and_a_non_bag_is_not_touched(tmp_path, capsys):
    from hmr.bagdir import BagDirError, ReadLock, claim
    from hmr.cli import main

    bag, _, _ = recorded_bag(tmp_path)
    reading = ReadLock(bag)
    try:
        with pytest.raises(BagDirError, match="or a reader"):
            claim(bag, overwrite=True)
        ReadLock(bag).release()  # (another reader may read it too)
    finally:
        reading.release()
    claim(bag, overwrite=True).release()  # once read, it can be
    other = tmp_path / "not_a_bag"
    other.mkdir()
    assert main(["rehearse", str(other), "--bag", str(tmp_path / "n")]) == 2
    assert "no scenario.yaml" in capsys.readouterr().err and not any(other.iterdir())


def test_rehearse_refuses_a_param_of_the_bag_source(tmp_path, capsys):
    from hmr.cli import main

    bag, _, _ = recorded_bag(tmp_path)
    assert main(["rehearse", str(bag), "--bag", str(tmp_path / "n"), "--param", " source.n_steps=3"]) == 2
    assert "the source node is the bag's replay" in capsys.readouterr().err


def test_a_recording_made_in_a_namespace_gives_its_parameters_too(tmp_path):
    """`hmr run --namespace /rig1` keys each params file by the node's fully qualified name."""
    bag, sc, _ = recorded_bag(tmp_path)
    alloc = next(s for s in graph.node_specs(sc) if s.name == "allocator")
    (bag / "params").mkdir()
    ran = {**alloc.params, "ki_n_m_s": 12345.0}
    (bag / "params" / "allocator.yaml").write_text(yaml.safe_dump({"/rig1/allocator": {"ros__parameters": ran}}))
    got = next(s for s in rehearse.plan(bag).specs if s.name == "allocator").params
    assert got["ki_n_m_s"] == 12345.0
    two = {"/rig1/allocator": {"ros__parameters": ran}, "/rig2/allocator": {"ros__parameters": ran}}
    (bag / "params" / "allocator.yaml").write_text(yaml.safe_dump(two))
    with pytest.raises(rehearse.RehearsalError, match="not the parameters of node allocator"):
        rehearse.plan(bag)


def test_a_recording_with_faults_is_rehearsed_without_its_record_of_them(tmp_path):
    """A bag of a faulted run holds /sim/faults (the plant's record of what was injected, at each
    change - not one message a step): the source does not feed it, so the rehearsal takes every
    step of the recording."""
    from hmr import inprocess

    sc = scenario.load(
        SCENARIOS / "line_tension_ideal_surge.yaml",
        ["duration_s=2", "summary.settle_after_s=1", "faults=[{kind: valve_stuck, t_s: 1, target: front_1}]"],
    )
    sent = inprocess.run_graph(sc)
    assert len(sent[T.FAULT_MARKERS.name]) == 2  # (the first step, and the fault's start)
    recorded = {t: ms for t, ms in sent.items() if not t.startswith("/hmr/")}  # (as the recorder keeps them)
    bag = write_bag(tmp_path / "rec", {t: (type_name(type(ms[0])), ms) for t, ms in recorded.items()})
    (bag / "scenario.yaml").write_text(sc.to_yaml())
    p = rehearse.plan(bag)
    (source,) = [s for s in p.specs if s.name == "source"]
    assert T.FAULT_MARKERS.name not in source.params["topics"] and p.n_steps == sc.n_steps
