"""The node graph over DDS: every node its own process, lockstep, recording, faults.

These start real ROS 2 processes on a ROS_DOMAIN_ID of their own (loopback only)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import HMR, REPO, wait_for
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader

from hmr import graph, inprocess, rehearse, scenario, summary
from hmr.recorder.bag import read_raw, topic_counts
from hmr_runtime import topics as T
from hmr_runtime.lockstep import values
from hmr_runtime.node import message_type

pytestmark = pytest.mark.dds
SHORT_CONTROL = ("duration_s=20", "summary.settle_after_s=10", "excitation.ramp_s=10")
sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

# Topics whose payloads carry wall-clock or process facts by design (one rule: tools/digests.py).
deterministic = digests.deterministic


def payloads(bag):
    out: dict[str, list[bytes]] = {}
    for m in read_raw(bag):
        if deterministic(m.topic):
            out.setdefault(m.topic, []).append(digests.canonical(m.type, m.data))
    return out


def test_full_graph_lockstep_is_deterministic_complete_and_readable(runs):
    rc, out, err, bag1 = runs.run("line_tension_ideal_surge.yaml", *SHORT_CONTROL, name="a")
    assert rc == 0, err
    rc2, _, err2, bag2 = runs.run("line_tension_ideal_surge.yaml", *SHORT_CONTROL, name="b")
    assert rc2 == 0, err2
    s = json.loads((bag1 / "summary.json").read_text())

    # every node a separate OS process: one readiness announcement per node, each from its own pid
    ready = [
        deserialize_message(m.data, __import__("diagnostic_msgs.msg", fromlist=["DiagnosticStatus"]).DiagnosticStatus)
        for m in read_raw(bag1, {T.READY.name})
    ]
    names = {r.name for r in ready}
    assert names == {
        "plant",
        "sensors",
        "estimator",
        "allocator",
        "supervisor",  # (the line tension supervisor)
        "recorder",
        *{f"{k}_{a}" for k in ("actuator", "valve") for a in ("front_1", "front_2", "aft_1", "aft_2")},
    }
    pids = {r.hardware_id for r in ready}
    assert len(pids) == len(names) and str(os.getpid()) not in pids

    # nothing lost: per-topic counts in the bag equal what each publisher says it sent
    assert s["recording"]["complete"], s["recording"]
    sent: dict[str, int] = {}
    for f in (bag1 / "stats").glob("*.json"):
        for t, n in json.loads(f.read_text())["published"].items():
            sent[t] = sent.get(t, 0) + n
    counts = topic_counts(bag1)
    for t, n in sent.items():
        assert counts.get(t, 0) == n, t  # a topic never published (no fault: /hmr/lockstep/fault) has none
    assert sent[T.LOCKSTEP_FAULT.name] == 0 and sent[T.LOCKSTEP_PROGRESS.name] >= 2  # started, done
    steps = int(round(20 * 20)) + 1
    assert counts[T.CLOCK.name] == steps and counts[T.valve_state("aft_2").name] == steps

    # same scenario and seed: identical payloads on every deterministic topic
    p1, p2 = payloads(bag1), payloads(bag2)
    assert p1.keys() == p2.keys()
    for t in p1:
        assert p1[t] == p2[t], f"payloads differ on {t}"

    # and the DDS graph computes exactly what the same cores compute in one process
    sc = scenario.load(bag1 / "scenario.yaml")
    ref = inprocess.run(sc)
    x = summary.series(bag1, T.RELATIVE_MOTION.name, {"x": lambda m: m.pose.pose.position.x})["x"]
    assert np.array_equal(x, ref.x_m)

    # an independent reader opens the bag and decodes every message, our own types included
    n = 0
    with AnyReader([bag1]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    assert n == sum(counts.values())
    # and the schemas as the recorder wrote them into this bag (item 7): each passes the strict
    # ros2msg reader (every dependency named as its field refers to it, as Foxglove requires), and
    # mcap_ros2's decoder, built from those records alone, decodes every message
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from test_recording import strict_ros2msg_check

    (mcap_file,) = bag1.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        schemas = r.get_summary().schemas.values()
        assert schemas and {s.encoding for s in schemas} == {"ros2msg"}
        for s in schemas:
            strict_ros2msg_check(s.name, s.data.decode())
        assert sum(1 for _ in r.iter_decoded_messages()) == n


@pytest.mark.slow  # (a study: make test-all)
def test_standard_sway_base_case_through_the_graph(runs):
    rc, out, err, bag = runs.run("standard_sway.yaml", "duration_s=300", "summary.settle_after_s=180")
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["settled_amplitude_at_excitation_m"] == pytest.approx(s["closed_form_amplitude_m"], rel=0.01)
    assert s["closed_form_amplitude_m"] == pytest.approx(0.405, abs=1e-3)
    assert not s["within_limit"] and s["recording"]["complete"]
    assert "amplitude at w" in out and "0.405" in out


def lockstep_reports(bag, topic):
    """The stepper's reports (hmr_runtime.lockstep) on `topic`, as recorded."""
    return [deserialize_message(m.data, DiagnosticStatus) for m in read_raw(bag, {topic})]


