"""Injected sensor faults (issue 11 item 5, the sensor part; sim_nodes/models/faults.py): the
scenario's `faults:` checked at the edge, each kind's effect on the position sensor inside its
window and nothing outside it, and through the graph (in process) what the estimator makes of it:
outliers refused by its innovation gate at the sample, a dropout predicted through."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import SCENARIOS
from diagnostic_msgs.msg import DiagnosticStatus

from hmr import inprocess, scenario
from hmr.graph import node_specs
from hmr.scenario import ScenarioError
from hmr_runtime import topics as T
from hmr_runtime.node import stamp_ns
from sim_nodes.models.faults import POSITION_KINDS, Fault, PositionFaults, faults_from_json
from sim_nodes.models.sensors import PositionSensor

SWAY = SCENARIOS / "standard_sway.yaml"


@pytest.mark.parametrize(
    "faults, message",
    [
        ("[{kind: position_typo, t_s: 1}]", r"faults\[0\].kind = 'position_typo': must be one of"),
        ("[{kind: position_bias, t_s: 1}]", r"faults\[0\] \(position_bias\): missing \['offset_m'\]"),
        ("[{kind: position_freeze, t_s: 1, offset_m: 1}]", r"unknown keys \['offset_m'\]"),
        ("[{kind: position_freeze, t_s: -1}]", r"faults\[0\].t_s = -1"),
        ("[{kind: position_freeze, t_s: 1, duration_s: 0}]", r"faults\[0\].duration_s = 0"),
        ("[{kind: position_outliers, t_s: 1, magnitude_m: 0.5, probability: 2}]", r"probability = 2"),
        ("[{kind: position_noise_burst, t_s: 1, sigma_m: -0.1}]", r"sigma_m = -0.1"),
        ("{kind: position_freeze}", r"faults = .*expected a list"),
        ("[{kind: [a], t_s: 1}]", r"faults\[0\].kind = \['a'\]: must be one of"),
        ("[{kind: position_freeze, t_s: 31}]", r"faults\[0\].t_s = 31.0: at or after the run's end"),
    ],
)
def test_a_bad_fault_is_refused_naming_it(faults, message):
    with pytest.raises(ScenarioError, match=message):
        scenario.load(SWAY, ["duration_s=30", "summary.settle_after_s=10", f"faults={faults}"])


def test_the_sensors_node_checks_its_faults_parameter_again():
    assert faults_from_json("") == [] and faults_from_json("[]") == []
    bad_ones = [
        ("{", "not JSON"),
        ('{"a": 1}', "a list"),
        ('[{"kind": "x"}]', "kind must be"),
        ('[{"kind": "position_bias", "start_s": 0, "end_s": 1, "params": {}}]', "offset_m"),
        ('[{"kind": "position_freeze", "start_s": 2, "end_s": 1, "params": {}}]', "start_s < end_s"),
        ('[{"kind": ["a"]}]', "kind must be"),
        ('[{"kind": "position_outliers", "start_s": 0, "end_s": null, "params": {"magnitude_m": 1, "probability": 7}}]',
         "probability = 7"),
        ('[{"kind": "position_noise_burst", "start_s": 0, "end_s": 1, "params": {"sigma_m": -1}}]', "sigma_m = -1"),
        ('[{"kind": "position_bias", "start_s": true, "end_s": 1, "params": {"offset_m": 1}}]', "start_s"),
    ]  # fmt: skip
    for bad, msg in bad_ones:
        with pytest.raises(ValueError, match=msg):
            faults_from_json(bad)


SENSOR = PositionSensor(0.002, 1, 0.0, 7)
S = 1_000_000_000


def F(kind, start_s, end_s, params=None, target=""):  # noqa: N802 - (a Fault in seconds)
    return Fault(kind, round(start_s * S), None if end_s is None else round(end_s * S), params or {}, target)


def stream(faults, steps=200, dt=0.1, sensor=SENSOR):
    """Samples of a sensor on y = sin(t) through the faults, step by step."""
    pf = PositionFaults(faults, seed=7)
    out = []
    for k in range(steps):
        t = k * dt
        out.append(pf.apply(k, round(t * S), sensor.sample(k, 0.0, math.sin(t))))
    return out


def test_each_kind_acts_inside_its_window_only():
    clean = stream([])
    window = range(50, 100)  # t = 5 .. 10 s
    for kind, names in POSITION_KINDS.items():
        params = {"offset_m": 0.3, "rate_m_s": 0.05, "sigma_m": 0.2, "magnitude_m": 0.5, "probability": 0.5}
        got = stream([F(kind, 5.0, 10.0, {n: params[n] for n in names})])
        for k in range(200):
            if k not in window:
                assert got[k] == clean[k], (kind, k)  # outside the window, exactly the sensor's
        inside = [got[k] for k in window]
        ref = [clean[k] for k in window]
        dy = np.array([g.y_m - r.y_m for g, r in zip(inside, ref, strict=True)])
        if kind == "position_dropout":
            assert not any(s.valid for s in inside)
        elif kind == "position_freeze":
            assert all(s == clean[49] for s in inside)  # the last sample before it, claimed valid
        elif kind == "position_bias":
            assert np.allclose(dy, 0.3, atol=1e-12)
        elif kind == "position_drift":
            assert np.allclose(dy, 0.05 * (np.arange(50, 100) * 0.1 - 5.0), atol=1e-12)
        elif kind == "position_noise_burst":
            assert 0.1 < dy.std() < 0.3
        elif kind == "position_outliers":
            jumps = np.abs(dy) > 1e-12
            assert 10 < jumps.sum() < 40 and np.allclose(np.abs(dy[jumps]), 0.5)
    assert stream([F("position_noise_burst", 5.0, 10.0, {"sigma_m": 0.2})]) == stream(
        [F("position_noise_burst", 5.0, 10.0, {"sigma_m": 0.2})]
    )  # seeded: the same run twice


def test_a_fault_acts_only_where_the_sensor_samples_and_a_freeze_holds_what_was_given():
    """(Review findings: a freeze once gave a valid sample on every exchange step of a sensor that
    samples every tenth, and held nothing when it started at 0 or under another fault.)"""
    slow = PositionSensor(0.002, 10, 0.0, 7)  # one sample in ten steps
    clean = stream([], sensor=slow)
    for kind in POSITION_KINDS:
        params = {"offset_m": 0.3, "rate_m_s": 0.05, "sigma_m": 0.2, "magnitude_m": 0.5, "probability": 0.5}
        got = stream([F(kind, 5.0, 10.0, {n: params[n] for n in POSITION_KINDS[kind]})], sensor=slow)
        assert [g.valid for g in got] <= [c.valid for c in clean] or kind == "position_dropout"
        assert sum(g.valid for g in got) <= sum(c.valid for c in clean), kind  # never more samples
    # a freeze from t = 0 holds its first sample; under an earlier bias it holds the biased one
    got = stream([F("position_freeze", 0.0, 5.0)], sensor=slow)
    assert len({(g.x_m, g.y_m) for g in got[:50] if g.valid}) == 1 and got[0].valid
    bias_then_freeze = [F("position_bias", 1.0, None, {"offset_m": 0.5}), F("position_freeze", 2.0, 3.0)]
    got = stream(bias_then_freeze, sensor=slow)
    held = {g.y_m for g in got[20:30] if g.valid}
    assert held == {got[10].y_m} and got[10].y_m == clean[10].y_m + 0.5  # the last sample given: biased


def _by_stamp(msgs):
    return {stamp_ns(m.header.stamp): m for m in msgs}


def test_through_the_graph_the_estimator_refuses_outliers_and_predicts_through_a_dropout():
    short = ["duration_s=30", "summary.settle_after_s=15", "excitation.ramp_s=5"]
    faults = (
        "faults=[{kind: position_outliers, t_s: 10, duration_s: 8, magnitude_m: 0.5, probability: 0.3},"
        " {kind: position_dropout, t_s: 22, duration_s: 3}]"
    )
    clean = inprocess.run_graph(scenario.load(SWAY, short))
    sent = inprocess.run_graph(scenario.load(SWAY, [*short, faults]))
    meas, meas0 = _by_stamp(sent[T.MEAS_POSITION.name]), _by_stamp(clean[T.MEAS_POSITION.name])
    est = _by_stamp(sent[T.ESTIMATOR_STATE.name])
    outliers, dropped = [], []
    for ns, m in meas.items():
        m0, t = meas0[ns], ns / 1e9
        if not (10.0 <= t < 18.0 or 22.0 <= t < 25.0):
            assert m.valid == m0.valid and m.y_m == m0.y_m  # outside both windows: the clean run's sample
        if m0.valid and m.valid and abs(m.y_m - m0.y_m) > 0.25:
            outliers.append(ns)
        if 22.0 <= t < 25.0 and m0.valid:
            dropped.append(ns)
            assert not m.valid
    assert len(outliers) > 5 and dropped
    # every outlier is refused at its own sample: detection with no delay (the NIS gate); (a run of
    # more than gate_max_consecutive would be taken as a real jump - none here, checked)
    assert all(est[ns].measurement_rejected and not est[ns].measurement_used for ns in outliers)
    assert not any(est[ns].measurement_used for ns in dropped)  # predicted through the dropout
    sc = scenario.load(SWAY, [*short, faults])
    assert json.loads(node_specs(sc)[1].params["faults_json"])[1]["end_s"] == 25.0


# --- valve faults (control_nodes/core/valve.py) -------------------------------------------------
SURGE = SCENARIOS / "line_tension_ideal_surge.yaml"


def test_a_valve_fault_names_a_valve_of_the_run():
    sc = scenario.load(SURGE, ["faults=[{kind: valve_stuck, t_s: 3, target: front_1}]"])
    assert sc["faults"] == [{"kind": "valve_stuck", "t_s": 3.0, "target": "front_1"}]
    with pytest.raises(ScenarioError, match=r"faults\[0\] \(valve_stuck\): missing \['target'\]"):
        scenario.load(SURGE, ["faults=[{kind: valve_stuck, t_s: 3}]"])
    with pytest.raises(ScenarioError, match=r"faults\[0\].target = 'front_9': not an actuator"):
        scenario.load(SURGE, ["faults=[{kind: valve_stuck, t_s: 3, target: front_9}]"])
    with pytest.raises(ScenarioError, match="standard: none"):
        scenario.load(SWAY, ["faults=[{kind: valve_stuck, t_s: 3, target: front_1}]"])
    with pytest.raises(ScenarioError, match=r"factor = 0.5: must be >= 1"):
        scenario.load(SURGE, ["faults=[{kind: valve_slow, t_s: 3, target: front_1, factor: 0.5}]"])
    with pytest.raises(ScenarioError, match=r"unknown keys \['target'\]"):
        scenario.load(SWAY, ["faults=[{kind: position_freeze, t_s: 3, target: front_1}]"])


def _valve(faults_json):
    from control_nodes.core.valve import ValveDriver, ValveFaults

    v, faults = ValveDriver(0.5), ValveFaults(faults_json)
    out = []
    for k in range(100):  # 5 s at 20 Hz, command 0.8 from the start, the fault from 2 s to 3 s
        t = k * 0.05
        v.set_command(0.8)
        out.append(v.advance(0.05, faults.state(round(t * S))))
    return np.array(out)


def _fj(kind, **params):
    return json.dumps([{"kind": kind, "start_s": 2.0, "end_s": 3.0, "params": params}])


def test_each_valve_fault_acts_on_the_spool_inside_its_window_only():
    clean = _valve("")
    w = slice(40, 60)  # 2 .. 3 s
    stuck = _valve(_fj("valve_stuck"))
    assert np.array_equal(stuck[:40], clean[:40]) and np.ptp(stuck[w]) == 0.0  # it does not move
    slow = _valve(_fj("valve_slow", factor=4.0))
    assert np.array_equal(slow[:40], clean[:40]) and (np.abs(0.8 - slow[w]) >= np.abs(0.8 - clean[w])).all()
    sat = _valve(_fj("valve_saturated", limit=0.3))
    assert np.array_equal(sat[:40], clean[:40]) and sat[-1] > 0.7  # (and back to its command after)
    assert (np.diff(sat[40:60]) < 0).all() and 0.3 < sat[
        59
    ] < 0.4  # down toward the limit with its lag (0.5 s), no snap
    assert sat[40] > 0.5  # (one step in: still near where it was)
    # a stuck valve does not close on a trip either (the fail-safe cannot move it)
    from control_nodes.core.valve import ValveDriver, ValveFaults

    v, f = ValveDriver(0.5, opening=0.6), ValveFaults(_fj("valve_stuck"))
    v.trip()
    assert v.advance(0.05, f.state(round(2.5 * S))) == 0.6 and v.advance(0.05, f.state(round(3.5 * S))) < 0.6
    bads = (_fj("valve_slow", factor=0.5), _fj("valve_slow", factor=1e15), _fj("valve_saturated", limit=2.0),
            _fj("valve_stuck", x=1.0), '[{"kind": ["valve_stuck"]}]')  # fmt: skip
    for bad in bads:
        with pytest.raises(ValueError):
            ValveFaults(bad)


def test_through_the_graph_a_stuck_valve_holds_its_opening_and_the_others_do_not():
    short = ["duration_s=8", "summary.settle_after_s=4", "excitation.ramp_s=2"]
    fault = "faults=[{kind: valve_stuck, t_s: 3, duration_s: 2, target: front_1}]"
    clean = inprocess.run_graph(scenario.load(SURGE, short))
    sent = inprocess.run_graph(scenario.load(SURGE, [*short, fault]))
    for vid in ("front_1", "aft_1"):
        topic = T.valve_state(vid).name
        got, ref = _by_stamp(sent[topic]), _by_stamp(clean[topic])
        before = [ns for ns in got if ns < 3e9]
        assert [got[ns].opening for ns in before] == [ref[ns].opening for ns in before]  # nothing before it
        inside = [got[ns].opening for ns in sorted(got) if 3e9 <= ns < 5e9]
        if vid == "front_1":
            assert len(set(inside)) == 1  # stuck: one opening for 2 s, whatever its commands
            cmds = [got[ns].command for ns in sorted(got) if 3e9 <= ns < 5e9]
            assert np.ptp(cmds) > 0.0  # (the loop kept commanding it, changing commands)
        else:
            assert len(set(inside)) > 10  # the others move on


# --- load-cell faults (sim_nodes/models/faults.py, TensionFaults) ------------------------------
def test_each_load_cell_fault_acts_on_its_target_inside_its_window_only():
    from sim_nodes.models.faults import TensionFaults

    names = ["standard_1", "front_1", "aft_1"]

    def run(*faults):
        tf = TensionFaults(list(faults), seed=3)
        return np.array(
            [tf.apply(k, round(k * 0.1 * S), names, np.array([1e6, 2e6 + 1e4 * k, 3e6])) for k in range(50)]
        )

    clean = np.array([[1e6, 2e6 + 1e4 * k, 3e6] for k in range(50)])
    for kind, params in (("tension_bias", {"offset_kn": 200.0}), ("tension_freeze", {}),
                         ("tension_noise_burst", {"sigma_kn": 50.0})):  # fmt: skip
        got = run(F(kind, 2.0, 3.0, params, "front_1"))
        outside = np.r_[0:20, 30:50]
        assert np.array_equal(got[outside], clean[outside]), kind
        assert np.array_equal(got[:, [0, 2]], clean[:, [0, 2]]), kind  # the other cells untouched
        inside = got[20:30, 1]
        if kind == "tension_bias":
            assert np.allclose(inside - clean[20:30, 1], 2e5)
        elif kind == "tension_freeze":
            assert (inside == clean[19, 1]).all()
        else:
            assert 10e3 < np.std(inside - clean[20:30, 1]) < 150e3
    assert np.array_equal(run(F("tension_bias", 2.0, 3.0, {"offset_kn": -5000.0}, "front_1"))[20:30, 1], np.zeros(10))
    # a freeze from 0 holds the first reading; after a bias, the biased reading it was given
    assert (run(F("tension_freeze", 0.0, 1.0, {}, "front_1"))[:10, 1] == 2e6).all()
    got = run(
        F("tension_bias", 1.0, None, {"offset_kn": 100.0}, "front_1"), F("tension_freeze", 2.0, 3.0, {}, "front_1")
    )
    assert (got[20:30, 1] == clean[19, 1] + 1e5).all()
    # the position and the tension noise bursts draw from streams of their own
    from sim_nodes.models.faults import PositionFaults as PF

    p = PF([F("position_noise_burst", 0.0, None, {"sigma_m": 1.0})], 3).apply(0, 0, SENSOR.sample(0, 0.0, 0.0))
    t = run(F("tension_noise_burst", 0.0, None, {"sigma_kn": 1.0}, "front_1"))[0, 1] - 2e6
    assert not math.isclose(p.y_m - SENSOR.sample(0, 0.0, 0.0).y_m, t / 1e3, rel_tol=1e-2)


def test_a_bias_and_a_noise_burst_act_on_the_cell_s_signal_before_the_end_of_its_range():
    """A slack line's cell signal is its noise, below 0; the reading is clamped at 0. A bias adds
    to the signal, as on a real cell: it reads the offset and the noise - not the offset exactly,
    step after step (which the supervisor would take for a frozen cell)."""
    from sim_nodes.models.faults import TensionFaults
    from sim_nodes.models.sensors import TensionSensor

    cell = TensionSensor(noise_n=1e3, seed=3)
    raw = np.array([cell.raw(k, [0.0, 0.0]) for k in range(20)])  # (two slack lines)
    assert (raw < 0).any() and np.array_equal(np.array([cell.sample(k, [0.0, 0.0]) for k in range(20)]),
                                              np.maximum(0.0, raw))  # fmt: skip
    tf = TensionFaults([F("tension_bias", 0.0, None, {"offset_kn": 100.0}, "front_1")], seed=3)
    got = np.array([tf.apply(k, round(k * 0.1 * S), ["front_1", "aft_1"], raw[k]) for k in range(20)])
    assert np.array_equal(got[:, 0], np.maximum(0.0, raw[:, 0] + 1e5)) and len(set(got[:, 0])) == 20
    assert np.array_equal(got[:, 1], np.maximum(0.0, raw[:, 1]))  # (the healthy cell: 0 where its signal is below)
    assert np.array_equal(TensionFaults([], seed=3).apply(0, 0, ["a"], np.array([-1.0])), [0.0])
    # a noise burst the same: its draw added to the signal, then the end of the range
    burst = F("tension_noise_burst", 0.0, None, {"sigma_kn": 5.0}, "front_1")
    got = np.array([TensionFaults([burst], seed=3).apply(k, round(k * 0.1 * S), ["front_1"], raw[k, :1])[0]
                    for k in range(20)])  # fmt: skip
    big = 1e9  # (a taut line: the draw itself, no clamp)
    draw = np.array([TensionFaults([burst], seed=3).apply(k, round(k * 0.1 * S), ["front_1"], np.array([big]))[0]
                     for k in range(20)]) - big  # fmt: skip
    assert draw.std() > 1e3  # (the burst draws: sigma 5 kN)
    assert np.allclose(got, np.maximum(0.0, raw[:, 0] + draw), rtol=0, atol=1e-6)
    assert 0 < (got > 0).sum() < 20  # (above 0 and clamped in turn)


def test_through_the_graph_a_biased_load_cell_makes_its_force_loop_pull_that_much_less():
    """The actuator's force loop closes on the measured tension: a load cell reading 200 kN high
    makes the real tension settle ~200 kN lower than the fault-free run's, on that actuator."""
    short = ["duration_s=8", "summary.settle_after_s=4", "excitation.ramp_s=2"]
    fault = "faults=[{kind: tension_bias, t_s: 3, duration_s: 4, target: front_1, offset_kn: 200}]"
    r0 = inprocess.run(scenario.load(SURGE, short))
    r1 = inprocess.run(scenario.load(SURGE, [*short, fault]))
    sc = scenario.load(SURGE, short)
    j = sc.actuator_ids.index("front_1")
    settled = (r0.t_s >= 5.0) & (r0.t_s < 7.0)  # (2 s into the fault: the loop has settled)
    before = r0.t_s < 3.0
    assert np.array_equal(r1.tensions_n[before], r0.tensions_n[before])
    err0 = r0.tensions_n[settled, j] - r0.setpoints_n[settled, j]
    err1 = r1.tensions_n[settled, j] - r1.setpoints_n[settled, j]
    assert np.mean(err1 - err0) == pytest.approx(-200e3, rel=0.15)


