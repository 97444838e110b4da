"""The standard system's supervisor (issue 11 item 4: a supervisor for every system;
control_nodes.standard_supervisor_node), and every supervisor's state on /diagnostics in lockstep.

The standard lines are passive: the supervisor watches the relative motion against 0.15 m, the
estimator's refusals, the position sensor's heartbeat and its input's age, and reports - its
FAIL_SAFE changes nothing in the run (asserted: the plant's trajectory bit for bit the fault's
own run without a supervisor's say)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCENARIOS, first_state, supervisor_states

from control_nodes.core.system_supervisor import (
    DEGRADED,
    FAIL_SAFE,
    NORMAL,
    StandardWatch,
    SystemSupervisor,
    motion_limits,
    standard_limits,
)
from hmr import inprocess, scenario
from hmr.graph import chain_depth, node_specs
from hmr_runtime import topics as T
from hmr_runtime.node import stamp_ns

SURGE = SCENARIOS / "standard_surge.yaml"
SHORT = ["duration_s=12", "summary.settle_after_s=6", "excitation.ramp_s=2"]


statuses, first = supervisor_states, first_state  # (conftest)


# --- the pure core -----------------------------------------------------------------------


def _watch(**kw) -> StandardWatch:
    limits, beats = standard_limits(**kw)
    return StandardWatch(SystemSupervisor(limits, beats, recover_s=1.0))


def test_the_core_warns_past_the_motion_limit_and_recovers_after_recover_s():
    w = _watch(motion_limit_m=0.15)
    assert w.step(0.0, (0.10, True, False)) == NORMAL
    assert w.step(0.1, (-0.16, True, False)) == DEGRADED  # (|x|: either side)
    assert "relative motion warning: 0.16 m above 0.15 m" in w.supervisor.reason
    assert w.step(0.2, (0.14, True, False)) == DEGRADED
    assert w.step(1.1, (0.14, True, False)) == DEGRADED  # clear for 0.9 s
    assert w.step(1.2, (0.14, True, False)) == NORMAL  # clear for 1.0 s
    assert w.supervisor.transitions[-1][:3] == (1.2, DEGRADED, NORMAL)


def test_the_core_counts_refusals_in_a_row_and_fails_safe_at_the_limit():
    w = _watch(refusals_in_a_row=5)
    states = [w.step(0.1 * k, (0.0, False, True)) for k in range(5)]
    assert states == [NORMAL, NORMAL, DEGRADED, DEGRADED, FAIL_SAFE]
    assert "estimator refusals fault: 5 above 4.5" in w.supervisor.reason
    assert w.step(0.6, (0.0, True, False)) == FAIL_SAFE  # latched
    w = _watch(refusals_in_a_row=5)  # a used sample resets the count; a step without a sample does not
    for k, est in enumerate([(0, False, True)] * 2 + [(0, False, False), (0, False, True), (0, True, False)] * 3):
        assert w.step(0.1 * k, est) != FAIL_SAFE


def test_the_core_fails_safe_when_the_position_sensor_is_silent_past_its_timeout():
    w = _watch(position_timeout_s=0.5)
    w.step(0.0, (0.0, True, False))
    for k in range(1, 11):  # estimates, but no sample in them
        assert w.step(0.05 * k, (0.0, False, False)) == NORMAL, k
    assert w.step(0.55, (0.0, False, False)) == FAIL_SAFE
    assert "position sensor: no position for 0.55 s" in w.supervisor.reason


def test_the_core_fails_safe_on_an_old_input_and_refuses_bad_settings():
    w = _watch(input_topics=(T.ESTIMATOR_STATE.name,), max_input_age_s=0.1)
    assert w.step(0.0, (0.0, True, False), {T.ESTIMATOR_STATE.name: 0.1}) == NORMAL
    assert w.step(0.05, (0.0, True, False), {T.ESTIMATOR_STATE.name: 0.15}) == FAIL_SAFE
    assert f"input {T.ESTIMATOR_STATE.name} age fault" in w.supervisor.reason
    w = _watch()
    assert w.step(0.0, (math.nan, True, False)) == FAIL_SAFE  # (a position that is not a number)
    with pytest.raises(ValueError, match="max_input_age_s"):
        standard_limits(input_topics=(T.ESTIMATOR_STATE.name,))
    with pytest.raises(ValueError, match="refusals_in_a_row"):
        motion_limits(refusals_in_a_row=2)
    with pytest.raises(ValueError, match="motion_limit_m"):
        motion_limits(motion_limit_m=0.0)


def test_a_reading_repeated_exactly_is_counted_and_frozen_repeats_of_it_fail_safe():
    w = _watch(position_frozen_repeats=2)
    est = (0.0, True, False)
    assert w.step(0.0, est, sample=(0.1, 0.0)) == NORMAL
    assert w.step(0.1, est, sample=(0.1, 0.0)) == NORMAL  # repeated once
    assert w.step(0.15, est, sample=None) == NORMAL  # (no sample: neither a repeat nor a new reading)
    assert w.step(0.2, est, sample=(0.1, 0.0)) == FAIL_SAFE  # twice
    assert w.supervisor.reason == "position sensor frozen: the same reading 3 times in a row"
    w = _watch(position_frozen_repeats=2)
    for k, x in enumerate([0.1, 0.1, 0.2, 0.2, 0.1, 0.1, math.nan, math.nan, math.nan]):  # (NaN never repeats)
        w.step(0.1 * k, est, sample=(x, 0.0))
        assert "frozen" not in w.supervisor.reason, k
    w = _watch(position_frozen_repeats=0)  # off
    for k in range(10):
        assert w.step(0.1 * k, est, sample=(0.1, 0.0)) == NORMAL
    with pytest.raises(ValueError, match="repeats must be >= 0"):
        standard_limits(position_frozen_repeats=-1)


# --- in the graph ------------------------------------------------------------------------


def test_the_standard_graph_has_its_supervisor_after_the_estimator():
    sc = scenario.load(SURGE, SHORT)
    specs = node_specs(sc)
    sup = next(s for s in specs if s.name == "supervisor")
    assert sup.module == "control_nodes.standard_supervisor_node" and sup.answer == T.SUPERVISOR_STATUS
    assert sup.subscribes == [T.MEAS_POSITION, T.ESTIMATOR_STATE] and sup.fail_safe_on_loss
    assert chain_depth(specs) == 4  # plant -> sensors -> estimator -> supervisor -> plant


@pytest.mark.parametrize("name", ["standard_surge.yaml", "standard_sway.yaml"])
def test_without_a_fault_it_warns_exactly_when_the_estimate_passes_015_m(name):
    """The standard system moves 0.3-0.4 m: the supervisor degrades at the first step whose
    estimate is past 0.15 m (the requirement; it never fails safe), and judges every step."""
    sc = scenario.load(SCENARIOS / name, SHORT)
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    dt_ns = round(sc.dt_s * 1e9)
    assert sorted(states) == [k * dt_ns for k in range(sc.n_steps + 1)]
    assert {s for s, _ in states.values()} == {NORMAL, DEGRADED}
    est = {stamp_ns(m.header.stamp): m.position_m for m in sent[T.ESTIMATOR_STATE.name]}
    past = min(ns for ns, x in est.items() if abs(x) > sc["supervisor.motion_limit_m"])
    assert first(states, DEGRADED) == past
    assert all(" relative motion warning: " in f" {msg}" for s, msg in states.values() if s == DEGRADED)


def test_a_lost_position_sensor_fails_safe_at_its_timeout_and_changes_nothing_in_the_run():
    clean = scenario.load(SURGE, SHORT)
    sc = scenario.load(SURGE, [*SHORT, "faults=[{kind: position_dropout, t_s: 5}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    dt_ns = round(sc.dt_s * 1e9)
    last = max(stamp_ns(m.header.stamp) for m in sent[T.MEAS_POSITION.name] if m.valid)
    failed = first(states, FAIL_SAFE)
    assert "position sensor" in states[failed][1]
    timeout_ns = round(sc["supervisor.position_timeout_s"] * 1e9)
    assert timeout_ns < failed - last <= timeout_ns + dt_ns  # the first step past the timeout
    assert all(s == FAIL_SAFE for ns, (s, _) in states.items() if ns >= failed)  # latched to the end
    assert len(states) == sc.n_steps + 1
    # reported, not acted on: no node takes its status, and the passive lines carry the cargo as
    # without the fault
    assert not [s.name for s in node_specs(sc) if T.SUPERVISOR_STATUS in s.subscribes]
    a, b = inprocess.run(clean), inprocess.run(sc)
    assert np.array_equal(a.x_m, b.x_m) and np.array_equal(a.v_m_s, b.v_m_s)
    action = {kv.key: kv.value for kv in sent[T.SUPERVISOR_STATUS.name][-1].status[0].values}["action"]
    assert "nothing to act on" in action
    print(
        f"\nstandard: position lost after {last / 1e9:.2f} s, supervisor FAIL_SAFE (reported) at {failed / 1e9:.2f} s"
    )


def test_position_outliers_refused_five_in_a_row_fail_safe_at_the_fifth():
    sc = scenario.load(
        SURGE, [*SHORT, "faults=[{kind: position_outliers, t_s: 5, magnitude_m: 0.5, probability: 1.0}]"]
    )
    sent = inprocess.run_graph(sc)
    refused = [stamp_ns(m.header.stamp) for m in sent[T.ESTIMATOR_STATE.name] if m.measurement_rejected]
    n = sc["estimator.gate_max_consecutive"]
    assert len(refused) >= n and refused[0] >= 5e9
    states = statuses(sent)
    assert first(states, FAIL_SAFE) == refused[n - 1]
    assert "estimator refusals fault" in states[refused[n - 1]][1]


# --- every supervisor's state on /diagnostics, lockstep ----------------------------------


@pytest.mark.parametrize(
    "name, extra",
    [
        ("standard_surge.yaml", ["faults=[{kind: position_dropout, t_s: 5}]"]),
        ("line_tension_ideal_surge.yaml", ["faults=[{kind: position_dropout, t_s: 5}]"]),
        ("clamping_base_5.yaml", ["supervisor.fault_at_s=5", "clamping.close_start_s=1", "clamping.close_end_s=4"]),
    ],
)
def test_every_supervisor_puts_its_state_on_diagnostics_on_each_change_and_each_sim_second(name, extra):
    """What a ROS diagnostics user reads (rqt_robot_monitor, an aggregator): the supervisor's
    status on /diagnostics at its first step, at the first step of each second of sim time and at
    every change of state - each the same status as /supervisor/status of that step; nothing else
    publishes /diagnostics in lockstep."""
    sc = scenario.load(SCENARIOS / name, [*SHORT, *extra])
    sent = inprocess.run_graph(sc)
    status = {stamp_ns(m.header.stamp): m.status for m in sent[T.SUPERVISOR_STATUS.name]}
    diag = {stamp_ns(m.header.stamp): m.status for m in sent[T.DIAGNOSTICS.name]}
    assert len(diag) == len(sent[T.DIAGNOSTICS.name])  # (one per step at most)
    states = statuses(sent)
    steps = sorted(states)
    changes = {b for a, b in zip(steps, steps[1:], strict=False) if states[a][0] != states[b][0]}
    seconds = {min(ns for ns in steps if ns // 10**9 == s) for s in {ns // 10**9 for ns in steps}}
    assert set(diag) == changes | seconds
    assert changes and FAIL_SAFE in {states[ns][0] for ns in changes}
    for ns, st in diag.items():
        assert list(st) == list(status[ns])


def test_a_frozen_position_sensor_fails_safe_one_sample_after_its_first_repeat():
    sc = scenario.load(SURGE, [*SHORT, "faults=[{kind: position_freeze, t_s: 5}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    sample_ns = round(sc.dt_s * 1e9) * round(sc["exchange_rate_hz"] / sc["sensors.position_rate_hz"])
    failed = first(states, FAIL_SAFE)
    assert failed == round(5e9) + (sc["supervisor.frozen_repeats"] - 1) * sample_ns
    assert "position sensor frozen" in states[failed][1]
