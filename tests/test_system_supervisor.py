"""The supervisor for every system, its pure core (issue 11 item 4; control_nodes/core/
system_supervisor.py): limits with warning and fault levels and persistence, heartbeats in sim
time, and the state machine NORMAL -> DEGRADED -> NORMAL, and -> FAIL_SAFE (latched); the line
tension monitors and the valve model. (The node in the graph: tests/test_line_tension_supervisor.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from control_nodes.core.system_supervisor import (
    DEGRADED,
    FAIL_SAFE,
    FAIL_SAFE_ACTIONS,
    NORMAL,
    Heartbeat,
    Limit,
    SystemSupervisor,
    ValveModel,
    line_tension_limits,
)
from control_nodes.core.valve import ValveDriver, ValveFaultState

DT = 0.05


def run(sup, readings_at, t_end=10.0):
    """Step the supervisor every DT with readings_at(t) -> dict; the state at each step."""
    states = []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        states.append((round(t, 6), sup.update(t, readings_at(t))))
    return states


def test_a_warning_degrades_and_clearing_it_long_enough_recovers():
    sup = SystemSupervisor([Limit("tension", "T", warn=90.0, fault=100.0)], recover_s=1.0)
    states = run(sup, lambda t: {"T": 95.0 if 2.0 <= t < 3.0 else 50.0})
    at = dict(states)
    assert at[1.95] == NORMAL and at[2.0] == DEGRADED and at[2.95] == DEGRADED
    assert at[3.5] == DEGRADED and at[4.0] == NORMAL  # clear from 3.0 s, for 1 s
    assert [(round(t, 2), a, b) for t, a, b, _ in sup.transitions] == [(2.0, NORMAL, DEGRADED), (4.0, DEGRADED, NORMAL)]
    assert "tension warning: 95" in sup.transitions[0][3]


def test_a_fault_latches_fail_safe_and_names_why():
    sup = SystemSupervisor([Limit("tension front_1", "T", warn=90.0, fault=100.0, unit=" kN")])
    states = run(sup, lambda t: {"T": 120.0 if 5.0 <= t < 5.1 else 50.0})
    at = dict(states)
    assert at[4.95] == NORMAL and at[5.0] == FAIL_SAFE and at[9.95] == FAIL_SAFE  # latched
    assert sup.fail_safe_time_s == 5.0 and "tension front_1 fault: 120 kN above 100 kN" in sup.reason


def test_persistence_and_direction():
    # a fault level that must hold 1 s: a 0.5 s excursion only warns
    lim = Limit("valve", "e", warn=0.2, fault=0.2, fault_persist_s=1.0)
    sup = SystemSupervisor([lim], recover_s=0.5)
    at = dict(run(sup, lambda t: {"e": 0.5 if 2.0 <= t < 2.5 else 0.0}))
    assert at[2.0] == DEGRADED and FAIL_SAFE not in at.values()
    sup = SystemSupervisor([lim])
    at = dict(run(sup, lambda t: {"e": 0.5 if t >= 2.0 else 0.0}))
    assert at[2.95] == DEGRADED and at[3.0] == FAIL_SAFE  # held 1 s
    # below: a supply pressure falling
    sup = SystemSupervisor([Limit("supply", "p", warn=110.0, fault=100.0, below=True)])
    at = dict(run(sup, lambda t: {"p": 200.0 - 20.0 * t}))
    assert at[4.0] == NORMAL and at[4.55] == DEGRADED and at[5.05] == FAIL_SAFE
    # a reading that is not a number is a fault
    sup = SystemSupervisor([Limit("x", "x", warn=1.0)])
    assert sup.update(0.0, {"x": math.nan}) == FAIL_SAFE


def test_a_silent_reading_is_a_fault_after_its_timeout():
    sup = SystemSupervisor([Limit("motion", "x", warn=0.15)], [Heartbeat("position sensor", "x", 0.5)])
    at = dict(run(sup, lambda t: {"x": 0.0} if t < 3.0 else {}))
    assert at[3.4] == NORMAL and at[3.5] == FAIL_SAFE  # last seen at 2.95 s: 0.5 s later (sim time)
    assert "position sensor: no x for 0.5" in sup.reason
    # and one that never came at all counts from the start
    sup = SystemSupervisor([], [Heartbeat("load cell", "T", 0.5)])
    at = dict(run(sup, lambda t: {"other": 1.0}))
    assert at[0.45] == NORMAL and at[0.55] == FAIL_SAFE


@pytest.mark.parametrize(
    "limit",
    [
        dict(name="a", key="a"),  # no level
        dict(name="a", key="a", warn=2.0, fault=1.0),  # warning after the fault
        dict(name="a", key="a", warn=1.0, fault=2.0, below=True),  # the same, below
        dict(name="a", key="a", warn=1.0, warn_persist_s=-1.0),
    ],
)
def test_a_bad_limit_is_refused(limit):
    with pytest.raises(ValueError, match="limit a"):
        Limit(**limit)


def test_the_line_tension_monitors_catch_each_fault_kind_they_are_for():
    limits, beats = line_tension_limits(
        ["front_1"], swl_per_line_n=2e6, lines_per_actuator=2, stroke_m=2.0, relief_pa=330e5, supply_min_pa=100e5
    )
    normal = {"tension:front_1": 1e6, "pressure:front_1": 200e5, "stroke_margin:front_1": 0.5, "valve:front_1": 0.0,
              "motion": 0.1, "supply": 300e5, "refusals": 0, "position": 1.0}  # fmt: skip
    cases = {
        "tension:front_1": (4.2e6, DEGRADED, 6.1e6),  # past 2 x 2000 kN warns, past 1.5 x that fails safe
        "pressure:front_1": (320e5, DEGRADED, 331e5),  # 95 % of the relief warns
        "stroke_margin:front_1": (0.09, DEGRADED, 0.03),  # 5 % / 2 % of the stroke from an end
        "supply": (105e5, DEGRADED, 99e5),
        "refusals": (3, DEGRADED, 5),
        "motion": (0.2, DEGRADED, None),  # the requirement: it warns, never fails safe
    }
    for key, (warn_value, warn_state, fault_value) in cases.items():
        sup = SystemSupervisor(limits, beats)
        assert sup.update(0.0, normal) == NORMAL
        assert sup.update(0.05, {**normal, key: warn_value}) == warn_state, key
        if fault_value is not None:
            assert sup.update(0.1, {**normal, key: fault_value}) == FAIL_SAFE, key
    # a valve off its model: warns at once, fails safe once that has lasted 0.1 s (two 20 Hz steps)
    sup = SystemSupervisor(limits, beats)
    at = dict(run(sup, lambda t: {**normal, "valve:front_1": 0.3 if t >= 1.0 else 0.0}, t_end=3.0))
    assert at[1.0] == DEGRADED and at[1.05] == DEGRADED and at[1.1] == FAIL_SAFE
    # the ideal stand-in: no stroke, relief or supply monitors
    limits, _ = line_tension_limits(["front_1"], swl_per_line_n=2e6, lines_per_actuator=2)
    assert not {lim.key for lim in limits} & {"pressure:front_1", "stroke_margin:front_1", "supply"}
    assert set(FAIL_SAFE_ACTIONS) >= {"clamping", "line_tension", "line_tension_ideal", "standard"}


def test_the_valve_model_is_the_valve_bit_for_bit_and_a_faulted_valve_leaves_it():
    """The residual is exactly 0 for a healthy valve (the same law, the same command), whatever the
    commands; a stuck, slow or saturated valve leaves the model as soon as its command moves."""
    rng = np.random.default_rng(7)
    commands = np.clip(np.cumsum(rng.normal(0.0, 0.1, 400)), -1.2, 1.2)
    for tau, rate in ((0.5, 0.0), (0.05, 0.0), (0.5, 0.4)):
        valve = ValveDriver(tau, 1.0, rate)
        model = ValveModel(ValveDriver(tau, 1.0, rate))
        for k, c in enumerate(commands):
            if k == 300:
                valve.trip()
            if not valve.fail_safe:
                valve.set_command(float(c))
            opening = valve.advance(DT)
            assert model.expected_mean(float(c), DT, valve.fail_safe) == opening
    for kind, state in (("stuck", ValveFaultState(stuck=True)), ("slow", ValveFaultState(slow_factor=10.0)),
                        ("saturated", ValveFaultState(limit=0.2))):  # fmt: skip
        valve, model = ValveDriver(0.5), ValveModel(ValveDriver(0.5))
        residual = []
        for k in range(60):
            c = 0.8 if k >= 20 else 0.0  # (a step: nothing shows while the command stands still)
            valve.set_command(c)
            residual.append(abs(valve.advance(DT, state) - model.expected_mean(c, DT, False)))
        assert max(residual[:20]) == 0.0 and max(residual) > 0.05, kind


def test_a_load_cell_frozen_fails_safe_and_one_at_the_end_of_its_range_does_not():
    """The load cell's reading the same float frozen_repeats more times in a row is a frozen cell;
    a cell at the end of its range (0: a slack line, clamped) repeats in service and is not."""
    from control_nodes.core.system_supervisor import LineTensionWatch

    def watch():
        limits, beats = line_tension_limits(
            ["front_1"], swl_per_line_n=2e6, lines_per_actuator=2, load_cell_frozen_repeats=2
        )
        return LineTensionWatch(SystemSupervisor(limits, beats), {}, DT)

    est = (0.0, True, False)
    w = watch()
    got = [w.step(k * DT, {"front_1": x}, est, None, None) for k, x in enumerate([1e6, 1.1e6, 1.1e6, 1.1e6])]
    assert got == [NORMAL, NORMAL, NORMAL, FAIL_SAFE]
    assert w.supervisor.reason == "load cell front_1 frozen: the same reading 3 times in a row"
    w = watch()
    for k, x in enumerate([1e6, 0.0, 0.0, 0.0, 0.0, 5e3, 0.0, 0.0, 0.0]):
        assert w.step(k * DT, {"front_1": x}, est, None, None) == NORMAL, k
    limits, _ = line_tension_limits(["front_1"], swl_per_line_n=2e6, lines_per_actuator=2)
    assert not [lim for lim in limits if lim.key.startswith("frozen:")]  # (off by default)


def test_the_standard_lines_give_the_cargo_s_position_while_taut_and_a_sample_off_it_fails_safe():
    """Analytical redundancy: a pretensioned line's tension is T0 - direction k x, so the two
    opposing standard line groups' load cells give x = -sum(direction T) / sum(k) - a second,
    independent measure of the position. A sample off it by more than the tolerance for three
    samples in a row (the persistence) fails safe; a slack line (a reading of 0) gives none."""
    from control_nodes.core.system_supervisor import LineTensionWatch, lines_position
    from sim_nodes.models.lines import standard_lines

    pos, neg = standard_lines(4.0e6, 1.0e6)
    for x in (-0.3, -0.05, 0.0, 0.12, 0.4):
        got = lines_position([(ln.direction, ln.tension_n(x), ln.stiffness_n_per_m) for ln in (pos, neg)])
        assert got == pytest.approx(x, abs=1e-12)
    x = 0.6  # (past 2 T0 / k: the + group slack)
    assert lines_position([(ln.direction, ln.tension_n(x), ln.stiffness_n_per_m) for ln in (pos, neg)]) is None
    assert lines_position([]) is None

    assert lines_position([(1, 3e3, 2e6), (-1, 2.1e6, 2e6)], taut_above_n=5e3) is None  # (3 kN: the noise, 1 kN)

    def watch(axis_index=0):
        limits, beats = line_tension_limits(
            ["front_1"], swl_per_line_n=2e6, lines_per_actuator=2, position_residual_m=0.05, position_residual_samples=3
        )
        return LineTensionWatch(
            SystemSupervisor(limits, beats), {}, DT, axis_index=axis_index, position_residual_m=0.05
        )

    est = (0.0, True, False)

    def run(w, samples, lines_x=0.1, new=True):
        return [w.step(0.1 * k, {"front_1": 1e6 + k}, est, None, None, sample=smp, tensions_new=new,
                       lines_x_m=lines_x) for k, smp in enumerate(samples)]  # fmt: skip

    off = [(0.1 + (0.06 if k >= 3 else 0.001 * k), 0.0) for k in range(12)]  # off by 0.06 m from the 4th sample
    w = watch()
    states = run(w, off)
    assert states[:3] == [NORMAL] * 3 and states[3:5] == [DEGRADED] * 2 and states[5] == FAIL_SAFE
    assert w.supervisor.reason == "position against the lines fault: 3 samples in a row off it by more than 0.05 m"
    # sway: the sample's y is the axis
    assert run(watch(1), [(0.9, x) for x, _ in off])[5] == FAIL_SAFE  # (x off by 0.8: not the axis)
    assert FAIL_SAFE not in run(watch(1), [(0.9 + x, 0.1 + 1e-3 * k) for k, (x, _) in enumerate(off)])
    # no lines' position (slack), or the load cells' message held by a link fault: nothing to compare
    assert FAIL_SAFE not in run(watch(), off, lines_x=None) and FAIL_SAFE not in run(watch(), off, new=False)
    # samples off, then one without the lines' position (slack): the run starts again; steps without a
    # sample neither count nor end it (were the slack sample not to start it again, the 4th would be
    # the 3rd in a row)
    w = watch()
    bad, ok = (0.2, 0.0), (0.1, 0.0)
    steps = [(bad, 0.1), (bad, 0.1), (bad, None), (bad, 0.1), (None, 0.1), (None, 0.1), (ok, 0.1), (bad, 0.1)]
    for k, (smp, lx) in enumerate(steps):
        assert w.step(0.1 * k, {"front_1": 1e6 + k}, est, None, None, sample=smp, lines_x_m=lx) != FAIL_SAFE, k


def test_a_cylinder_s_line_that_reads_nothing_while_its_rod_and_the_cargo_stretch_it_has_parted():
    """The cylinders' lines go slack in service, so a load cell near 0 alone is not a parted line.
    Analytical redundancy: the rod's retraction and the cargo's estimated position give the line's
    stretch (LineGeometry, the plant's own geometry); a cell below parted_below_n for two readings
    while that stretch is past parted_stretch_m is a line that parted. A slack line (no stretch), a
    taut one read as taut, and one low reading are not."""
    from control_nodes.core.system_supervisor import LineGeometry, LineTensionWatch

    g = LineGeometry(initial_stretch_m=0.03, initial_retraction_m=0.5, direction=1)
    assert g.stretch_m(0.5, 0.0) == pytest.approx(0.03) and g.stretch_m(0.6, 0.1) == pytest.approx(0.03)
    assert LineGeometry(0.03, 0.5, -1).stretch_m(0.5, 0.1) == pytest.approx(0.13)

    def watch():
        limits, beats = line_tension_limits(
            ["front_1"], swl_per_line_n=2e6, lines_per_actuator=2, stroke_m=2.0, parted_below_n=25e3,
            parted_persist_s=DT, parted_stretch_m=0.05,
        )  # fmt: skip
        return LineTensionWatch(SystemSupervisor(limits, beats), {}, DT, stroke_m=2.0,
                                geometry={"front_1": g}, parted_below_n=25e3)  # fmt: skip

    def run(steps):
        """steps: (load cell [N], retraction [m], estimated position [m]) each step -> states."""
        w = watch()
        out = [w.step(DT * k, {"front_1": t}, (x, True, False), {"front_1": (100e5, r, 300e5)}, None)
               for k, (t, r, x) in enumerate(steps)]  # fmt: skip
        return out, w.supervisor.reason

    taut = [(500e3, 0.6, -0.05)] * 4  # (stretch 0.18 m, read as taut)
    parted = [(0.0, 0.6, -0.05)] * 3  # (the same stretch: reads nothing)
    states, why = run(taut + parted)
    assert states[:4] == [NORMAL] * 4 and states[4] == DEGRADED and states[5] == FAIL_SAFE, states  # (two readings)
    assert why.startswith("line front_1 parted (its stretch, unloaded) fault: 0.18 m above 0.05 m"), why
    # slack in service: the cargo came toward the cylinder past the line's stretch - it reads 0, rightly
    slack = [(0.0, 0.4, 0.1)] * 20  # (stretch -0.17 m)
    assert set(run(taut + slack)[0]) == {NORMAL}
    # within the tolerance: the estimate's error on a line read near 0 (stretch 0.04 m: 0.01 m estimate error)
    assert set(run(taut + [(10e3, 0.5, -0.01)] * 20)[0]) == {NORMAL}
    # one low reading (noise) is not parted; nor a reading at the threshold
    assert FAIL_SAFE not in run(taut + [parted[0]] + taut + [(25e3, 0.6, -0.05)] * 5)[0]
    # not judged on a load cell the link held, nor while the position is off the standard lines' own
    # (a sensor's fault would read as a parted line there)
    w = watch()
    for k in range(4):
        assert w.step(DT * k, {"front_1": 0.0}, (-0.05, True, False), {"front_1": (1e5, 0.6, 300e5)}, None,
                      tensions_new=False) == NORMAL  # fmt: skip
    limits, beats = line_tension_limits(
        ["front_1"], swl_per_line_n=2e6, lines_per_actuator=2, stroke_m=2.0, parted_below_n=25e3,
        parted_persist_s=DT, parted_stretch_m=0.05, position_residual_m=0.05,
    )  # fmt: skip
    w = LineTensionWatch(SystemSupervisor(limits, beats), {}, DT, stroke_m=2.0, position_residual_m=0.05,
                         geometry={"front_1": g}, parted_below_n=25e3)  # fmt: skip
    for k, smp in enumerate([(0.3, 0.0), None, None]):  # (a sample 0.3 m off the lines' position, then none)
        st = w.step(DT * k, {"front_1": 0.0}, (-0.05, True, False), {"front_1": (1e5, 0.6, 300e5)}, None,
                    sample=smp, lines_x_m=0.0)  # fmt: skip
        assert st == DEGRADED and "parted" not in w.supervisor.reason, (k, w.supervisor.reason)
    # without an estimate this step (none came): no reading of it - nothing judged on it
    w = watch()
    assert w.step(0.0, {"front_1": 0.0}, None, {"front_1": (1e5, 0.6, 300e5)}, None) == NORMAL
    assert w.step(DT, {"front_1": 0.0}, None, {"front_1": (1e5, 0.6, 300e5)}, None) == NORMAL
    with pytest.raises(ValueError, match="parted_stretch_m needs parted_below_n"):
        line_tension_limits(["a"], swl_per_line_n=1.0, lines_per_actuator=1, parted_stretch_m=0.05)


def test_every_node_s_deadlines_late_or_lost_degrade_and_a_silent_node_fails_safe():
    """node_limits over the clock owner's per-node latency states (real time, /diagnostics):
    late answers, steps left unanswered, or a node lost (its own fail-safe applies) degrade and
    recover once it answers in time again; a node silent fails safe, naming it - but one whose
    loss is a designed fail-safe degrades. The node side reads them from /diagnostics, signed by
    the clock owner (control_nodes.status.node_levels): a forged or altered status is refused."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from control_nodes.core.system_supervisor import NODE_STATE_LEVEL, node_limits
    from control_nodes.status import node_levels
    from hmr_runtime import auth
    from hmr_runtime import topics as T
    from hmr_runtime.timing import NODE_STATES

    assert set(NODE_STATE_LEVEL) == set(NODE_STATES)  # (every state the clock owner gives has its level)

    def run(states, node="allocator", tolerated=()):
        sup = SystemSupervisor(node_limits(["allocator", "valve_a"], tolerated), recover_s=1.0)
        out = []
        for k, st in enumerate(states):
            sup.take(k * DT, {f"deadline:{node}": NODE_STATE_LEVEL[st]} if st else {})
            out.append(sup.update(k * DT, {}))
        return out, sup.reason

    states, _ = run(["ok", None, "late", None, "ok"] + [None] * 30)
    assert states[:2] == [NORMAL] * 2 and states[2] == DEGRADED and states[-1] == NORMAL  # (recovered)
    states, why = run(["ok", "lost"] + [None] * 30)
    assert set(states[1:]) == {DEGRADED} and why.startswith("node allocator: answers late, steps unanswered, lost")
    states, why = run(["ok", "late", "silent", "ok"])
    assert states[2:] == [FAIL_SAFE] * 2 and why.startswith("node allocator silent: no answer for half a second")
    states, why = run(["ok", "silent", "ok"] + [None] * 30, node="valve_a", tolerated=("valve_a",))
    assert FAIL_SAFE not in states and states[1] == DEGRADED and states[-1] == NORMAL  # (a tolerated loss)

    key = b"k" * 32

    def status(name, state, level=DiagnosticStatus.ERROR, seq=1, sign_key=key):
        st = DiagnosticStatus(name=name, level=level, values=[KeyValue(key="state", value=state)])
        return auth.sign_status(sign_key, T.DIAGNOSTICS.name, st, seq) if sign_key else st

    msg = DiagnosticArray(
        status=[
            status("plant: latency of allocator", "silent"),
            status("plant: latency of valve_a", "ok", DiagnosticStatus.OK),
            status("plant: latency of recorder", "silent"),  # (not watched)
            status("plant: latency of estimator", "asleep"),  # (no state it knows: no reading)
            status("allocator", "silent"),  # (a node's own status, not the clock owner's latency of it)
        ]
    )
    nodes = ["allocator", "valve_a", "estimator"]
    assert node_levels(msg, nodes) == ({"deadline:allocator": 2.0, "deadline:valve_a": 0.0}, [])
    check = auth.StatusVerifier(key, T.DIAGNOSTICS.name).check
    assert node_levels(msg, nodes, check)[0] == {"deadline:allocator": 2.0, "deadline:valve_a": 0.0}
    forged = DiagnosticArray(
        status=[
            status("plant: latency of allocator", "silent", seq=2, sign_key=b"x" * 32),  # (another key)
            status("plant: latency of valve_a", "ok", seq=2, sign_key=None),  # (not signed)
            status("plant: latency of estimator", "ok", seq=1),  # (a replay of an older sequence number)
        ]
    )
    got, refused = node_levels(forged, nodes, check)
    assert got == {} and len(refused) == 3, (got, refused)
    assert refused[0].startswith("plant: latency of allocator: authentication failed")
    assert refused[1] == "plant: latency of valve_a: no authentication" and "a replay" in refused[2]


@pytest.mark.parametrize("axis, medium", [("surge", "hydraulic"), ("sway", "pneumatic")])
def test_the_supervisor_s_line_geometry_is_the_plant_s_as_the_graph_gives_both(axis, medium):
    """The cylinders' parted-line monitor is only as good as its geometry: built from the graph's
    own parameters, the supervisor's stretch of each line is the plant's, for any rod retraction
    and cargo position (surge and sway, either medium). parted_fraction = 0 turns the monitor off."""
    from conftest import SCENARIOS

    from control_nodes.system_supervisor_node import watch_from_params
    from hmr import graph, scenario
    from sim_nodes.models.build import plant_from_params

    sc = scenario.load(SCENARIOS / "line_tension_surge_hydraulic.yaml", [f"axis={axis}", f"actuators.medium={medium}"])
    specs = {s.name: s.params for s in graph.node_specs(sc)}
    watch, plant = watch_from_params(specs["supervisor"]), plant_from_params(specs["plant"])
    assert set(watch.geometry) == set(sc.actuator_ids)
    rng = np.random.default_rng(7)
    for a, act in zip(sc.actuator_ids, plant.actuators, strict=True):
        for r, x in rng.uniform([0.0, -0.5], [2.0, 0.5], size=(20, 2)):
            assert watch.geometry[a].stretch_m(r, x) == pytest.approx(act.stretch_m(r, x), abs=1e-12)
    off = graph.node_specs(
        scenario.load(SCENARIOS / "line_tension_surge_hydraulic.yaml", ["supervisor.parted_fraction=0"])
    )
    w = watch_from_params(next(s.params for s in off if s.name == "supervisor"))
    assert w.geometry == {} and not [m for m in w.supervisor.limits if "parted" in m.name]


def test_a_node_taken_out_of_active_degrades_while_it_lasts_and_its_arming_does_not():
    """node_limits' lifecycle watch: a managed node's transitions (its ~/transition_event, in the
    order it took them - NodeWatch.on_transition): the arming before the start gives no reading
    (configure leaves it inactive, not yet active); deactivated after it had been active, it
    degrades, naming it; active again, it recovers."""
    from types import SimpleNamespace

    from control_nodes.core.system_supervisor import node_limits
    from control_nodes.status import NodeWatch
    from hmr_runtime.lifecycle import ACTIVE, INACTIVE, UNCONFIGURED

    # (a node on an in-process bus: no subscription; its transition logic is what is tested here)
    watch = NodeWatch(SimpleNamespace(over_dds=False, timing=None), ["valve_a"])

    def event(goal):
        return SimpleNamespace(goal_state=SimpleNamespace(id=goal))

    sup = SystemSupervisor(node_limits(["valve_a"]), recover_s=0.5)
    states = []
    for k, goal in enumerate([INACTIVE, ACTIVE, None, INACTIVE, None, UNCONFIGURED, None, ACTIVE] + [None] * 20):
        if goal is not None:
            watch.on_transition("valve_a", event(goal))
        sup.take(k * DT, watch.readings())
        states.append(sup.update(k * DT, {}))
        if k == 0:
            assert watch.readings() == {}  # (taken once)
    assert states[:3] == [NORMAL] * 3 and states[3:7] == [DEGRADED] * 4 and states[-1] == NORMAL, states
    sup = SystemSupervisor(node_limits(["valve_a"]))
    sup.take(0.0, {"inactive:valve_a": 1.0})
    assert sup.update(0.0, {}) == DEGRADED and sup.reason.startswith("node valve_a not active (lifecycle;")
