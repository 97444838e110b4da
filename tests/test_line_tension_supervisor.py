"""The line tension supervisor in the graph (issue 11 item 4; control_nodes.system_supervisor_node),
run in process: what it reports without a fault, and for a fault it is there for, the detection
time against its bound and the reaction - every valve closes and holds, the allocator holds the
pretension - with the run complete to its end."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import REPO, SCENARIOS, first_state, supervisor_states

from hmr import inprocess, scenario
from hmr_runtime import topics as T
from hmr_runtime.node import stamp_ns

sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

SURGE = SCENARIOS / "line_tension_ideal_surge.yaml"
SHORT = ["duration_s=8", "summary.settle_after_s=4", "excitation.ramp_s=2"]


statuses, first = supervisor_states, first_state  # (conftest)


def lee_loop_scenarios() -> list[str]:
    names = []
    for p in sorted(SCENARIOS.glob("*.yaml")):
        sc = scenario.load(p)
        if sc["system"] in ("line_tension", "line_tension_ideal") and not sc.tracking:
            names.append(p.name)
    return names


@pytest.mark.parametrize("name", lee_loop_scenarios())
def test_without_a_fault_no_shipped_lee_loop_fails_safe(name):
    """Every step judged; a fault-free run may degrade (the motion past 0.15 m, a line past its
    SWL, a piston near an end in the short run's hard start) - warnings, reported - never fails safe."""
    sc = scenario.load(SCENARIOS / name, digests.short_overrides(SCENARIOS / name))
    states = statuses(inprocess.run_graph(sc))
    assert sorted(states) == [k * round(sc.dt_s * 1e9) for k in range(sc.n_steps + 1)]
    assert {s for s, _ in states.values()} <= {"normal", "degraded"}, name
    for s, msg in states.values():
        if s == "degraded":
            for part in msg.split(": ", 1)[1].split("; "):
                assert " warning: " in part, part


def _reaction(sent, sc, t_fail_ns: int) -> None:
    """From the step after the fail-safe status: every valve reports its fail-safe, every setpoint
    is the pretension; the plant stepped to the end."""
    dt_ns = round(sc.dt_s * 1e9)
    for a in sc.actuator_ids:
        for m in sent[T.valve_state(a).name]:
            assert m.fail_safe == (stamp_ns(m.header.stamp) > t_fail_ns), (a, stamp_ns(m.header.stamp))
    pre = sc["allocator.min_tension_kn"] * 1e3
    for m in sent[T.SETPOINTS.name]:
        if stamp_ns(m.header.stamp) > t_fail_ns:
            assert list(m.tension_n) == [pre] * len(sc.actuator_ids)
        elif stamp_ns(m.header.stamp) == t_fail_ns:
            assert list(m.tension_n) != [pre] * len(sc.actuator_ids)  # (still the loop's at that step)
    assert len(sent[T.PLANT_STATE.name]) == sc.n_steps + 1
    assert stamp_ns(sent[T.PLANT_STATE.name][-1].header.stamp) == sc.n_steps * dt_ns
    assert t_fail_ns + dt_ns <= sc.n_steps * dt_ns


def test_a_stuck_valve_is_seen_within_its_persistence_and_every_valve_closes_and_holds():
    sc = scenario.load(SURGE, [*SHORT, "faults=[{kind: valve_stuck, t_s: 3, target: front_1}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    dt_ns = round(sc.dt_s * 1e9)
    seen = first(states, "degraded", "valve front_1")  # the opening leaves the model (its command moved)
    failed = first(states, "fail_safe")
    assert 3e9 <= seen and "valve front_1 fault" in states[failed][1]
    # fail-safe once the residual has lasted supervisor.valve_residual_s: within it and one step
    assert failed - seen <= round(sc["supervisor.valve_residual_s"] * 1e9) + dt_ns
    print(
        f"\nstuck valve at 3 s: seen {seen / 1e9 - 3:.2f} s later, fail-safe {failed / 1e9 - 3:.2f} s after the fault"
    )
    _reaction(sent, sc, failed)
    # closed and holding: every opening goes to 0 and every tension stops moving - the stuck one's
    # too: the plant closes a valve that reports its fail-safe (as an isolation valve would), the
    # stuck spool does not have to move for it
    tau = sc["valves.time_constant_s"]
    settled = failed + round(10 * tau * 1e9)
    late = [m for m in sent[T.ACTUATOR_STATES.name] if stamp_ns(m.header.stamp) >= settled]
    assert len(late) > 20
    for j, a in enumerate(sc.actuator_ids):
        tension = np.array([m.actuators[j].tension_n for m in late])
        assert max(abs(m.actuators[j].valve_opening) for m in late) < 1e-3, a
        assert np.ptp(tension) < 0.01 * sc["allocator.min_tension_kn"] * 1e3, a


def test_a_lost_position_sensor_fails_safe_at_its_timeout():
    sc = scenario.load(SURGE, [*SHORT, "faults=[{kind: position_dropout, t_s: 3}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    dt_ns = round(sc.dt_s * 1e9)
    samples = [stamp_ns(m.header.stamp) for m in sent[T.MEAS_POSITION.name] if m.valid]
    last = max(samples)
    assert last < 3e9
    failed = first(states, "fail_safe")
    assert "position sensor" in states[failed][1]
    timeout_ns = round(sc["supervisor.position_timeout_s"] * 1e9)
    assert timeout_ns < failed - last <= timeout_ns + dt_ns  # the first step past the timeout
    print(f"\nposition lost after {last / 1e9:.2f} s: fail-safe at {failed / 1e9:.2f} s")
    _reaction(sent, sc, failed)


def test_a_runaway_line_tension_fails_safe_and_the_swl_alone_degrades():
    """The load cell past line_fault_factor x SWL (here a bias on it: the supervisor reads what
    the cell says) fails safe; the SWL itself only degrades."""
    sc = scenario.load(
        SURGE,
        [*SHORT, "faults=[{kind: tension_bias, t_s: 3, duration_s: 1, target: aft_1, offset_kn: 4000}]",
         "supervisor.line_fault_factor=1.5"],
    )  # fmt: skip
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    failed = first(states, "fail_safe")
    assert failed == round(3e9) and "tension aft_1 fault" in states[failed][1]  # the step the cell reads it
    _reaction(sent, sc, failed)
    # The SWL alone only degrades. (When the bias ends the force loop, fed the biased reading, has
    # slackened the real line to ~0: one such reading is not a parted line - that monitor needs two.)
    sc = scenario.load(
        SURGE,
        [*SHORT, "faults=[{kind: tension_bias, t_s: 3, duration_s: 1, target: aft_1, offset_kn: 4000}]",
         "supervisor.line_fault_factor=10"],
    )  # fmt: skip
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    assert {s for s, _ in states.values()} == {"normal", "degraded"}
    assert "tension aft_1 warning" in states[round(3e9)][1]
    aft_1 = {
        stamp_ns(m.header.stamp): next(line.tension_n for line in m.lines if line.name == "aft_1")
        for m in sent[T.MEAS_TENSIONS.name]
    }
    assert aft_1[round(4e9)] < 25e3 < aft_1[round(4.05e9)]  # (one slack reading, below the threshold)


def test_position_samples_refused_five_in_a_row_fail_safe_at_the_fifth():
    """The estimator's gate refuses an outlier; five in a row (estimator.gate_max_consecutive) is a
    sensor that cannot be trusted, not an outlier: the supervisor fails safe at the fifth."""
    sc = scenario.load(
        SURGE,
        [*SHORT, "faults=[{kind: position_outliers, t_s: 3, magnitude_m: 0.5, probability: 1.0}]",
         "supervisor.position_residual_m=0"],  # (the refusals alone: the lines' cross-check would see it first)
    )  # fmt: skip
    sent = inprocess.run_graph(sc)
    refused = [stamp_ns(m.header.stamp) for m in sent[T.ESTIMATOR_STATE.name] if m.measurement_rejected]
    n = sc["estimator.gate_max_consecutive"]
    assert len(refused) >= n and refused[0] >= 3e9
    states = statuses(sent)
    failed = first(states, "fail_safe")
    assert failed == refused[n - 1] and "estimator refusals fault" in states[failed][1]
    assert first(states, "degraded", "estimator refusals warning") == refused[2]  # (3 in a row warn)
    _reaction(sent, sc, failed)


@pytest.mark.parametrize(
    "fault, name, period",
    [
        ("{kind: position_freeze, t_s: 3}", "position sensor frozen", "sample"),
        ("{kind: tension_freeze, t_s: 3, target: aft_1}", "load cell aft_1 frozen", "step"),
    ],
)
def test_a_frozen_sensor_fails_safe_once_its_reading_repeats_frozen_repeats_times(fault, name, period):
    """A frozen sensor (its last reading again and again, plausible: no other monitor sees it)
    gives the same float twice at its first sample in the fault, which a live sensor's noise never
    does: supervisor.frozen_repeats (2) repeats in a row fail safe, one sensor period later."""
    sc = scenario.load(SURGE, [*SHORT, f"faults=[{fault}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    dt_ns = round(sc.dt_s * 1e9)
    every = dt_ns * (round(sc["exchange_rate_hz"] / sc["sensors.position_rate_hz"]) if period == "sample" else 1)
    failed = first(states, "fail_safe")
    assert failed == round(3e9) + (sc["supervisor.frozen_repeats"] - 1) * every, failed
    assert (
        states[failed][1] == f"fail_safe: {name}: the same reading {sc['supervisor.frozen_repeats'] + 1} times in a row"
    )
    assert all(s == "normal" for ns, (s, _) in states.items() if ns < 3e9)
    _reaction(sent, sc, failed)


def test_a_noiseless_sensor_is_not_watched_for_freezing():
    """A noiseless stand-in repeats its reading in service: its frozen monitor is off."""
    from hmr.systems.line_tension_ideal import frozen_repeats

    sc = scenario.load(SURGE, [*SHORT, "sensors.tension_noise_kn=0"])
    assert frozen_repeats(sc) == {"position_frozen_repeats": 2, "load_cell_frozen_repeats": 0}
    sc = scenario.load(SURGE, [*SHORT, "sensors.position_noise_m=0", "supervisor.frozen_repeats=4"])
    assert frozen_repeats(sc) == {"position_frozen_repeats": 0, "load_cell_frozen_repeats": 4}


def test_a_drifting_position_sensor_is_seen_against_the_standard_lines_and_fails_safe():
    """The estimator takes a slow drift as the cargo's motion (its gate sees nothing); the standard
    lines' load cells give the position independently, and the sample leaves it: past
    supervisor.position_residual_m for three samples in a row, the supervisor fails safe."""
    rate = 0.05
    sc = scenario.load(SURGE, [*SHORT, f"faults=[{{kind: position_drift, t_s: 3, rate_m_s: {rate}}}]"])
    sent = inprocess.run_graph(sc)
    states = statuses(sent)
    failed = first(states, "fail_safe")
    assert "position against the lines fault" in states[failed][1]
    tol, sample = sc["supervisor.position_residual_m"], 1.0 / sc["sensors.position_rate_hz"]
    noise = 5 * sc["sensors.position_noise_m"]  # (the sample's noise; the lines' cells are ~10x finer)
    after = failed / 1e9 - 3.0
    assert (tol - noise) / rate + 2 * sample - 1e-9 <= after <= (tol + noise) / rate + 3 * sample + 1e-9, after
    assert not any(m.measurement_rejected for m in sent[T.ESTIMATOR_STATE.name])  # (the gate never saw it)
    assert all(s != "fail_safe" for ns, (s, _) in states.items() if ns < 3e9)
    _reaction(sent, sc, failed)
