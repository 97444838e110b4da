"""Every node's fire/answer rule with fake I/O (tests/fakeio.py: no DDS): the graph of a scenario,
each node its real class and callbacks, messages routed by topic (CDR round trip) in publish order,
the plant stepped by hand. Every node of the barrier answers each step exactly once, stamped with
the step; and the motion is bit for bit the in-process run's (hmr/inprocess.py: the same nodes on
the bus without CDR, stepped by the plant's own stepper), for every shipped scenario."""

import json
import sys

import numpy as np
import pytest
from conftest import REPO, SCENARIOS
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fakeio import fake_ros

from hmr import inprocess, launcher, scenario
from hmr_runtime import topics as T
from hmr_runtime.memory import node_class
from hmr_runtime.node import AUTH_PARAM, peer_params, stamp_ns, to_stamp

sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.yaml"))


def build(io, sc, tmp_path, key_file=None):
    specs, peers = launcher.graph_with_recorder(sc, tmp_path)
    nodes = {}
    for spec in specs:
        if spec.name != "recorder":  # the recorder writes bags: tested in test_recording.py and over DDS
            params = {**spec.params, **peer_params(peers[spec.name])}
            if key_file is not None:  # every message signed and checked (hmr_runtime.auth)
                params[AUTH_PARAM] = str(key_file)
            nodes[spec.name] = io.make(node_class(spec.module), params, name=spec.name)
    return specs, nodes


@pytest.mark.parametrize("name", SHIPPED)
def test_the_graph_with_fake_io_answers_every_step_and_equals_the_in_process_run(name, tmp_path):
    check_fake_graph(name, tmp_path, rng=None)


@pytest.mark.parametrize(
    "name", ["closed_loop_beyond_lee_pneumatic.yaml", "clamping_base_5.yaml", "line_tension_tracking_hydraulic.yaml"]
)
def test_in_any_delivery_order_the_graph_computes_the_same(name, tmp_path):
    """Messages of a round and each message's subscribers shuffled (seeded): DDS orders nothing across
    topics, and the two-input nodes key their inputs by stamp."""
    check_fake_graph(name, tmp_path, rng=np.random.default_rng(7))


def check_fake_graph(name, tmp_path, rng, key_file=None):
    sc = scenario.load(SCENARIOS / name, digests.short_overrides(SCENARIOS / name))
    with fake_ros() as io:
        specs, nodes = build(io, sc, tmp_path, key_file)
        plant = nodes["plant"]
        barrier = [a for a in plant.stepper.barrier if a.node != "recorder"]
        assert {a.node for a in barrier} == {s.name for s in specs if s.answer is not None and s.name != "plant"}
        dt_ns = int(round(sc.dt_s * 1e9))
        for k in range(sc.n_steps + 1):
            t_ns = k * dt_ns
            plant.stepper.now_ns = t_ns  # (as its run loop does before it publishes step k)
            plant.publish_state(t_ns)
            io.route(rng)
            late = [a.node for a in barrier if plant.stepper.answers.get(a.topic) != t_ns]
            assert not late, f"step {k}: no answer stamped {t_ns} ns from {late}"
            if k < sc.n_steps:
                assert plant._advance(k, t_ns) is None
        for a in barrier:  # one answer per step, no more
            assert len(io.sent[a.topic]) == sc.n_steps + 1, a.node
        assert not [log for log in io.logs if log[1] in ("error", "warning")], io.logs
        assert {n: node.rejected for n, node in nodes.items() if node.rejected} == {}
        axis = "y" if sc["axis"] == "sway" else "x"
        x = np.array([getattr(m.pose.pose.position, axis) for m in io.sent[T.RELATIVE_MOTION.name]])
        tensions = [[a.tension_n for a in m.actuators] for m in io.sent.get(T.ACTUATOR_STATES.name, [])]
        diameters = (
            [[m.control_valve_diameter_m for m in io.sent[T.clamp_command(side).name]] for side in ("pos", "neg")]
            if sc.system.has_damper_states
            else []
        )
    ref = inprocess.run(sc)
    assert np.array_equal(x, ref.x_m)
    if sc.actuator_ids:
        assert np.array_equal(np.array(tensions), ref.tensions_n)
    if diameters:  # the clamp valves' commands of steps 0 .. n-1 (the last step is not stepped)
        assert np.array_equal(np.array(diameters).T[:-1], ref.clamp_diameters_m[:-1])


def tick(t_ns: int):
    """The plant's state of step t_ns (the clamp valves' tick)."""
    from hmr_msgs.msg import PlantState

    m = PlantState()
    m.header.stamp = to_stamp(t_ns)
    return m


def status(t_ns: int, level: bytes) -> DiagnosticArray:
    out = DiagnosticArray(status=[DiagnosticStatus(level=level, name="clamp_supervisor", message="m")])
    out.header.stamp = to_stamp(t_ns)
    return out