# --- the plant's own faults: a line that parts, a supply lost (sim_nodes/models/faults.py) ----------
HYDRAULIC = SCENARIOS / "line_tension_surge_hydraulic.yaml"
SHORT = ["duration_s=8", "summary.settle_after_s=4", "excitation.ramp_s=2"]


@pytest.mark.parametrize(
    "path, fault, message",
    [
        (SURGE, "{kind: line_break, t_s: 3}", r"faults\[0\] \(line_break\): missing \['target'\]"),
        (SURGE, "{kind: line_break, t_s: 3, target: front_9}", r"target = 'front_9': not an actuator"),
        (SURGE, "{kind: line_break, t_s: 3, duration_s: 1, target: front_1}", r"a parted line stays parted"),
        (SURGE, "{kind: supply_loss, t_s: 3, pressure_bar: 50}", r"\(supply_loss\): modelled on .*line_tension, not"),
        (HYDRAULIC, "{kind: supply_loss, t_s: 3, pressure_bar: -1}", r"pressure_bar = -1"),
        (HYDRAULIC, "{kind: supply_loss, t_s: 3}", r"missing \['pressure_bar'\]"),
        (SWAY, "{kind: line_break, t_s: 3, target: front_1}", r"modelled on"),
    ],
)
def test_a_plant_fault_the_system_does_not_model_or_that_is_malformed_is_refused_naming_it(path, fault, message):
    with pytest.raises(ScenarioError, match=message):
        scenario.load(path, [*SHORT, f"faults=[{fault}]"])