def test_killed_node_is_named_and_bag_kept(runs):
    p, bag = runs.start("line_tension_ideal_surge.yaml", "duration_s=600", name="kill")
    wait_for(
        lambda: (bag / "logs" / "plant.log").is_file() and "PROGRESS" in (bag / "logs" / "plant.log").read_text(),
        120,
        "the run to step",
    )
    pid = json.loads((bag / "pids.json").read_text())["valve_front_2"]
    os.kill(pid, signal.SIGKILL)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1
    assert "valve_front_2" in err and "died" in err
    assert topic_counts(bag)[T.CLOCK.name] > 0  # the bag was finalised and is readable
    s = json.loads((bag / "summary.json").read_text())
    assert s["exit"]["fault"]["node"] == "valve_front_2"


def test_node_that_stops_answering_is_named_within_the_timeout(runs):
    p, bag = runs.start("line_tension_ideal_surge.yaml", "duration_s=600", "lockstep.timeout_s=3", name="stop")
    wait_for(
        lambda: (bag / "logs" / "plant.log").is_file() and "PROGRESS" in (bag / "logs" / "plant.log").read_text(),
        120,
        "the run to step",
    )
    pid = json.loads((bag / "pids.json").read_text())["allocator"]
    os.kill(pid, signal.SIGSTOP)
    try:
        out, err = p.communicate(timeout=120)
    finally:
        try:
            os.kill(pid, signal.SIGCONT)  # the launcher has normally killed it by now
        except ProcessLookupError:
            pass
    assert p.returncode == 1
    assert "allocator stopped answering" in err
    fault = json.loads((bag / "summary.json").read_text())["exit"]["fault"]
    assert fault["node"] == "allocator" and fault["topic"] == T.SETPOINTS.name
    # the stepper's fault report (the launcher's source) is in the bag too
    (report,) = lockstep_reports(bag, T.LOCKSTEP_FAULT.name)
    assert report.name == "allocator" and report.level == DiagnosticStatus.ERROR
    assert "no answer on " + T.SETPOINTS.name in report.message and not (bag / "fault.json").exists()


def test_realtime_mode_runs_on_the_wall_clock(runs):
    rc, out, err, bag = runs.run(
        "line_tension_ideal_surge.yaml",
        "duration_s=8",
        "summary.settle_after_s=4",
        "excitation.ramp_s=2",
        # (the pacing is in question here, not how many deadlines a loaded 2-core machine meets:
        # that is judged, and tested, in tests/dds/test_realtime_honesty.py)
        "realtime.max_missed_fraction=1",
        extra=("--mode", "realtime"),
    )
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["mode"] == "realtime" and s["recording"]["complete"]
    assert s["realtime"]["steps"] == 160 and s["realtime"]["held"]  # counted over every step of 8 s at 20 Hz
    # paced by the wall clock: the stepper's own real-time factor is 1 (lockstep runs this at 5-10x)
    last = lockstep_reports(bag, T.LOCKSTEP_PROGRESS.name)[-1]
    assert last.message == "done" and "misses" in values(last)
    assert float(values(last)["rtf"]) <= 1.02