def clamp_valve(io, side, tmp_path):
    """One clamp valve node of the clamping base case, alone on fake I/O (its start gate expects nothing)."""
    sc = scenario.load(SCENARIOS / "clamping_base_5.yaml")
    specs, _ = launcher.graph_with_recorder(sc, tmp_path)
    spec = next(s for s in specs if s.name == f"clamp_valve_{side}")
    return io.make(node_class(spec.module), {**spec.params, **peer_params({T.PLANT_STATE.name: 0})})


def test_a_clamp_valve_answers_once_both_inputs_of_a_step_are_in_and_a_fault_closes_it_for_good(tmp_path):
    with fake_ros() as io:
        valve = clamp_valve(io, "pos", tmp_path)
        topic = T.clamp_command("pos").name
        io.deliver(T.SUPERVISOR_STATUS.name, status(0, DiagnosticStatus.OK))
        assert topic not in io.sent  # the status alone: not yet
        io.deliver(T.PLANT_STATE.name, tick(0))
        (first,) = io.sent[topic]
        assert stamp_ns(first.header.stamp) == 0 and first.control_valve_diameter_m == 0.05 and not first.fail_safe
        io.deliver(T.PLANT_STATE.name, tick(20_000_000))  # the other order
        assert len(io.sent[topic]) == 1
        io.deliver(T.SUPERVISOR_STATUS.name, status(20_000_000, DiagnosticStatus.ERROR))
        second = io.sent[topic][1]
        assert stamp_ns(second.header.stamp) == 20_000_000 and second.control_valve_diameter_m == 0.0
        assert second.fail_safe and valve.core.fail_safe
        for k in (2, 3):  # latched: closed whatever the supervisor says next
            io.deliver(T.SUPERVISOR_STATUS.name, status(k * 20_000_000, DiagnosticStatus.OK))
            io.deliver(T.PLANT_STATE.name, tick(k * 20_000_000))
        assert [m.control_valve_diameter_m for m in io.sent[topic][2:]] == [0.0, 0.0]


def test_a_clamp_valve_whose_supervisor_is_gone_closes_and_answers_the_clock_alone(tmp_path):
    with fake_ros() as io:
        valve = clamp_valve(io, "neg", tmp_path)
        valve.ready = True
        topic = T.clamp_command("neg").name
        io.deliver(T.PLANT_STATE.name, tick(0))
        assert topic not in io.sent  # waits for the supervisor's status of the step
        io.peers[T.SUPERVISOR_STATUS.name] = 0  # its publisher left the graph
        io.fire_timers()
        (out,) = io.sent[topic]
        assert stamp_ns(out.header.stamp) == 0 and out.control_valve_diameter_m == 0.0 and out.fail_safe
        io.deliver(T.PLANT_STATE.name, tick(20_000_000))
        assert len(io.sent[topic]) == 2


def test_the_plant_closes_the_valve_of_a_lost_fail_safe_node(tmp_path):
    sc = scenario.load(SCENARIOS / "closed_loop_beyond_lee_hydraulic.yaml")
    with fake_ros() as io:
        _, nodes = build(io, sc, tmp_path)
        plant = nodes["plant"]
        plant.stepper.now_ns = 0
        plant.publish_state(0)
        io.route()
        assert plant._inputs(0) == [plant.openings[a][1] for a in plant.actuator_ids]
        (lost,) = [a for a in plant.stepper.barrier if a.node == "valve_front_1"]
        assert lost.fail_safe_on_loss and "closed" in plant._on_lost(lost)
        others = [plant.openings[a][1] for a in plant.actuator_ids[1:]]
        assert plant.actuator_ids[0] == "front_1" and plant._inputs(0) == [0.0, *others]


def test_the_in_process_run_names_the_node_that_does_not_answer(monkeypatch):
    """In memory a step that one spin does not complete never completes: the run stops at once with
    the stepper's fault (the node, its topic, the step), not a wall-clock timeout later."""
    from control_nodes.valve_node import ValveNode

    monkeypatch.setattr(ValveNode, "on_command", lambda self, msg: None)
    sc = scenario.load(SCENARIOS / "closed_loop_lee_hydraulic.yaml", ["duration_s=20", "summary.settle_after_s=10"])
    with pytest.raises(inprocess.InProcessFault, match=r"valve_front_1: no answer on /valves/front_1/state for step 0"):
        inprocess.run(sc)


# --- the plant enforces its safe states itself (issue 10 item 2) -----------------------------


def valve_state(aid, t_ns, opening, fail_safe=False):
    from hmr_msgs.msg import ValveState

    m = ValveState(valve_id=aid, command=opening, opening=opening, fail_safe=fail_safe)
    m.header.stamp = to_stamp(t_ns)
    return m


def clamp_command(side, t_ns, diameter, fail_safe=False):
    from hmr_msgs.msg import ClampCommand

    m = ClampCommand(side_id=side, control_valve_diameter_m=diameter, fail_safe=fail_safe)
    m.header.stamp = to_stamp(t_ns)
    return m


