"""The HIL boundary's QoS (issue 11 item 6): a topic listed in qos.best_effort_topics is taken best
effort by its subscribers and the recorder, so a hardware driver's best-effort (sensor-data QoS)
writer matches them - as DDS matches a best-effort reader with any writer - while the simulator's
reliable writer still feeds them; a topic not listed keeps reliable readers, which a best-effort
writer does not match. Over loopback nothing is lost: the closed loop is bit for bit the one of
the reliable graph."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import rclpy
from conftest import wait_for
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hmr import inprocess, scenario, summary
from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment
from hmr_runtime.node import message_type

pytestmark = pytest.mark.dds
LISTED = [T.MEAS_POSITION.name, T.valve_state("front_1").name]
SENSOR_DATA = QoSProfile(  # (what rclpy's qos_profile_sensor_data offers)
    reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=5,
    durability=DurabilityPolicy.VOLATILE,
)  # fmt: skip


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
        wait_for(lambda: writers[T.MEAS_POSITION.name].get_subscription_count() >= 2, 120, "best-effort matches")
        wait_for(lambda: writers[LISTED[1]].get_subscription_count() >= 2, 60, "the valve state's readers")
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
