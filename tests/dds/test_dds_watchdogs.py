"""Issue 10 item 5 over DDS: pauses shorter than lockstep.timeout_s lose nothing, the plant's own
step has a budget, and no node outlives its launcher.

Each test reproduced its finding on the code before the fix (a node paused 8 s was dropped by its
5 s DDS lease; a plant that stopped answering its launcher's SIGTERM outlived it)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import HMR, REPO, pause, wait_for, wait_stepping
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message

from hmr import inprocess, scenario, summary
from hmr.recorder.bag import read_raw, topic_counts
from hmr_runtime import topics as T

pytestmark = pytest.mark.dds


def sim_time(bag: Path) -> float:
    """The plant's last progress line's sim time (0 before the first)."""
    log = bag / "logs" / "plant.log"
    lines = [line for line in log.read_text().splitlines() if line.startswith("PROGRESS")] if log.is_file() else []
    return float(lines[-1].split("t_s=")[1].split()[0]) if lines else 0.0


def reports(bag: Path) -> list[DiagnosticStatus]:
    return [deserialize_message(m.data, DiagnosticStatus) for m in read_raw(bag, {T.LOCKSTEP_FAULT.name})]


PAUSE_S = 8.0  # longer than the 5 s DDS lease of before, shorter than lockstep.timeout_s (20 s)


@pytest.mark.parametrize(
    "scenario_file, node, sets",
    [
        # a node of the chain (its loss is a fault), and a valve driver (its loss is a designed fail-safe)
        ("line_tension_ideal_surge.yaml", "allocator", ("duration_s=60", "summary.settle_after_s=30")),
        (
            "line_tension_surge_hydraulic.yaml",
            "valve_front_1",
            ("duration_s=16", "excitation.ramp_s=4", "summary.settle_after_s=10"),
        ),
    ],
)
def test_a_node_paused_for_less_than_the_lockstep_timeout_carries_on_with_nothing_lost(runs, scenario_file, node, sets):
    p, bag = runs.start(scenario_file, *sets, "lockstep.timeout_s=20", name="pause")
    wait_stepping(p, bag)
    pause(bag, node, PAUSE_S)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert "<sec>25</sec>" in (bag / "params" / "fastdds.xml").read_text()  # the run's lease: timeout + 5 s
    assert [r.message for r in reports(bag)] == []  # no fault, no fail-safe loss, no rejection
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]
    # nothing lost: the run is the run without the pause, bit for bit
    ref = inprocess.run(scenario.load(bag / "scenario.yaml"))
    x = summary.series(bag, T.RELATIVE_MOTION.name, {"x": lambda m: m.pose.pose.position.x})["x"]
    assert np.array_equal(x, ref.x_m)


def test_a_plant_step_over_its_budget_is_a_named_fault(runs):
    rc, out, err, bag = runs.run(
        "line_tension_ideal_surge.yaml", "duration_s=10", "summary.settle_after_s=5", "lockstep.step_budget_s=1e-6"
    )
    assert rc == 1, err
    assert "node plant faulted" in err and "lockstep.step_budget_s" in err, err
    last = json.loads((bag / "exit.json").read_text())  # (written whether or not the run was summarised)
    assert last["code"] == 1 and "lockstep.step_budget_s" in last["reason"] and last["fault"]["node"] == "plant"
    fault = json.loads((bag / "summary.json").read_text())["exit"]["fault"]
    assert fault["node"] == "plant" and "budget" in fault["reason"]
    (r,) = reports(bag)
    assert r.level == DiagnosticStatus.ERROR and "1e-06 s" in r.message


def alive(pid: int) -> bool:
    """Is pid a live process (not a zombie: an orphan is reaped by init)?"""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def test_every_node_dies_with_its_launcher_whatever_it_is_doing(runs):
    """SIGKILL the launcher (`hmr run`) mid-run with the plant, a valve node and the recorder
    stopped (SIGSTOP: they can take no signal but SIGKILL): every node process is gone within the
    bound, the bag's run lock with them, and the recording is readable to its last chunk."""
    p, bag = runs.start("line_tension_surge_hydraulic.yaml", "duration_s=600", name="orphans")
    wait_for(lambda: sim_time(bag) >= 4.0, 120, "the run to step 4 s (more than a chunk of sim time recorded)")
    pids = json.loads((bag / "pids.json").read_text())
    for name in ("plant", "valve_front_1", "recorder"):
        os.kill(pids[name], signal.SIGSTOP)
    launcher = p.pid
    os.kill(launcher, signal.SIGKILL)
    p.wait()
    wait_for(lambda: not any(alive(pid) for pid in pids.values()), 60, "every node to die with its launcher")
    rc = subprocess.run(HMR + ["bag", "recover", str(bag)], capture_output=True, text=True, cwd=REPO)
    assert rc.returncode == 0, rc.stderr  # (not refused as a live run's bag: the lock went with the nodes)
    assert topic_counts(bag)[T.CLOCK.name] > 0
    assert not (bag / ".hmr-auth-key").exists()  # the recovered bag does not keep the dead run's secret


def test_the_launchers_monitor_shuts_down_cleanly_while_reports_arrive():
    """The launcher's monitor node (hmr.monitor) once hung in rclpy's destroy_node for good after a
    run that faulted at step 0 (fresh clone, 2026-12-17: the launcher outlived its nodes by
    minutes). It now tears down in its spin thread, and close() is bounded; here it is opened and
    closed while a publisher floods it with reports, and must close cleanly every time."""
    import threading

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from hmr.monitor import RunMonitor
    from hmr_runtime.dds import DomainLease, ros_environment

    lease = DomainLease()
    ctx = rclpy.Context()
    saved = dict(os.environ)
    os.environ.update(ros_environment(lease.domain_id))
    try:
        rclpy.init(context=ctx, domain_id=lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("flood", context=ctx, start_parameter_services=False)
        pub = node.create_publisher(DiagnosticStatus, T.LOCKSTEP_PROGRESS.name, T.LATCHED_QOS)
        stop = threading.Event()

        def flood() -> None:
            while not stop.is_set():
                pub.publish(DiagnosticStatus(name="lockstep", message="running"))
                stop.wait(0.001)

        t = threading.Thread(target=flood)
        t.start()
        try:
            got = 0
            for _ in range(5):
                m = RunMonitor(lease.domain_id)
                wait_for(lambda m=m: bool(m.reports.qsize()), 30, "a report")
                got += m.reports.qsize()
                assert m.close(timeout_s=10.0), "the monitor did not shut down"
            assert got > 0
        finally:
            stop.set()
            t.join()
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        os.environ.clear()
        os.environ.update(saved)
        lease.release()
