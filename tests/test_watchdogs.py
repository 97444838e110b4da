"""Issue 10 item 5 without DDS: the run's DDS lease outlasts its lockstep timeout, a fail-safe node
whose process has ended is lost at once while a paused one is not, and the owner's own step has a
budget (the DDS side: tests/dds/test_dds_watchdogs.py)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
import xml.etree.ElementTree as ET

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from fakeio import fake_ros
from rosgraph_msgs.msg import Clock
from test_lockstep import reports, setup

from hmr_runtime import topics as T
from hmr_runtime.dds import PROFILE, profile_with_lease
from hmr_runtime.lockstep import FAULT, values
from hmr_runtime.node import PeerProcesses, machine_and_pid_namespace, process_gone, process_start, to_stamp

NS = "{http://www.eprosima.com}"


def test_the_run_profile_s_lease_is_the_one_asked_for_and_the_rest_of_the_profile_is_kept(tmp_path):
    out = profile_with_lease(tmp_path / "fastdds.xml", 24.2)
    root = ET.parse(out).getroot()
    (disc,) = root.iter(f"{NS}discovery_config")
    assert disc.find(f"{NS}leaseDuration/{NS}sec").text == "25"  # rounded up: never shorter
    assert int(disc.find(f"{NS}leaseAnnouncement/{NS}sec").text) <= 25 // 3
    base = ET.parse(PROFILE).getroot()
    # everything else as in the shipped profile: same transports, same loopback locators
    strip = {"leaseDuration", "leaseAnnouncement"}

    def shape(el):
        return [(c.tag, (c.text or "").strip(), shape(c)) for c in el if c.tag.split("}")[1] not in strip]

    assert shape(root) == shape(base)


def ready_from_process(io, owner, name, pid, machine=None):
    owner.ready = True
    values = [
        KeyValue(key="host", value=socket.gethostname()),
        KeyValue(key="machine", value=machine_and_pid_namespace() if machine is None else machine),
        KeyValue(key="start", value=process_start(pid)),
    ]
    io.deliver(T.READY.name, DiagnosticStatus(name=name, hardware_id=str(pid), values=values))


def test_a_fail_safe_node_whose_process_ended_is_lost_at_once_and_a_paused_one_is_not():
    proc = subprocess.Popen(["sleep", "60"])
    try:
        with fake_ros() as io:
            owner, echoes, st = setup(io, fail_safe=(False, True), step_timeout_s=0.0, startup_timeout_s=5.0, dt_s=0.1)
            lost = []
            st.on_lost = lambda a: lost.append(a.node) or "its valve is closed"
            ready_from_process(io, owner, "echo0", 1)  # (pid 1 on this host: alive)
            ready_from_process(io, owner, "echo1", proc.pid)
            echoes[1].muted = True  # its publisher is still in the graph (DDS has not dropped it)
            os.kill(proc.pid, signal.SIGSTOP)  # paused: not lost, and the step times out as a fault
            assert not process_gone(proc.pid)
            owner.publish(T.CLOCK.name, Clock(clock=to_stamp(0)))
            assert st.wait_step(0, 0) == FAULT and lost == []
            proc.kill()  # ended (a zombie until reaped: ended all the same)
            deadline = time.monotonic() + 10
            while not process_gone(proc.pid) and time.monotonic() < deadline:
                time.sleep(0.01)
            st._next_process_check = 0.0
            assert st.wait_step(0, 0) is None and lost == ["echo1"]
            (w,) = [r for r in reports(io, T.LOCKSTEP_FAULT.name) if r.level == DiagnosticStatus.WARN]
            assert w.name == "echo1"
    finally:
        proc.kill()
        proc.wait()


def test_an_owner_step_over_its_budget_is_a_named_fault_and_steps_within_it_are_not():
    with fake_ros() as io:
        owner, _, st = setup(io, step_timeout_s=5.0, startup_timeout_s=5.0, dt_s=0.1, step_budget_s=0.05)
        owner.ready = True
        for n in ("echo0", "echo1"):
            io.deliver(T.READY.name, DiagnosticStatus(name=n))
        done = []

        def advance(k, t_ns):
            if k == 3:
                time.sleep(2.0)  # 40 budgets: interrupted by the watchdog
            done.append(k)

        code = st.run(6, False, lambda t: owner.publish(T.CLOCK.name, Clock(clock=to_stamp(t))), advance)
        assert code == FAULT and done == [0, 1, 2]
        (f,) = reports(io, T.LOCKSTEP_FAULT.name)
        assert f.name == "owner" and values(f)["step"] == "3"
        assert "budget of 0.05 s" in f.message and "lockstep.step_budget_s" in f.message
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no alarm left behind


def test_a_process_id_is_only_watched_where_it_names_the_process():
    """Another machine or pid namespace (a container with the same hostname) is not watched: its pid
    means nothing here; and a pid taken over by another process is an ended one."""
    proc = subprocess.Popen(["sleep", "60"])
    try:
        peers = PeerProcesses()
        for name, machine in (("here", None), ("elsewhere", "another-boot:4026531836")):
            values = [
                KeyValue(key="machine", value=machine_and_pid_namespace() if machine is None else machine),
                KeyValue(key="start", value=process_start(proc.pid)),
            ]
            peers.on_ready(DiagnosticStatus(name=name, hardware_id=str(proc.pid), values=values))
        assert set(peers.pids) == {"here"} and not peers.gone("here") and not peers.gone("elsewhere")
        assert process_gone(proc.pid, start="1")  # the same pid, started at another time: not that process
    finally:
        proc.kill()
        proc.wait()
    assert peers.gone("here")