def test_a_lost_supply_is_refused_on_the_closed_nitrogen_loop_which_conserves_its_gas():
    """The bank isolated, the cylinders draw at pressure_bar from outside the loop: in the closed
    nitrogen loop (its gas conserved, tests/test_line_actuator.py) that gas would come from nowhere."""
    loop = ["actuators.medium=pneumatic", "bank.volume_m3=20", "bank.return_volume_m3=5"]
    fault = "faults=[{kind: supply_loss, t_s: 3, pressure_bar: 50}]"
    with pytest.raises(ScenarioError, match=r"faults\[0\] \(supply_loss\): not with the closed nitrogen loop"):
        scenario.load(HYDRAULIC, [*SHORT, *loop, fault])
    scenario.load(HYDRAULIC, [*SHORT, *loop[:2], fault])  # (a bank venting to the atmosphere: taken)


def test_the_plant_checks_its_faults_parameter_again():
    from sim_nodes.models.faults import PlantFaults

    ok = json.dumps([{"kind": "line_break", "start_s": 1.0, "end_s": None, "params": {}, "target": "front_1"}])
    assert PlantFaults.from_json(ok).broken(999_999_999) == [] and PlantFaults.from_json(ok).broken(10**9) == [
        "front_1"
    ]
    for bad, why in [
        ([{"kind": "line_break", "start_s": 1.0, "end_s": 2.0, "params": {}, "target": "a"}], "stays parted"),
        ([{"kind": "line_break", "start_s": 1.0, "end_s": None, "params": {}}], "take a target"),
        (
            [{"kind": "supply_loss", "start_s": 1.0, "end_s": None, "params": {"pressure_bar": 1e9}}],
            "out of its bounds",
        ),
        ([{"kind": "position_bias", "start_s": 1.0, "end_s": None, "params": {"offset_m": 1}}], "kind must be one of"),
    ]:
        with pytest.raises(ValueError, match=why):
            PlantFaults.from_json(json.dumps(bad))
    s = json.dumps([{"kind": "supply_loss", "start_s": 1.0, "end_s": 2.0, "params": {"pressure_bar": 50.0}}])
    f = PlantFaults.from_json(s)
    assert [f.supply_pa(t) for t in (0, 10**9, 2 * 10**9 - 1, 2 * 10**9)] == [None, 50e5, 50e5, None]


