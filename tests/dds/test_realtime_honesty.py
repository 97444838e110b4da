"""Issue 10 item 8 over DDS: a real-time run that does not hold its deadlines, or whose recording
dropped messages, says so in its summary and exits 4 (the finding: at 100 Hz every valve command
late, |x| 3.8 m, and the run exited 0; at 500 Hz 7 % of /clock missing from the bag, silently).

The misses are made for sure, not hoped for from a slow machine: a node (or the recorder) is
paused (SIGSTOP) for longer than many steps of the run."""

from __future__ import annotations

import json
import subprocess

import pytest
from conftest import HMR, pause, wait_stepping
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.serialization import deserialize_message

from hmr import scenario
from hmr.recorder.bag import read_raw
from hmr_runtime import topics as T
from hmr_runtime.lockstep import values

pytestmark = pytest.mark.dds
DEADLINES_MISSED = 4


def test_a_real_time_run_whose_commands_come_late_says_so_and_exits_non_zero(runs):
    p, bag = runs.start(
        "line_tension_ideal_surge.yaml",
        "duration_s=12",
        "summary.settle_after_s=6",
        "excitation.ramp_s=2",
        extra=("--mode", "realtime"),
        name="late",
    )
    wait_stepping(p, bag)
    pause(bag, "allocator", 2.0)  # 40 steps at 20 Hz without a setpoint, so without a valve command
    out, err = p.communicate(timeout=300)
    assert p.returncode == DEADLINES_MISSED, err
    rt = json.loads((bag / "summary.json").read_text())["realtime"]
    assert not rt["held"] and rt["missed_steps"] > 0 and rt["late_inputs"] > 0
    assert rt["missed_fraction"] > rt["max_missed_fraction"]
    assert "real time not held" in err and "realtime.max_missed_fraction" in err
    assert "DEADLINES" in out  # the summary's line
    # and the latency says where (issue 11 item 3): the allocator and everything after it answered
    # 2 s late once; the plant's own measure, one clock, state published -> answer back
    lat = rt["latency_ms"]
    for node in ("allocator", "actuator_front_1", "valve_aft_2"):
        assert lat[node]["max"] > 1500 and lat[node]["over_deadline"] >= 20, (node, lat[node])
    # every step answered in the end (and the last one, published after the last deadline, if in time)
    assert rt["steps"] <= lat["allocator"]["n"] <= rt["steps"] + 1
    assert 4 * rt["steps"] <= rt["input_latency_ms"]["n"] <= 4 * (rt["steps"] + 1)
    assert rt["input_latency_ms"]["max"] > 1500
    assert "latency             state -> valve" in out
    # on /diagnostics, recorded: every node's own status and the plant's per-node latency
    diags = [deserialize_message(m.data, DiagnosticArray) for m in read_raw(bag, {T.DIAGNOSTICS.name})]
    names = {st.name for d in diags for st in d.status}
    nodes = {"plant", "sensors", "estimator", "allocator", "valve_front_1", "actuator_aft_2"}
    assert nodes <= names and {f"plant: latency of {n}" for n in nodes - {"plant"}} <= names
    worst = [st for d in diags for st in d.status if st.name == "plant: latency of allocator"]
    assert any(st.level == DiagnosticStatus.WARN for st in worst)  # the window with the pause
    # owing its answers for 0.5 s of the 2 s pause: the allocator is silent, and
    # the supervisor (item 4: every node's deadlines) fails safe on it, naming it
    assert any(values(st).get("state") == "silent" for st in worst)
    # and only what the pause silenced: the nodes upstream of the allocator answered throughout
    upstream = [
        st for d in diags for st in d.status if st.name in {f"plant: latency of {n}" for n in ("sensors", "estimator")}
    ]
    assert upstream and not [st.message for st in upstream if values(st).get("state") == "silent"]
    sup = [deserialize_message(m.data, DiagnosticArray) for m in read_raw(bag, {T.SUPERVISOR_STATUS.name})]
    failed = [d.status[0].message for d in sup if d.status[0].message.startswith("fail_safe")]
    assert failed and "node allocator silent: no answer for half a second" in failed[0], failed[:1]
    assert any(st.level == DiagnosticStatus.OK for st in worst)  # and those without
    # hmr report draws it (report_latency.png, from the bag's /diagnostics): the pause is one window
    # whose valve latency max is over 1.5 s, between windows within a step; the table says it too
    from hmr.report import latency_windows

    windows, missed = latency_windows(bag)
    v = windows["valve_front_1"]
    assert max(v["max"]) > 1500 and min(v["p50"]) < max(v["max"]) / 10  # (the pause stands out of its windows)
    # (the last status is up to a second old at the end: it has counted the pause's misses, maybe not
    # all.) The pause's: its steps until the valves' command streams go stale and they fail safe
    # (valves.stale_timeout_s: 10 steps at 20 Hz, less the watchdog's own period and the step in
    # flight) - a closed valve's late state is no miss. (Once
    # ">= 20", from 40 paused steps: measured, the pause gave 8 counted misses in one run (19 -> 27),
    # the rest were the start-up's; on CI's quiet machine 13 in all, and it failed.)
    sc = scenario.load(bag / "scenario.yaml")
    stale_steps = round(sc["valves.stale_timeout_s"] / sc.dt_s)
    assert stale_steps - 2 <= missed["missed"][-1] <= rt["missed_steps"]
    rc = subprocess.run([*HMR, "report", str(bag), "--no-reference"], capture_output=True, text=True, timeout=300)
    assert rc.returncode == 0, rc.stderr
    assert (bag / "report" / "report_latency.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "latency state -> valve" in rc.stdout


def test_a_real_time_recording_that_dropped_messages_says_what_and_why_and_exits_non_zero(runs):
    p, bag = runs.start(
        "standard_surge.yaml",
        "duration_s=8",
        "summary.settle_after_s=4",
        "excitation.ramp_s=1",
        "exchange_rate_hz=200",
        "realtime.max_missed_fraction=1",  # (only the recording is in question here)
        extra=("--mode", "realtime"),
        name="drop",
    )
    wait_stepping(p, bag)
    pause(bag, "recorder", 2.5)  # 500 steps: more than the publishers' history (DATA_QOS depth)
    out, err = p.communicate(timeout=300)
    assert p.returncode == DEADLINES_MISSED, err
    rec = json.loads((bag / "summary.json").read_text())["recording"]
    assert not rec["complete"] and rec["dropped"].get(T.CLOCK.name, 0) > 0
    assert "recording incomplete" in err and T.CLOCK.name in err and "history" in err


def test_the_clamp_supervisors_status_is_on_diagnostics_in_real_time(runs):
    """Issue 11 item 3: the clamp supervisor's status (/supervisor/status) is aggregated on
    /diagnostics in real time, beside the deadline statistics: OK, then ERROR from its fault on."""
    rc, out, err, bag = runs.run(
        "clamping_base_5.yaml",
        "duration_s=6",
        "summary.settle_after_s=3",
        "excitation.ramp_s=2",
        "clamping.close_start_s=1",
        "clamping.close_end_s=5",
        "supervisor.fault_at_s=3",
        "realtime.max_missed_fraction=1",  # (what is asked here is the status, not the deadlines)
        extra=("--mode", "realtime"),
    )
    assert rc == 0, err
    seen = [
        (d.header.stamp.sec + d.header.stamp.nanosec * 1e-9, st)
        for d in (deserialize_message(m.data, DiagnosticArray) for m in read_raw(bag, {T.DIAGNOSTICS.name}))
        for st in d.status
        if st.name == "clamp_supervisor"
    ]
    assert seen, "no clamp_supervisor status on /diagnostics"
    assert all(st.level == DiagnosticStatus.OK for t, st in seen if t < 3.0)
    assert any(st.level == DiagnosticStatus.OK for t, st in seen)
    late = [st for t, st in seen if t >= 3.0 + 0.05]
    assert late and all(st.level == DiagnosticStatus.ERROR and "injected" in st.message for st in late)