def test_player_replays_a_bag(runs, tmp_path):
    rc, _, err, bag = runs.run(
        "standard_surge.yaml", "duration_s=4", "summary.settle_after_s=2", "excitation.ramp_s=1", name="src"
    )
    assert rc == 0, err
    from hmr_runtime.dds import DomainLease, ros_environment

    lease = DomainLease()
    env = ros_environment(lease.domain_id)
    listener = subprocess.Popen(
        [HMR[0], "-c", LISTENER], env=env, stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        play = subprocess.run(
            HMR
            + [
                "play",
                str(bag),
                "--rate",
                "4",
                "--domain-id",
                str(lease.domain_id),
                "--wait-for",
                T.RELATIVE_MOTION.name,
                "--delay",
                "2",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            cwd=REPO,
        )
        assert play.returncode == 0, play.stderr
        time.sleep(1.0)
        os.killpg(listener.pid, signal.SIGINT)
        out, _ = listener.communicate(timeout=30)
    finally:
        if listener.poll() is None:
            os.killpg(listener.pid, signal.SIGKILL)
        lease.release()
    got = int(out.strip().splitlines()[-1])
    assert got == topic_counts(bag)[T.RELATIVE_MOTION.name]


LISTENER = """
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from nav_msgs.msg import Odometry
from hmr_runtime import topics as T
from hmr_runtime.lockstep import values
rclpy.init()
n = rclpy.create_node('listener')
count = [0]
n.create_subscription(Odometry, T.RELATIVE_MOTION.name, lambda m: count.__setitem__(0, count[0] + 1),
                      QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000))
try:
    rclpy.spin(n)
except BaseException:
    pass
print(count[0], flush=True)
"""


def test_sockets_are_loopback_and_ctrl_c_stops_every_node_and_finalises_the_bag(runs):
    p, bag = runs.start("line_tension_ideal_surge.yaml", "duration_s=600", name="intr")
    wait_for(
        lambda: (bag / "logs" / "plant.log").is_file() and "PROGRESS" in (bag / "logs" / "plant.log").read_text(),
        120,
        "the run to step",
    )
    pids = json.loads((bag / "pids.json").read_text())
    # DDS stays on this host: every socket of every node is bound to a loopback address
    sockets = {name: inet_sockets(pid) for name, pid in pids.items()}
    assert all(sockets.values()), sockets  # each node has its sockets (the check sees them)
    for name, socks in sockets.items():
        for proto, addr in socks:
            assert addr.startswith("127.") or addr == "::1", f"{name}: {proto} socket bound to {addr}"
    os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does to the launcher's group
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "interrupted" in err
    for name, pid in pids.items():
        assert not os.path.exists(f"/proc/{pid}"), f"{name} still running"
    counts = topic_counts(bag)  # summary section present: the MCAP was finished
    assert counts[T.CLOCK.name] > 0
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]


def inet_sockets(pid: int) -> list[tuple[str, str]]:
    """(protocol, local IP) of every IPv4/IPv6 socket the process holds, from /proc (no tools needed)."""
    import ipaddress

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        with open(f"/proc/{pid}/net/{proto}") as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] not in inodes:
                    continue
                hexip = cols[1].split(":")[0]
                raw = bytes.fromhex(hexip)
                if len(raw) == 4:
                    ip = str(ipaddress.IPv4Address(raw[::-1]))
                else:
                    ip = str(ipaddress.IPv6Address(b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))))
                out.append((proto, ip))
    return out