@pytest.mark.parametrize("path", [SURGE, HYDRAULIC], ids=["idealised", "cylinders"])
def test_through_the_graph_a_parted_line_carries_nothing_from_its_step_to_the_end_and_the_rest_is_unchanged(path):
    fault = "faults=[{kind: line_break, t_s: 3, target: front_1}]"
    r0 = inprocess.run(scenario.load(path, SHORT))
    r1 = inprocess.run(scenario.load(path, [*SHORT, fault]))
    j = scenario.load(path, SHORT).actuator_ids.index("front_1")
    before, after = r0.t_s < 3.0, r0.t_s > 3.0
    assert np.array_equal(r1.tensions_n[before], r0.tensions_n[before]) and np.array_equal(
        r1.x_m[before], r0.x_m[before]
    )
    assert np.all(r1.tensions_n[after, j] == 0.0)  # at every step, whatever its valve does
    assert np.all(r0.tensions_n[after, j] > 50e3)  # (the fault-free line was taut throughout)


def test_through_the_graph_a_lost_supply_is_what_the_cylinders_report_and_they_then_pull_less():
    fault = "faults=[{kind: supply_loss, t_s: 3, duration_s: 2, pressure_bar: 50}]"
    short = ["duration_s=6", "summary.settle_after_s=3", "excitation.ramp_s=2"]
    sent = inprocess.run_graph(scenario.load(HYDRAULIC, [*short, fault, "supervisor.supply_min_bar=10"]))
    supply = {
        stamp_ns(m.header.stamp): {a.supply_pressure_pa for a in m.actuators} for m in sent[T.ACTUATOR_STATES.name]
    }
    for ns, ps in supply.items():
        want = 50e5 if 3 * 10**9 < ns <= 5 * 10**9 else 300e5  # (the state after the step from t_s)
        assert ps == {want}, (ns / 1e9, ps)


