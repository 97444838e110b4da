"""Injected faults of a topic's messages (issue 11 item 5; hmr_runtime.link_faults): message delay,
message loss and topic blackout, emulated at each subscriber. The pure link (what it hands on,
the age it gives, the draws), the parameter and scenario checks at the edge, and, in process, the
guard of a node that is not the supervisor: a valve whose commands are blacked out drives itself
closed while they are stale and follows them again once they are fresh."""

from __future__ import annotations

import json

import pytest
from conftest import REPO
from std_msgs.msg import Header

from hmr import inprocess, scenario
from hmr.scenario import ScenarioError
from hmr_runtime import link_faults
from hmr_runtime import topics as T
from hmr_runtime.link_faults import MAX_AGE_STEPS, Link, LinkFault
from hmr_runtime.node import stamp_ns, to_stamp

DT = 50_000_000  # 20 Hz
BASE = REPO / "ros_ws" / "scenarios" / "faults" / "topic_blackout.yaml"


def msg(ns: int) -> Header:
    return Header(stamp=to_stamp(ns), frame_id=str(ns))  # (frame_id: which message it is)


def restamp(m: Header, ns: int) -> Header:
    m.stamp = to_stamp(ns)
    return m


def fault(kind: str, start: int, end: int | None, **kw) -> LinkFault:
    return LinkFault(kind, "/t", 0, start * DT, None if end is None else end * DT, **kw)