def test_clamping_scenario_end_to_end_over_dds_and_a_supervisor_fault_closes_the_valves(runs):
    """The clamping plant, the supervisor and the two clamp valve nodes in lockstep, valves closing
    fast (10 -> 40 s) so the run is short; a supervisor fault injected at 25 s closes both sides at
    once. Bit-identical to the same cores in one process."""
    rc, out, err, bag = runs.run(
        "clamping_base_5.yaml",
        "duration_s=60",
        "clamping.close_start_s=10",
        "clamping.close_end_s=40",
        "supervisor.fault_at_s=25",
        "summary.settle_after_s=45",
        "excitation.ramp_s=10",
        name="clamp",
    )
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]
    assert s["clamping"]["final_valve_diameter_m"] == 0.0
    assert (
        s["clamping"]["supervisor_fault"]["t_s"] == 25.0 and "injected" in s["clamping"]["supervisor_fault"]["reason"]
    )
    assert s["settled_max_abs_m"] < 0.15
    # the clamp supervisor's state machine (issue 11 item 4): normal to the fault, then fail-safe (latched)
    sv = s["supervisor"]
    assert sv["fail_safe"]["t_s"] == 25.0 and sv["steps"]["fail_safe"] == round((60 - 25) * 20) + 1, sv
    sc = scenario.load(bag / "scenario.yaml")
    ref = inprocess.run(sc)
    y = summary.series(bag, T.RELATIVE_MOTION.name, {"y": lambda m: m.pose.pose.position.y})["y"]
    assert np.array_equal(y, ref.x_m)
    dm = summary.series(
        bag,
        T.DAMPER_STATES.name,
        {
            "f": lambda m: min(d.contact_force_n for d in m.dampers),
            "d": lambda m: max(d.control_valve_diameter_m for d in m.dampers),
        },
    )
    assert (dm["f"] >= 0).all()
    # the diameter a damper state reports is the one held over the step before it
    closing = (dm["t_s"] > 20.0) & (dm["t_s"] <= 25.0)
    assert closing.any() and (dm["d"][closing] > 0.02).all()  # still closing on schedule (0.025 m at 25 s)
    assert (dm["d"][dm["t_s"] > 25.0] == 0.0).all()  # closed from the fault on
    cmds = summary.series(bag, T.clamp_command("pos").name, {"fs": lambda m: float(m.fail_safe)})
    assert (cmds["fs"][cmds["t_s"] >= 25.0] == 1.0).all() and (cmds["fs"][cmds["t_s"] < 25.0] == 0.0).all()
    # hmr report on this bag: every figure written, the table says what the summary says
    rc = subprocess.run([*HMR, "report", str(bag)], capture_output=True, text=True, timeout=300)
    assert rc.returncode == 0, rc.stderr
    for name in ("envelope", "damper_characteristic", "damper_force", "pressures", "summary"):
        png = bag / "report" / f"report_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    assert "FAIL-SAFE at 25.00 s" in rc.stdout and f"{s['clamping']['peak_device_force_kn']:.0f} kN" in rc.stdout


def stepped_past(bag: Path, step: int) -> bool:
    """Has the plant of the run in `bag` reported a step beyond `step` (its log's PROGRESS lines)?"""
    log = bag / "logs" / "plant.log"
    if not log.is_file():
        return False
    steps = [int(w[5:]) for line in log.read_text().splitlines() for w in line.split() if w.startswith("step=")]
    return bool(steps) and max(steps) > step


def kill_mid_run(
    runs, scenario_file: str, node: str, *sets: str, name: str, after_step: int = 0
) -> tuple[Path, DiagnosticStatus]:
    """Start a run, SIGKILL `node` once the plant has stepped past `after_step`, and expect the run
    to go on to the end (a designed fail-safe); returns the bag and the stepper's report of the
    loss (WARN, in the bag)."""
    p, bag = runs.start(scenario_file, *sets, name=name)
    wait_for(lambda: stepped_past(bag, after_step), 120, f"the run to step past {after_step}")
    os.kill(json.loads((bag / "pids.json").read_text())[node], signal.SIGKILL)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert f"{node} died" in err
    (lost,) = [r for r in lockstep_reports(bag, T.LOCKSTEP_FAULT.name) if r.name == node]
    assert lost.level == DiagnosticStatus.WARN and "lost at step" in lost.message
    return bag, lost


def test_killed_clamp_valve_node_leaves_its_valves_closed_and_the_run_goes_on(runs):
    # (killed as soon as the plant steps: one side closed from step 1 once stalled the plant at
    # 31.4 s on the cavitation floor; fixed, tests/test_clamping_stall.py)
    bag, lost = kill_mid_run(
        runs,
        "clamping_base_5.yaml",
        "clamp_valve_pos",
        "duration_s=60",
        "clamping.close_start_s=40",
        "clamping.close_end_s=55",
        "summary.settle_after_s=56",
        "excitation.ramp_s=10",
        name="clampkill",
    )
    lost_step = int(values(lost)["step"])
    d = summary.series(
        bag,
        T.DAMPER_STATES.name,
        {
            "pos": lambda m: m.dampers[0].control_valve_diameter_m,
            "neg": lambda m: m.dampers[1].control_valve_diameter_m,
        },
    )
    after = d["t_s"] > (lost_step + 1) / 20.0
    assert (d["pos"][after] == 0.0).all()  # the lost side's valves closed and stayed closed
    during = after & (d["t_s"] < 40.0)
    assert during.any() and (d["neg"][during] == 0.05).all()  # the other side still follows its schedule