def test_through_the_graph_a_lost_supply_line_from_a_pressure_bank_is_what_the_cylinders_report():
    fault = "faults=[{kind: supply_loss, t_s: 3, duration_s: 2, pressure_bar: 50}]"
    short = ["duration_s=6", "summary.settle_after_s=3", "excitation.ramp_s=2", "bank.volume_m3=20"]
    sent = inprocess.run_graph(scenario.load(HYDRAULIC, [*short, fault, "supervisor.supply_min_bar=10"]))
    for m in sent[T.ACTUATOR_STATES.name]:
        ns, ps = stamp_ns(m.header.stamp), {a.supply_pressure_pa for a in m.actuators}
        if 3 * 10**9 < ns <= 5 * 10**9:
            assert ps == {50e5}, (ns / 1e9, ps)
        else:  # (the bank's own pressure: isolated over the fault, it gave nothing then)
            (p,) = ps
            assert 250e5 < p <= 303e5, (ns / 1e9, ps)


# --- a node's process: crash, hang (hmr_runtime.node_faults; through the graph: tests/dds/test_node_faults_graph.py)
@pytest.mark.parametrize(
    "fault, message",
    [
        ("{kind: node_crash, t_s: 3}", r"faults\[0\] \(node_crash\): missing \['target'\]"),
        (
            "{kind: node_crash, t_s: 3, target: plant}",
            r"target = 'plant': not a node of this run's graph but the plant",
        ),
        ("{kind: node_hang, t_s: 3, target: valve_front_9}", r"target = 'valve_front_9': not a node"),
        ("{kind: node_hang, t_s: 3, duration_s: 1, target: allocator}", r"lasts to the end of the run"),
    ],
)
def test_a_node_fault_names_a_node_of_the_graph_or_is_refused(fault, message):
    with pytest.raises(ScenarioError, match=message):
        scenario.load(SURGE, [*SHORT, f"faults=[{fault}]"])


