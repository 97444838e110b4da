"""Issue 10 item 1 over DDS: a hostile process on the run's ROS_DOMAIN_ID (tests/dds/forger.py)
publishes forged actuation messages stamped at the current step, another run's recorded messages
and this run's own messages again, for the whole run; and `hmr play --domain-id` loops the first
run's actuation topics into it. Every one is refused and counted, and the
run is bit-identical to the same run without the forger (every payload of every deterministic
topic; the MACs, keyed by each run's own secret, zeroed for the comparison).

Before authentication the same forger moved a valve fully open and held a clamp valve open after
the supervisor's latched fault (the issue's finding)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import HMR, REPO, stop_group
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message
from test_graph import payloads

from hmr_runtime import topics as T
from hmr_runtime.dds import DomainLease, ros_environment

pytestmark = pytest.mark.dds
FORGER = Path(__file__).with_name("forger.py")
ACTUATORS = ("front_1", "front_2", "aft_1", "aft_2")

CASES = {
    "line_tension": (
        "line_tension_surge_hydraulic.yaml",
        ("duration_s=20", "excitation.ramp_s=4", "summary.settle_after_s=10"),
        # receiver -> topics it must have refused forgeries on
        {
            "plant": [T.valve_state(a).name for a in ACTUATORS],
            "sensors": [T.PLANT_STATE.name],
            "valve_front_1": [T.valve_command("front_1").name],
            "actuator_front_1": [T.SETPOINTS.name],
            "recorder": [T.valve_state("front_1").name, T.valve_command("front_1").name, T.READY.name],
        },
    ),
    "clamping": (
        "clamping_base_5.yaml",
        # the case: forged commands after the supervisor's latched fault (at 15 s)
        (
            "duration_s=40",
            "excitation.ramp_s=10",
            "clamping.close_start_s=20",
            "clamping.close_end_s=30",
            "supervisor.fault_at_s=15",
            "summary.settle_after_s=31",
        ),
        {
            "plant": [T.clamp_command("pos").name, T.clamp_command("neg").name],
            "recorder": [T.clamp_command("pos").name],
        },
    ),
}


def free_domain() -> int:
    lease = DomainLease()
    d = lease.domain_id
    lease.release()
    return d


@pytest.mark.parametrize(
    "case",
    # (make test: one system; the other, the longest DDS test, with the studies - make test-all)
    [pytest.param(c, marks=pytest.mark.slow) if c == "line_tension" else c for c in sorted(CASES)],
)
def test_a_forger_on_the_run_s_domain_is_refused_and_leaves_the_run_bit_identical(runs, tmp_path, case):
    scenario_file, sets, must_refuse = CASES[case]
    rc, out, err, clean = runs.run(scenario_file, *sets, name="clean")
    assert rc == 0, err
    assert not (clean / ".hmr-auth-key").exists()  # the run's secret is gone with the run
    domain = free_domain()
    counts = tmp_path / "forger.json"
    forger = subprocess.Popen(
        [sys.executable, str(FORGER), str(domain), str(clean), str(counts)],
        env=ros_environment(domain),
        cwd=REPO,
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
    )
    # and `hmr play --domain-id` itself, looping the clean run's actuation topics into the run
    replayed = sorted(
        t for t in payloads(clean) if T.contract_for(t).publisher[0] in ("actuator", "valve", "clamp_valve")
    )
    player = subprocess.Popen(
        HMR
        + ["play", str(clean), "--domain-id", str(domain), "--no-clock", "--loop", "--rate", "1", "--topics"]
        + replayed,
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        rc, out, err, forged = runs.run(scenario_file, *sets, name="forged", extra=("--domain-id", str(domain)))
    finally:
        for proc in (forger, player):
            stop_group(proc)
    assert rc == 0, err
    sent = json.loads(counts.read_text())
    assert sent, forger.stderr.read()
    s = json.loads((forged / "summary.json").read_text())
    refused = s["recording"]["rejected_inputs"]
    for node, topics in must_refuse.items():
        for topic in topics:
            assert refused.get(node, {}).get(topic, 0) > 0, (node, topic, refused)
    assert "REJECTED" in out  # the summary says so
    assert json.loads((clean / "summary.json").read_text())["recording"]["rejected_inputs"] == {}
    # the stepper's reports of the forged run are its reports of the rejections, nothing else
    reports = [deserialize_message(d, DiagnosticStatus) for d in payloads(forged).pop(T.LOCKSTEP_FAULT.name)]
    assert reports and all(r.level == DiagnosticStatus.WARN and "rejected" in r.message for r in reports)
    # bit-identical: every payload of every other deterministic topic, in order - but for the two
    # topics of standard types no MAC can be on that the forger wrote to, which the bag records as
    # received: no node takes them (the sensors measure /sim/state, the clamp valves and the
    # recorder step on it)
    a, b = payloads(clean), payloads(forged)
    b.pop(T.LOCKSTEP_FAULT.name)
    for topic in (T.CLOCK.name, T.RELATIVE_MOTION.name):
        assert len(b[topic]) > len(a[topic])  # the forger's are there, recorded as received
        a.pop(topic), b.pop(topic)
    assert T.LOCKSTEP_FAULT.name not in a
    assert a.keys() == b.keys()
    for topic in a:
        assert a[topic] == b[topic], topic