def test_killed_supervisor_closes_every_clamp_valve_and_the_run_goes_on(runs):
    bag, _ = kill_mid_run(
        runs,
        "clamping_base_5.yaml",
        "supervisor",
        "duration_s=60",
        "clamping.close_start_s=40",
        "clamping.close_end_s=55",
        "summary.settle_after_s=56",
        "excitation.ramp_s=10",
        name="supkill",
    )
    for side in ("pos", "neg"):
        assert "supervisor gone" in (bag / "logs" / f"clamp_valve_{side}.log").read_text()
    d = summary.series(bag, T.DAMPER_STATES.name, {"d": lambda m: max(x.control_valve_diameter_m for x in m.dampers)})
    closed = d["t_s"][(d["d"] == 0.0) & (d["t_s"] > 0.0)]  # (at t = 0 no command has been held yet)
    assert len(closed) and closed[0] < 40.0  # closed before the schedule would start closing
    assert (d["d"][d["t_s"] >= closed[0]] == 0.0).all()  # and stayed closed


def test_killed_line_tension_supervisor_closes_every_valve_holds_the_pretension_and_the_run_goes_on(runs):
    """Issue 11 item 4: the line tension supervisor lost (SIGKILL) - every valve closes and holds,
    the allocator holds the pretension, from the first step after the loss is seen; the run ends."""
    bag, lost = kill_mid_run(
        runs,
        "line_tension_ideal_surge.yaml",
        "supervisor",
        "duration_s=20",
        "summary.settle_after_s=10",
        "excitation.ramp_s=2",
        name="ltsupkill",
        after_step=40,
    )
    sc = scenario.load(bag / "scenario.yaml")
    lost_s = int(values(lost)["step"]) * sc.dt_s
    assert "supervisor gone" in (bag / "logs" / "allocator.log").read_text()
    firsts = []
    for a in sc.actuator_ids:
        assert "supervisor gone" in (bag / "logs" / f"valve_{a}.log").read_text()
        v = summary.series(bag, T.valve_state(a).name, {"f": lambda m: float(m.fail_safe)})
        tripped = v["t_s"][v["f"] == 1.0]
        assert len(tripped) and (v["f"][v["t_s"] >= tripped[0]] == 1.0).all(), a  # closed, and stayed
        firsts.append(tripped[0])
    s = json.loads((bag / "summary.json").read_text())
    assert s["supervisor"]["fail_safe"] is None  # (no fail-safe status before the kill: the loss did it)
    gone = s["supervisor"]["lost_at_s"]  # the first step without a status
    assert gone is not None and gone <= lost_s + sc.dt_s
    assert min(firsts) >= gone - 1e-9  # not before its statuses stopped
    pre = sc["allocator.min_tension_kn"] * 1e3
    sp = summary.series(bag, T.SETPOINTS.name, {"t": lambda m: max(abs(x - pre) for x in m.tension_n)})
    assert (sp["t"][sp["t_s"] > max(firsts)] == 0.0).all()  # the pretension, held
    assert s["recording"]["complete"] and s["steps"] == sc.n_steps + 1  # (steps 0..n: the run went on to its end)


@pytest.mark.slow  # (a study: make test-all)
def test_line_tension_four_physical_actuators_over_dds_equal_the_in_process_loop(runs):
    """Issue 4: the thesis's hydraulic cylinders in the plant, Lee's loop, four actuator and four
    valve nodes, in lockstep at 100 Hz: the bag's motion and tensions are bit-identical to the
    same cores run in one process; the summary carries the issue's key contract."""
    rc, out, err, bag = runs.run(
        "line_tension_surge_hydraulic.yaml",
        "duration_s=8",
        "excitation.ramp_s=4",
        "summary.settle_after_s=5",
        name="ltphys",
    )
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]
    sc = scenario.load(bag / "scenario.yaml")
    ref = inprocess.run(sc)
    x = summary.series(bag, T.RELATIVE_MOTION.name, {"x": lambda m: m.pose.pose.position.x})["x"]
    assert np.array_equal(x, ref.x_m)
    t = summary.series(bag, T.ACTUATOR_STATES.name, {"t": lambda m: m.actuators[0].tension_n})["t"]
    assert np.array_equal(t, ref.tensions_n[:, 0])
    keys = (
        "tension_error_rms_kn",
        "tension_error_max_kn",
        "piston_stroke_m",
        "peak_flow_m3_s",
        "mean_flow_m3_s",
        "peak_power_mw",
        "mean_power_mw",
        "min_supply_pressure_bar",
    )
    for a in sc.actuator_ids:
        assert all(k in s["actuators"][a] for k in keys)
    assert all(k in s["actuator_system"] for k in keys)
    assert s["actuator_system"]["peak_flow_m3_s"] > 0.0 and s["actuator_system"]["min_supply_pressure_bar"] == 300.0