def test_a_node_fault_goes_to_its_node_alone_and_an_in_process_run_refuses_it():
    sc = scenario.load(SURGE, [*SHORT, "faults=[{kind: node_crash, t_s: 3, target: allocator}]"])
    given = {s.name: s.params.get("node_faults_json") for s in node_specs(sc)}
    assert json.loads(given.pop("allocator")) == [{"kind": "node_crash", "start_s": 3.0, "end_s": None}]
    assert set(given.values()) == {None}
    with pytest.raises(ScenarioError, match=r"node_crash act on a node's process: through the DDS graph"):
        inprocess.run(sc)


def test_a_node_checks_its_node_faults_parameter_again():
    from hmr_runtime import node_faults as nf

    assert nf.parse("") == [] and nf.due(nf.parse('[{"kind": "node_hang", "start_s": 2}]'), 1_999_999_999) is None
    assert nf.due(nf.parse('[{"kind": "node_hang", "start_s": 2}]'), 2_000_000_000).kind == "node_hang"
    for bad, why in [
        ("{}", "expected a list"),
        ('[{"kind": "node_explode", "start_s": 1}]', "kind must be one of"),
        ('[{"kind": "node_crash", "start_s": -1}]', "start_s >= 0"),
        ('[{"kind": "node_crash", "start_s": 1, "end_s": 2}]', "no end_s"),
        ('[{"kind": "node_crash", "start_s": 1, "params": {"x": 1}}]', "takes no parameters"),
        ("[", "not JSON"),
    ]:
        with pytest.raises(ValueError, match=why):
            nf.parse(bad)