def feed(link: Link, steps: range) -> list[tuple[int, str, int]]:
    """(step, which message it handed on, its age in steps) for each step's message; checks that
    what it hands on never goes back in time and that `repeated` says when it is the last again."""
    out = []
    for k in steps:
        m = msg(k * DT)
        got = link.take(k * DT, m)
        assert stamp_ns(got.stamp) == k * DT  # (always stamped now: the node's joins fire on it)
        assert (got is m) == (link.age_ns == 0)  # (a copy only when it is not this message)
        assert stamp_ns(m.stamp) == k * DT  # (the message given is never changed)
        if out:
            assert int(got.frame_id) >= int(out[-1][1])
            assert link.repeated == (got.frame_id == out[-1][1])
        out.append((k, got.frame_id, link.age_ns // DT))
    return out


def test_a_delayed_topic_holds_as_the_delay_starts_then_hands_on_the_message_of_delay_earlier():
    """A delay of 3 steps from step 10: nothing new comes for 3 steps (the last, 9, held: ages 1, 2,
    3), then each step the message of 3 steps before; from step 15 the newest again."""
    link = Link([fault("message_delay", 10, 15, delay_ns=3 * DT)], 1, restamp)
    got = feed(link, range(20))
    assert [a for _, _, a in got] == [0] * 10 + [1, 2, 3, 3, 3] + [0] * 5
    assert [int(w) // DT for _, w, _ in got[10:15]] == [9, 9, 9, 10, 11]
    assert link.delayed == 5 and link.lost == 0


def test_two_delays_on_one_topic_each_take_their_own():
    link = Link(
        [fault("message_delay", 10, 20, delay_ns=DT), fault("message_delay", 30, 40, delay_ns=4 * DT)], 1, restamp
    )
    ages = [a for _, _, a in feed(link, range(45))]
    assert ages[10:20] == [1] * 10 and ages[20:30] == [0] * 10
    assert ages[30:40] == [1, 2, 3, 4, 4, 4, 4, 4, 4, 4] and ages[40:] == [0] * 5


def test_a_blacked_out_topic_holds_its_last_message_and_ages_step_by_step():
    link = Link([fault("topic_blackout", 10, 14)], 1, restamp)
    got = feed(link, range(16))
    assert [a for _, _, a in got] == [0] * 10 + [1, 2, 3, 4] + [0, 0]
    assert {w for k, w, _ in got if 10 <= k < 14} == {str(9 * DT)}
    assert link.lost == 4


def test_a_lossy_topic_loses_what_the_seeded_draws_say_the_same_at_every_subscriber():
    f = fault("message_loss", 0, None, probability=0.4)
    a, b = Link([f], 7, restamp), Link([f], 7, restamp)
    ga, gb = feed(a, range(400)), feed(b, range(400))
    assert ga == gb
    drawn = [link_faults.lost(7, 0, k * DT, 0.4) for k in range(1, 400)]  # (the first is always delivered)
    assert [age > 0 for _, _, age in ga[1:]] == drawn
    assert 0.3 < sum(drawn) / len(drawn) < 0.5  # (a draw of 399: p = 0.4 within 5 sigma)
    other = Link([f], 8, restamp)  # another seed: another pattern
    assert feed(other, range(400)) != ga


def test_the_first_message_is_delivered_and_a_probability_of_0_loses_nothing():
    link = Link([fault("topic_blackout", 0, None)], 1, restamp)
    assert feed(link, range(3)) == [(0, "0", 0), (1, "0", 1), (2, "0", 2)]
    assert feed(Link([fault("message_loss", 0, None, probability=0.0)], 1, restamp), range(50))[-1][2] == 0


@pytest.mark.parametrize(
    "text, why",
    [
        ("[]", "expected exactly {max_age_ns"),
        ('{"max_age_ns": 0, "seed": 1, "faults": []}', "max_age_ns must be an integer > 0"),
        ('{"max_age_ns": 1e8, "seed": 1, "faults": []}', "max_age_ns must be an integer > 0"),
        ('{"max_age_ns": 100, "seed": -1, "faults": []}', "seed"),
        ('{"max_age_ns": 100, "seed": 1, "faults": [], "extra": 1}', "expected exactly"),
        ('{"max_age_ns": 100, "seed": 1, "faults": [{"kind": "lag"}]}', "kind must be one of"),
        (
            '{"max_age_ns": 100, "seed": 1, "faults": [{"kind": "message_loss", "topic": "/t", "index": 0, '
            '"start_ns": 1, "params": {"probability": 2}}]}',
            "probability must be in 0 .. 1",
        ),
        (
            '{"max_age_ns": 100, "seed": 1, "faults": [{"kind": "message_delay", "topic": "t", "index": 0, '
            '"start_ns": 1, "params": {"delay_ns": 1}}]}',
            "absolute topic",
        ),
        (
            '{"max_age_ns": 100, "seed": 1, "faults": [{"kind": "topic_blackout", "topic": "/t", "index": 0, '
            '"start_ns": 1, "params": {}, "when": 2}]}',
            "unknown keys ['when']",
        ),
        (
            '{"max_age_ns": 100, "seed": 1, "faults": [{"kind": "topic_blackout", "topic": "/t", "index": 0, '
            '"start_ns": 1, "params": {}}, {"kind": "topic_blackout", "topic": "/t", "index": 0, "start_ns": 3, '
            '"params": {}}]}',
            "of its own",
        ),
    ],
)
def test_a_bad_link_faults_parameter_is_refused_naming_the_field(text, why):
    with pytest.raises(ValueError, match="link_faults_json") as e:
        link_faults.parse(text)
    assert why in str(e.value)


@pytest.mark.parametrize(
    "fault, why",
    [
        ("{kind: topic_blackout, t_s: 15, topic: /sim/relative_motion}", "no node of this run's graph takes it"),
        # (the simulator's own inputs are its physics: the sensors node would hide it with fresh stamps)
        ("{kind: topic_blackout, t_s: 15, topic: /sim/line_states}", "no node of this run's graph takes it"),
        (
            "{kind: message_delay, t_s: 15, topic: /estimator/state, delay_s: 0.07}",
            "a whole number (>= 1) of exchange steps",
        ),
        ("{kind: topic_blackout, t_s: 15, topic: /nowhere}", "not a topic of the graph"),
        ("{kind: topic_blackout, t_s: 15, topic: /clock}", "latched or control topic"),
        ("{kind: message_delay, t_s: 1, topic: /estimator/state, delay_s: 2}", "at most t_s"),
        ("{kind: message_loss, t_s: 15, topic: /estimator/state}", "missing ['probability']"),
        ("{kind: topic_blackout, t_s: 15, topic: /estimator/state, target: front_1}", "unknown keys ['target']"),
    ],
)
def test_a_bad_link_fault_in_a_scenario_is_refused_naming_it(fault, why):
    with pytest.raises(ScenarioError) as e:
        scenario.load(BASE, [f"faults=[{fault}]"])
    assert why in str(e.value)


def test_a_link_fault_in_real_time_is_refused_saying_why():
    with pytest.raises(ScenarioError, match="emulated in lockstep"):
        scenario.load(BASE, ["mode=realtime"])


def test_a_valve_whose_commands_are_blacked_out_closes_while_they_are_stale_and_follows_them_after():
    """In process (the graph's nodes on the in-memory bus): valve front_1's commands blacked out for
    1 s from 15 s. From the first step its command is older than two control periods it acts on 0
    (closed: it holds its cylinder) and reports that, every step of the blackout; before, and once
    the commands come again, it reports exactly what its controller commanded. The others are
    untouched, and the supervisor - which does not take the valves' commands - stays normal."""
    topic = T.valve_command("front_1").name
    sc = scenario.load(BASE, [f"faults=[{{kind: topic_blackout, t_s: 15, duration_s: 1, topic: {topic}}}]"])
    sent = inprocess.run_graph(sc)
    sent_cmd = {stamp_ns(m.header.stamp): m.command for m in sent[topic]}
    acted = {stamp_ns(m.header.stamp): m.command for m in sent[T.valve_state("front_1").name]}
    dt = round(sc.dt_s * 1e9)
    t0, t1 = 15 * 10**9, 16 * 10**9
    stale_from = t0 + MAX_AGE_STEPS * dt  # (held since t0 - dt: older than the max age from here)
    assert set(acted) == set(sent_cmd) and len(acted) >= sc.n_steps
    for ns, c in sorted(acted.items()):
        if stale_from <= ns < t1:
            assert c == 0.0, ns
        elif ns < t0 or ns >= t1:
            assert c == sent_cmd[ns], ns
    assert any(sent_cmd[ns] != 0.0 for ns in acted if stale_from <= ns < t1)  # (it did refuse something)
    for m in sent[T.SUPERVISOR_STATUS.name]:
        assert not m.status[0].message.startswith("fail_safe"), m.status[0].message
    other = {stamp_ns(m.header.stamp): m.command for m in sent[T.valve_state("front_2").name]}
    assert other == {stamp_ns(m.header.stamp): m.command for m in sent[T.valve_command("front_2").name]}


def test_the_link_faults_reach_every_node_that_takes_the_topic_and_no_other():
    sc = scenario.load(BASE)
    from hmr import graph

    specs = graph.node_specs(sc)
    given = {s.name: json.loads(s.params["link_faults_json"]) for s in specs if "link_faults_json" in s.params}
    takes = {s.name for s in specs if T.ESTIMATOR_STATE in s.subscribes}
    # (not the plant, which takes it for its barrier: the simulator's inputs are its physics)
    assert set(given) == takes and takes >= {"allocator", "supervisor"} and "plant" not in given
    for g in given.values():
        assert g["max_age_ns"] == MAX_AGE_STEPS * round(sc.dt_s * 1e9) and g["seed"] == sc["seed"]
        assert g["faults"] == [
            {"kind": "topic_blackout", "topic": T.ESTIMATOR_STATE.name, "index": 0, "start_ns": 15 * 10**9,
             "end_ns": 17 * 10**9, "params": {}}
        ]  # fmt: skip


@pytest.mark.parametrize("rate", [15, 20, 30, 60, 120])
def test_a_delay_and_the_max_age_are_whole_steps_at_any_rate(rate):
    """At rates whose period is not a whole number of nanoseconds (15, 30, 60, 120 Hz) the stamps
    are k x round(dt): a delay of n steps is n steps (not n + 1), two held steps are not stale, a
    window starts at its step."""
    from hmr import graph

    n = 3
    sc = scenario.load(
        BASE,
        [
            f"exchange_rate_hz={rate}",
            "sensors.position_rate_hz=5",
            f"faults=[{{kind: message_delay, t_s: 15, duration_s: 1, topic: {T.ESTIMATOR_STATE.name}, "
            f"delay_s: {n / rate!r}}}]",
        ],
    )
    dt_ns = round(1e9 / rate)
    spec = next(s for s in graph.node_specs(sc) if s.name == "allocator")
    max_age, seed, faults = link_faults.parse(spec.params["link_faults_json"])
    assert max_age == 2 * dt_ns and faults[0].start_ns == 15 * rate * dt_ns and faults[0].delay_ns == n * dt_ns
    link = Link(faults, seed, restamp)
    k0 = 15 * rate
    ages = []
    for k in range(k0 - 2, k0 + 6):
        link.take(k * dt_ns, msg(k * dt_ns))
        ages.append(link.age_ns // dt_ns)
    assert ages == [0, 0, 1, 2, 3, 3, 3, 3]
    assert 2 * dt_ns <= max_age < 3 * dt_ns  # (two held steps: not past it; three: past it)


def test_a_held_position_sample_is_not_taken_twice_by_the_estimator():
    """The position sensor samples every other exchange step (10 Hz of 20): blacked out for the one
    step after a sample, the estimator gets that valid sample again, held (not yet stale) - and
    must not fuse it a second time. Its every estimate is then the fault-free run's, bit for bit
    (the step it lost carried no sample anyway)."""
    topic = T.MEAS_POSITION.name
    clean = inprocess.run_graph(scenario.load(BASE, ["faults=[]", "duration_s=16"]))
    sent = inprocess.run_graph(
        scenario.load(
            BASE, [f"faults=[{{kind: topic_blackout, t_s: 15.05, duration_s: 0.05, topic: {topic}}}]", "duration_s=16"]
        )
    )
    valid = {stamp_ns(m.header.stamp): m.valid for m in clean[topic]}
    assert valid[15_000_000_000] and not valid[15_050_000_000]  # (a sample at 15.00 s, none at 15.05 s)
    est = {stamp_ns(m.header.stamp): m for m in sent[T.ESTIMATOR_STATE.name]}
    assert not est[15_050_000_000].measurement_used
    assert [str(m) for m in sent[T.ESTIMATOR_STATE.name]] == [str(m) for m in clean[T.ESTIMATOR_STATE.name]]


def test_a_node_whose_input_comes_fresh_again_restarts_from_a_fresh_controller():
    """The allocator (its PID integrates) with its estimates blacked out for steps 3 .. 5: stale
    from step 5 (older than two steps) it holds the pretension; fresh again at step 6 it starts
    from a fresh controller, as on activation - its setpoints from step 6 on are those of an
    allocator that never ran before step 6, not those of one that kept its integral from steps
    0 .. 4. (Without the restart they differ: the position error it integrated is 0.1 m.)"""
    from fakeio import fake_ros

    from hmr import launcher
    from hmr_runtime.memory import node_class
    from hmr_runtime.node import peer_params

    sc = scenario.load(REPO / "ros_ws" / "scenarios" / "line_tension_ideal_surge.yaml")
    specs, _ = launcher.graph_with_recorder(sc, __import__("pathlib").Path("bag"))
    spec = next(s for s in specs if s.name == "allocator")
    faults = json.dumps(
        {
            "max_age_ns": MAX_AGE_STEPS * DT,
            "seed": 1,
            "faults": [
                {"kind": "topic_blackout", "topic": T.ESTIMATOR_STATE.name, "index": 0, "start_ns": 3 * DT,
                 "end_ns": 6 * DT, "params": {}}
            ],
        }
    )  # fmt: skip

    def estimate(k):
        from hmr_msgs.msg import MotionEstimate

        m = MotionEstimate(position_m=0.1, velocity_m_s=0.0)
        m.header.stamp = to_stamp(k * DT)
        return m

    def setpoints(links, first):
        with fake_ros() as io:
            params = {**spec.params, "supervised": False, "dt_s": DT / 1e9, **peer_params({T.CLOCK.name: 0})}
            if links:
                params["link_faults_json"] = faults
            node = io.make(node_class(spec.module), params, name="allocator", arm=True)
            for k in range(first, 9):
                io.deliver(T.ESTIMATOR_STATE.name, estimate(k))
            assert node.active
            return {stamp_ns(m.header.stamp) // DT: list(m.tension_n) for m in io.sent[T.SETPOINTS.name]}

    faulted, fresh, kept = setpoints(True, 0), setpoints(False, 6), setpoints(False, 0)
    pretension = faulted[5]
    assert faulted[3] != pretension and all(t == pretension[0] for t in pretension)  # (held at step 5 only)
    assert [faulted[k] for k in (6, 7, 8)] == [fresh[k] for k in (6, 7, 8)]
    assert [kept[k] for k in (6, 7, 8)] != [fresh[k] for k in (6, 7, 8)]  # (the restart is what makes them equal)