def test_killed_valve_node_of_a_physical_actuator_leaves_its_valve_closed_and_the_run_goes_on(runs):
    bag, lost = kill_mid_run(
        runs,
        "line_tension_surge_hydraulic.yaml",
        "valve_front_1",
        "duration_s=20",
        "excitation.ramp_s=4",
        "summary.settle_after_s=15",
        name="valvekill",
    )
    lost_step = int(values(lost)["step"])
    st = summary.series(
        bag,
        T.ACTUATOR_STATES.name,
        {"o1": lambda m: m.actuators[0].valve_opening, "o2": lambda m: m.actuators[1].valve_opening},
    )
    after = st["t_s"] > (lost_step + 1) / 100.0
    assert after.any() and (st["o1"][after] == 0.0).all()  # closed and stayed closed
    assert (st["o2"][after] != 0.0).any()  # the others still work


@pytest.mark.slow  # (a study: make test-all)
@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_tension_tracking_through_the_graph_gives_the_study_s_answer(runs, medium):
    """Issue 4: the thesis-like actuator-1 demand through the DDS graph (tension demand node,
    actuator node, valve node, plant with the cargo moved) is bit-identical to the same cores in
    one process, and its summary gives exactly the tension-tracking study's numbers."""
    from hmr.studies.tension import TrackingCase, run

    rc, out, err, bag = runs.run(
        f"line_tension_tracking_{medium}.yaml", "duration_s=20", "summary.settle_after_s=10", name=f"track_{medium}"
    )
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]
    ref = inprocess.run(scenario.load(bag / "scenario.yaml"))
    t = summary.series(bag, T.ACTUATOR_STATES.name, {"t": lambda m: m.actuators[0].tension_n})["t"]
    assert np.array_equal(t, ref.tensions_n[:, 0])
    study = run(
        TrackingCase(medium=medium, demand="thesis", cargo_amplitude_m=0.3, duration_s=20.0, settle_s=10.0)
    ).metrics
    ours = s["actuators"]["front_1"]
    for key, value in study.items():
        assert ours[key] == value, key


BAG_DIGESTS = json.loads(digests.DIGESTS.read_text())["bags"]


@pytest.mark.parametrize("case", sorted(digests.BAG_CASES))
def test_graph_bag_is_bit_identical_to_its_recorded_digest_and_to_its_rehearsal(case, tmp_path, runs):
    """Behaviour is preserved through the graph too: one short run per system, every deterministic
    topic's payloads hashed in publish order (tools/digests.py --update-bags wrote them). And the
    bag rehearsed (`hmr rehearse`: the control stack alone, fed from the bag) gives back every
    output the control stack recorded, bit for bit."""
    digests.run_bag(case, tmp_path / case)
    now = digests.bag_digest(tmp_path / case)
    assert now == BAG_DIGESTS[case], sorted(
        t for t in set(now) | set(BAG_DIGESTS[case]) if now.get(t) != BAG_DIGESTS[case].get(t)
    )
    # and the DDS graph computes what the in-process run does, every result column bit for bit
    sc = scenario.load(tmp_path / case / "scenario.yaml")
    cols = inprocess.Columns(sc)
    for m in read_raw(tmp_path / case, set(cols.handlers)):
        cols.on(m.topic, deserialize_message(m.data, message_type(m.type)))
    got, ref = cols.result(), inprocess.run(sc)
    for k, a in ref.__dict__.items():
        assert np.array_equal(getattr(got, k), a, equal_nan=True), f"{case}: {k} differs between DDS and in-process"
    # rehearsed: the same control stack fed the bag's plant and sensor topics gives the same outputs
    rc, out, err, _, reh = runs.rehearse(tmp_path / case)
    assert rc == 0, out + err
    assert reh["outputs"]["identical"] and reh["fed"]["identical"], out
    assert reh["steps"] == sc.n_steps and reh["recording"]["complete"]
    stack = {s.name for s in graph.node_specs(sc)} - {"plant", "sensors"}
    assert reh["outputs"]["topics"].keys() == {
        t.name for s in graph.node_specs(sc) if s.name in stack for t in s.publishes if t not in rehearse.NOT_COMPARED
    }
    for t, c in reh["outputs"]["topics"].items():
        assert c["compared"] == c["recorded"] == c["new"] > 0, t