# --- the ground truth in the bag: /sim/faults (the plant; sim_nodes.models.faults.Marker) ----------
def test_the_plant_marks_every_injected_fault_at_the_first_step_and_at_each_change_whatever_node_applies_it():
    """A HIL engineer reads a bag against what was injected: the plant publishes every fault of the
    list (a sensor's, a valve's, the plant's, a topic's) with its window - at the first step and at
    each step the active set changes, each ERROR exactly while its window holds the step. A run
    without faults has no such topic."""
    faults = (
        "faults=[{kind: position_bias, t_s: 2, duration_s: 1, offset_m: 0.01},"
        " {kind: valve_slow, t_s: 2.5, duration_s: 2, target: front_1, factor: 2},"
        " {kind: topic_blackout, t_s: 4, duration_s: 0.5, topic: " + T.ESTIMATOR_STATE.name + "},"
        " {kind: line_break, t_s: 5, target: aft_1}]"
    )
    sc = scenario.load(SURGE, [*SHORT, faults])
    sent = inprocess.run_graph(sc)
    marks = {stamp_ns(m.header.stamp): m for m in sent[T.FAULT_MARKERS.name]}
    windows = [(2.0, 3.0), (2.5, 4.5), (4.0, 4.5), (5.0, None)]
    edges = sorted({0.0} | {t for w in windows for t in w if t is not None})
    assert sorted(marks) == [round(t * 1e9) for t in edges]
    for ns, m in marks.items():
        t = ns / 1e9
        assert [s.name for s in m.status] == [
            "fault 0: position_bias",
            "fault 1: valve_slow",
            "fault 2: topic_blackout",
            "fault 3: line_break",
        ]
        assert [s.hardware_id for s in m.status] == ["position sensor", "front_1", T.ESTIMATOR_STATE.name, "aft_1"]
        for s, (a, b) in zip(m.status, windows, strict=True):
            on = a <= t and (b is None or t < b)
            assert (s.level == DiagnosticStatus.ERROR) == on and s.message == (
                "injected" if on else "not yet" if t < a else "over"
            ), (t, s)
            values = {v.key: v.value for v in s.values}
            assert float(values["start_s"]) == a and values["end_s"] == ("end of run" if b is None else f"{b:.9f}")
    assert {v.key: v.value for v in marks[0].status[1].values}["factor"] == "2.0"
    assert T.FAULT_MARKERS.name not in inprocess.run_graph(scenario.load(SURGE, SHORT))


