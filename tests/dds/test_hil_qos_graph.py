"""The HIL boundary's QoS (issue 11 item 6): in real time the topics hardware drivers publish are
read best effort by default (qos.best_effort_topics: auto); a topic listed in qos.best_effort_topics
is taken best effort by its subscribers and the recorder, so a hardware driver's best-effort (sensor-data QoS)
writer matches them - as DDS matches a best-effort reader with any writer - while the simulator's
reliable writer still feeds them; a topic not listed keeps reliable readers, which a best-effort
writer does not match. Over loopback nothing is lost: the closed loop is bit for bit the one of
the reliable graph. And a `--param` override is what the running node computes with."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import rclpy
from conftest import SCENARIOS, wait_for
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hmr import inprocess, scenario, summary
from hmr.launcher import graph_with_recorder
from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment
from hmr_runtime.node import message_type

pytestmark = pytest.mark.dds
LISTED = [T.MEAS_POSITION.name, T.valve_state("front_1").name]
SENSOR_DATA = QoSProfile(  # (what rclpy's qos_profile_sensor_data offers)
    reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=5,
    durability=DurabilityPolicy.VOLATILE,
)  # fmt: skip


class Driver:
    """A stand-in for hardware drivers (labelled as one): best-effort writers (sensor-data QoS) on a
    run's domain that never write - they only match, or not."""

    def __init__(self, topics):
        self.lease = DomainLease()
        self.saved = dict(os.environ)
        os.environ.update(ros_environment(self.lease.domain_id))
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("hardware_driver_stand_in", context=self.ctx, start_parameter_services=False)
        self.writers = {
            t: self.node.create_publisher(message_type(T.contract_for(t).topic.type), t, SENSOR_DATA) for t in topics
        }
        self.domain_id = self.lease.domain_id
        self.lease.release()  # (the run takes this domain: same id, its own lease)

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        os.environ.clear()
        os.environ.update(self.saved)


def test_in_real_time_the_hil_boundary_accepts_a_best_effort_driver_by_default(runs):
    """qos.best_effort_topics: auto (the default): in --mode realtime every topic a hardware-driver
    stand-in publishes (the sensors, each valve driver's state) is read best effort by its
    subscribers and the recorder, with nothing to configure; a topic of the graph's own (the
    estimate) keeps reliable readers, which a best-effort writer does not match."""
    from hmr import graph

    boundary = [T.MEAS_POSITION.name, T.MEAS_TENSIONS.name, T.valve_state("front_1").name]
    d = Driver([*boundary, T.ESTIMATOR_STATE.name])
    try:
        sets = ("duration_s=12", "summary.settle_after_s=6", "excitation.ramp_s=2", "realtime.max_missed_fraction=1")
        p, bag = runs.start("line_tension_ideal_surge.yaml", *sets,
                            extra=("--mode", "realtime", "--domain-id", str(d.domain_id)))  # fmt: skip
        # every reader of each (the graph's, and the recorder), matched by the best-effort writer
        sc = scenario.load(SCENARIOS / "line_tension_ideal_surge.yaml", [*sets, "mode=realtime"])
        specs, _ = graph_with_recorder(sc, bag)
        for t in boundary:
            n = sum(1 for s in specs if any(x == t for x, _ in s.subscribes))
            assert n >= 3, (t, n)
            wait_for(lambda t=t, n=n: d.writers[t].get_subscription_count() >= n, 120, f"readers of {t}", p)
        assert d.writers[T.ESTIMATOR_STATE.name].get_subscription_count() == 0  # (reliable readers only)
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    finally:
        d.close()
    sc = scenario.load(bag / "scenario.yaml")
    assert sc["qos.best_effort_topics"] == "auto"
    assert set(boundary) <= set(graph.best_effort_topics(sc, graph.node_specs(sc)))
    assert json.loads((bag / "summary.json").read_text())["recording"]["complete"]


def test_a_param_override_is_what_the_running_node_computes_with(runs):
    """`hmr run --param allocator.kp_n_m=...` (item 6): the allocator's setpoints of the DDS run are
    bit for bit those of the in-process graph given the same override, and not those without it -
    the running node took the parameter, not only its file. (And item 9 end to end: the scenario
    pins its settle window at 160 of 200 s; `duration_s=8` alone runs and is summarised over the
    same fraction of the run.)"""
    from rclpy.serialization import deserialize_message

    from hmr.recorder.bag import read_raw

    sets = ("duration_s=8", "excitation.ramp_s=2")
    rc, out, err, bag = runs.run("line_tension_ideal_surge.yaml", *sets, extra=("--param", "allocator.kp_n_m=2.5e6"))
    assert rc == 0, err
    sc = scenario.load(bag / "scenario.yaml")
    full = scenario.load(SCENARIOS / "line_tension_ideal_surge.yaml")
    window = json.loads((bag / "summary.json").read_text())["settled_window_s"]
    assert window[0] == pytest.approx(8.0 * full["summary.settle_after_s"] / full["duration_s"]) and window[1] == 8.0
    typ = message_type(T.SETPOINTS.type)

    def tensions(msgs):
        return [list(m.tension_n) for m in msgs]

    graph = tensions(deserialize_message(m.data, typ) for m in read_raw(bag, {T.SETPOINTS.name}))
    assert graph == tensions(inprocess.run_graph(sc, ["allocator.kp_n_m=2.5e6"])[T.SETPOINTS.name])
    assert graph != tensions(inprocess.run_graph(sc)[T.SETPOINTS.name])


def test_listed_topics_accept_a_best_effort_driver_and_the_loop_is_unchanged(runs):
    lease = DomainLease()
    saved = dict(os.environ)
    os.environ.update(ros_environment(lease.domain_id))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("hardware_driver_stand_in", context=ctx, start_parameter_services=False)
    try:
        # a stand-in for hardware drivers: best-effort writers that never write (they only match)
        writers = {
            t: node.create_publisher(message_type(T.contract_for(t).topic.type), t, SENSOR_DATA)
            for t in [*LISTED, T.RELATIVE_MOTION.name]
        }
        sets = ("duration_s=30", "summary.settle_after_s=15", "excitation.ramp_s=2",
                "qos.best_effort_topics=[" + ", ".join(LISTED) + "]")  # fmt: skip
        lease.release()  # (the run takes this domain: same id, its own lease)
        p, bag = runs.start("line_tension_ideal_surge.yaml", *sets, extra=("--domain-id", str(lease.domain_id)))
        # the estimator and the recorder read the position; the plant and the recorder the valve state
        wait_for(lambda: writers[T.MEAS_POSITION.name].get_subscription_count() >= 2, 120, "best-effort matches", p)
        wait_for(lambda: writers[LISTED[1]].get_subscription_count() >= 2, 60, "the valve state's readers", p)
        assert writers[T.RELATIVE_MOTION.name].get_subscription_count() == 0  # not listed: reliable readers
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        assert writers[T.RELATIVE_MOTION.name].get_subscription_count() == 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        os.environ.clear()
        os.environ.update(saved)
    sc = scenario.load(bag / "scenario.yaml")
    assert sc["qos.best_effort_topics"] == LISTED
    rec = json.loads((bag / "summary.json").read_text())["recording"]
    assert rec["complete"], rec  # every message published is in the bag (the best-effort readers' too)
    y = summary.series(bag, T.RELATIVE_MOTION.name, {"x": lambda m: m.pose.pose.position.x})["x"]
    assert np.array_equal(y, inprocess.run(sc).x_m)  # the loop, bit for bit: nothing lost
