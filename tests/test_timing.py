"""Deadline statistics (hmr_runtime.timing) on given times: what /diagnostics and the summary say."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from hmr_runtime import topics as T
from hmr_runtime.timing import ChainTiming, NodeTiming, distribution_ms

VALVE, SENSORS, RECORDER = T.valve_state("a").name, T.MEAS_POSITION.name, T.RECORDER_PROGRESS.name


def values(st: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}


def test_distribution_is_p50_p99_max_in_ms_and_counts_what_is_over_the_deadline():
    s = [0.001 * i for i in range(1, 101)]  # 1 .. 100 ms
    d = distribution_ms(s, deadline_s=0.05)
    assert d["n"] == 100 and d["max"] == pytest.approx(100.0)
    assert d["p50"] == pytest.approx(float(np.percentile(np.array(s) * 1e3, 50)))
    assert d["p99"] == pytest.approx(float(np.percentile(np.array(s) * 1e3, 99)))
    assert d["over_deadline"] == 50  # 51 .. 100 ms
    assert distribution_ms([]) == {"n": 0}


def test_a_node_s_processing_runs_from_its_callback_to_its_output_and_its_period_between_outputs():
    t = NodeTiming(deadline_s=0.05)
    for k in range(10):
        t.callback_t0 = 1.0 + 0.05 * k
        t.output("/out", 1.0 + 0.05 * k + (0.002 if k != 7 else 0.08))  # one output 80 ms after its input
        t.callback_t0 = None
    t.output("/other", 5.0)  # outside a callback (a clock owner's state): period only, no processing
    st = t.status("valve_a")
    v = values(st)
    assert st.level == DiagnosticStatus.WARN and "1 outputs took longer than a step" in st.message
    assert v["processing_n"] == "10" and float(v["processing_max_ms"]) == pytest.approx(80.0)
    assert float(v["processing_p50_ms"]) == pytest.approx(2.0)
    intervals = np.diff([1.0 + 0.05 * k + (0.002 if k != 7 else 0.08) for k in range(10)])
    assert float(v["period_ms"]) == pytest.approx(intervals.mean() * 1e3, abs=1e-3)
    assert float(v["jitter_ms"]) == pytest.approx(intervals.std() * 1e3, abs=1e-3)
    # the next status covers only what came after this one; the run's stats cover everything
    assert values(t.status("valve_a"))["processing_n"] == "0"
    assert t.stats()["processing_ms"]["n"] == 10


def test_the_chain_latency_of_each_node_runs_from_the_state_published_to_its_answer_back():
    c = ChainTiming(0.05, {SENSORS: "sensors", VALVE: "valve_a", RECORDER: "recorder"}, {VALVE})
    for k in range(20):
        c.published(k, 10.0 + 0.05 * k)
        c.answered(SENSORS, k, 10.0 + 0.05 * k + 0.003)
        c.answered(VALVE, k, 10.0 + 0.05 * k + (0.030 if k != 5 else 0.5))
    c.answered(VALVE, 99, 20.0)  # a step never published: not a latency
    s = c.stats()
    assert s["latency_ms"]["sensors"]["max"] == pytest.approx(3.0) and s["latency_ms"]["recorder"] == {"n": 0}
    v = s["latency_ms"]["valve_a"]
    assert (v["n"], v["over_deadline"]) == (20, 1) and v["max"] == pytest.approx(500.0)
    assert s["input_latency_ms"] == v  # the plant's inputs: the valve only
    sts = {st.name: st for st in c.statuses("plant", lost={"recorder"})}
    assert sts["plant: latency of valve_a"].level == DiagnosticStatus.WARN
    assert sts["plant: latency of sensors"].level == DiagnosticStatus.OK
    assert sts["plant: latency of recorder"].level == DiagnosticStatus.ERROR
    assert values(sts["plant: latency of valve_a"])["topic"] == VALVE


def test_a_node_that_answers_nothing_is_silent_and_one_that_skips_steps_is_missing_them():
    """A node's latency status counts its answers against the steps that came due (published a
    step period before): a hung node has no latency to show, and must not read "answers within
    its step". Silent is judged on wall time from the step it owes: not a node whose answer to a
    step just published is in flight, nor one the owner itself kept waiting (a burst of steps after
    the owner stalled)."""
    c = ChainTiming(0.05, {SENSORS: "sensors", VALVE: "valve_a", RECORDER: "recorder"}, {VALVE})
    for k in range(20):
        c.published(k, 10.0 + 0.05 * k)
        c.answered(SENSORS, k, 10.0 + 0.05 * k + 0.003)
        if k % 4 != 3:  # (valve_a leaves 5 of 20 unanswered: 3, 7, 11, 15, 19)
            c.answered(VALVE, k, 10.0 + 0.05 * k + 0.01)
    now = 10.0 + 0.05 * 19 + 0.02  # (step 19 published 20 ms ago: not due yet)
    sts = {st.name: st for st in c.statuses("plant", lost=set(), now=now)}
    rec, valve, sensors = (sts[f"plant: latency of {n}"] for n in ("recorder", "valve_a", "sensors"))
    assert rec.level == DiagnosticStatus.ERROR and rec.message.startswith("silent: no answer for 0.97 s")
    assert valve.level == DiagnosticStatus.WARN and valve.message == "4 of 19 steps unanswered"
    assert values(valve)["unanswered"] == "4" and values(valve)["steps"] == "19"
    assert sensors.level == DiagnosticStatus.OK and values(sensors)["unanswered"] == "0"
    assert [values(s)["state"] for s in (rec, valve, sensors)] == ["silent", "late", "ok"]
    # the next status: step 19 came due - valve_a left it unanswered; the others answered it
    sts = {st.name: st for st in c.statuses("plant", lost=set(), now=now + 0.1)}
    assert sts["plant: latency of valve_a"].message == "1 of 1 steps unanswered"
    assert sts["plant: latency of sensors"].level == DiagnosticStatus.OK

    # the first status of a run, 20 ms after its first step (no answer yet): nobody is silent or late
    c = ChainTiming(0.01, {SENSORS: "sensors", VALVE: "valve_a"}, {VALVE})
    c.published(0, 5.0)
    assert {values(st)["state"] for st in c.statuses("plant", lost=set(), now=5.005)} == {"ok"}
    # the owner stalled 2 s, then published 30 steps in a burst just before a status: they are the
    # owner's lateness, not the nodes' - none owes an answer that long
    for k in range(1, 31):
        c.answered(SENSORS, k - 1, 5.0 + 0.001 * k)
        c.answered(VALVE, k - 1, 5.0 + 0.001 * k)
        c.published(k, 7.0 + 0.001 * k)
    states = {values(st)["state"] for st in c.statuses("plant", lost=set(), now=7.05)}
    assert "silent" not in states
    # each node owing step 30 (published at 7.030) for 0.57 s, none since: silent
    sts = {st.name: st for st in c.statuses("plant", lost=set(), now=7.6)}
    assert values(sts["plant: latency of valve_a"])["state"] == "silent"
    # a window without a step (the run has not started): nothing is missing
    c = ChainTiming(0.05, {SENSORS: "sensors"}, set())
    assert {st.level for st in c.statuses("plant", lost=set(), now=1.0)} == {DiagnosticStatus.OK}


def test_a_node_that_starts_owing_is_said_at_the_step_not_at_the_next_status():
    """Issue 11 item 5 (node_hang in real time): the owner publishes its statuses once a second;
    a node that comes to owe a due step (late), then owes it for the silent time (silent), is
    said at the step it happens (worse() true once for each), so the supervisors' detection does
    not wait up to a second on it. Timed as the owner's loop: step k's state out 2 ms after its
    nominal time (the owner's own step), the check just after step k's deadline. A status that said
    "late" for a slow answer alone (the node owing nothing) does not hide the hang that follows."""
    dt, out_s = 0.05, 0.002
    c = ChainTiming(dt, {SENSORS: "sensors", VALVE: "valve_a"}, {VALVE})
    said: list[tuple[int, str]] = []
    for k in range(40):
        t = 10.0 + dt * k
        c.published(k, t + out_s)
        c.answered(SENSORS, k, t + out_s + 0.003)
        if k < 10:  # valve_a hangs after answering step 9; its answer to step 3 is slow (70 ms)
            c.answered(VALVE, k, t + out_s + (0.07 if k == 3 else 0.01))
        now = t + dt + 0.0001  # (the owner's check, just after step k's deadline)
        if c.worse(now) or k % 20 == 5:  # (the once-a-second status: every 20 steps, at 5 and 25)
            st = {s.name: values(s)["state"] for s in c.statuses("plant", lost=set(), now=now)}
            said.append((k, st["plant: latency of valve_a"]))
    # step 10 is owed from its publication; at step 10's deadline that is 48 ms (not yet a step),
    # at step 11's 98 ms: late, said then; silent once owed for silent_after_s (0.5 s): at step 20's
    # check, said then - neither waits for the status at 25; nothing else is said in between
    assert said == [(5, "late"), (11, "late"), (20, "silent"), (25, "silent")], said
    assert not c.worse(10.0 + dt * 40)  # (silent said: nothing worse to say)
    # it answers again: the status says "late" (its window's misses), yet the next step it owes
    # is said again at once
    c.published(40, 12.0)
    c.answered(SENSORS, 40, 12.003)
    for k in range(41):
        c.answered(VALVE, k, 12.01)
    assert values(c.statuses("plant", lost=set(), now=12.02)[1])["state"] == "late"  # (the window's misses)
    c.published(41, 12.05)
    c.answered(SENSORS, 41, 12.053)
    assert not c.worse(12.06) and c.worse(12.05 + dt + 0.001)