def test_the_plant_checks_its_fault_markers_parameter_again():
    from sim_nodes.models.faults import markers_from_json

    ok = {"index": 0, "kind": "valve_stuck", "where": "front_1", "start_ns": 10, "end_ns": None, "params": {}}
    assert markers_from_json(json.dumps([ok]))[0].active(10) and not markers_from_json(json.dumps([ok]))[0].active(9)
    assert markers_from_json("") == []
    for bad, why in [
        ("{", "not JSON"),
        ("{}", "expected a list"),
        ([{**ok, "extra": 1}], "expected index, kind, where"),
        ([{**ok, "start_ns": -1}], "start_ns a whole number"),
        ([{**ok, "end_ns": 10}], "end_ns null or after it"),
        ([{**ok, "index": True}], "index a whole number"),
        ([{**ok, "params": {"factor": "fast"}}], "finite numbers"),
    ]:
        with pytest.raises(ValueError, match=why):
            markers_from_json(bad if isinstance(bad, str) else json.dumps(bad))


def test_at_a_rate_whose_step_is_no_whole_number_of_nanoseconds_each_marker_is_where_its_fault_acts():
    """30 Hz: step 450 is stamped 14.999999985 s. A sensor's fault from t_s = 15 acts from step 451
    (its window in nanoseconds rounded from the times), a topic's from step 450 (on the steps' grid,
    hmr_runtime.link_faults.on_grid): the record of each says what its node does."""
    from hmr.faults import faults_json, markers_json
    from hmr_runtime.link_faults import on_grid
    from sim_nodes.models.faults import markers_from_json

    dt_ns, rate = int(round(1e9 / 30)), 30.0
    faults = [
        {"kind": "position_bias", "t_s": 15.0, "duration_s": 1.0, "offset_m": 0.1},
        {"kind": "topic_blackout", "t_s": 15.0, "duration_s": 1.0, "topic": T.ESTIMATOR_STATE.name},
    ]
    bias, blackout = markers_from_json(markers_json(faults, dt_ns, rate))
    sensor = faults_from_json(faults_json(faults))  # (what the sensors node applies)
    for k in (449, 450, 451, 479, 480, 481):
        t_ns = k * dt_ns
        assert bias.active(t_ns) == any(f.active(t_ns) for f in sensor), k
        assert blackout.active(t_ns) == (on_grid(15.0, dt_ns, rate) <= t_ns < on_grid(16.0, dt_ns, rate)), k
    assert not bias.active(450 * dt_ns) and bias.active(451 * dt_ns) and blackout.active(450 * dt_ns)