def stepped_plant(io, name, tmp_path):
    """The graph of a scenario on fake I/O, step 0 published and answered by every node."""
    sc = scenario.load(SCENARIOS / name)
    _, nodes = build(io, sc, tmp_path)
    plant = nodes["plant"]
    plant.stepper.now_ns = 0
    plant.publish_state(0)
    io.route()
    return plant


def test_the_plant_takes_a_valve_state_only_from_its_own_topic_and_counts_the_rest(tmp_path, monkeypatch):
    with fake_ros() as io:
        plant = stepped_plant(io, "closed_loop_beyond_lee_hydraulic.yaml", tmp_path)
        before = plant._inputs(0)
        topic = T.valve_state("front_1").name
        io.deliver(topic, valve_state("aft_1", 0, 0.9))  # another valve's id on front_1's topic
        io.deliver(topic, valve_state("front_1", 0, 7.0))  # beyond fully open
        io.deliver(topic, valve_state("front_1", 0, float("nan")))
        assert plant._inputs(0) == before
        assert plant.stepper.rejected == {topic: 3}
        monkeypatch.setenv("HMR_RUN_DIR", str(tmp_path))
        plant.write_stats()
        assert json.loads((tmp_path / "stats" / "plant.json").read_text())["rejected"] == {topic: 3}
        (warn,) = io.sent[T.LOCKSTEP_FAULT.name]  # the first rejection is reported, all are counted
        assert warn.level == DiagnosticStatus.WARN and topic in warn.message


def test_an_answer_stamped_for_a_step_that_has_not_happened_neither_counts_nor_applies(tmp_path):
    with fake_ros() as io:
        plant = stepped_plant(io, "closed_loop_beyond_lee_hydraulic.yaml", tmp_path)
        topic = T.valve_state("front_1").name
        future = 10**18
        io.deliver(topic, valve_state("front_1", future, 1.0))
        assert plant.stepper.answers[topic] == 0  # the barrier still waits for step 1 from the real valve
        assert plant.openings["front_1"][0] == 0 and plant.stepper.rejected == {topic: 1}


def test_a_valve_driver_s_fail_safe_is_latched_in_the_plant(tmp_path):
    with fake_ros() as io:
        plant = stepped_plant(io, "closed_loop_beyond_lee_hydraulic.yaml", tmp_path)
        topic = T.valve_state("front_1").name
        io.deliver(topic, valve_state("front_1", 0, 0.0, fail_safe=True))
        io.deliver(topic, valve_state("front_1", 0, 1.0))  # whatever arrives next
        assert plant._inputs(0)[0] == 0.0 and "front_1" in plant.closed


def test_a_clamp_side_closed_by_its_fail_safe_stays_closed_whatever_arrives(tmp_path):
    """The issue's finding: after the supervisor's latched fault a forged publisher held one side
    50 mm open for the rest of the run."""
    with fake_ros() as io:
        plant = stepped_plant(io, "clamping_base_5.yaml", tmp_path)
        topic = T.clamp_command("pos").name
        io.deliver(topic, clamp_command("pos", 0, 0.0, fail_safe=True))
        for d in (0.05, 0.05):
            io.deliver(topic, clamp_command("pos", 0, d))
        io.deliver(topic, clamp_command("neg", 0, 0.05))  # the other side's id on this side's topic
        assert plant._inputs(0)[0] == 0.0 and plant.stepper.rejected == {topic: 1}


def test_an_input_stamped_before_the_one_it_would_replace_is_refused(tmp_path):
    with fake_ros() as io:
        plant = stepped_plant(io, "closed_loop_beyond_lee_hydraulic.yaml", tmp_path)
        dt_ns = plant.dt_ns
        assert plant._advance(0, 0) is None
        plant.stepper.now_ns = dt_ns
        plant.publish_state(dt_ns)
        io.route()
        kept = plant.openings["front_1"]
        topic = T.valve_state("front_1").name
        io.deliver(topic, valve_state("front_1", 0, 1.0))  # an old step's stamp (a replay)
        assert plant.openings["front_1"] == kept and kept[0] == dt_ns and plant.stepper.rejected == {topic: 1}


def test_the_bus_logger_refuses_a_second_severity_at_one_call_site_as_rclpy_does():
    """rclpy raises when one call site logs at another severity than before (a node died of it over
    DDS - the supervisor's state changes - while its in-process run was fine); the bus does too."""
    from hmr_runtime.memory import MemoryBus, MemoryLogger

    bus = MemoryBus()
    log = MemoryLogger(bus, "n")

    def one_site(method):
        method("x")

    one_site(log.info)
    one_site(log.info)
    with pytest.raises(ValueError, match="severity cannot be changed"):
        one_site(log.error)
    log.error("y")  # (another site: fine)
    assert [lv for _, lv, _ in bus.logs] == ["info", "info", "error"]
