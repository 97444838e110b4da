"""The fault catalogue (`hmr faults`, hmr/faultcat.py; ros_ws/scenarios/faults/: one scenario per
fault kind) in process: for each kind the supervisor is there for, the detection bound asserted -
within the persistence of the first sign, itself at the step the valve first leaves its model (the
valves), the first step past
the timeout (a silent sensor), the refused samples in a row (a position it cannot trust), the step
the reading comes (a runaway load cell, a parted line, a lost supply), the reading that repeats
frozen_repeats times (a frozen sensor), the first message older than
two control periods (a topic's messages delayed, lost, blacked out) - and the reaction: every
valve closed and holding, the allocator at the pretension, the run complete to its end. Every
catalogue run is complete."""

from __future__ import annotations

import pytest
from conftest import REPO

from hmr import faultcat, scenario
from hmr_runtime import link_faults
from hmr_runtime import topics as T
from hmr_runtime.link_faults import LINK_KINDS, MAX_AGE_STEPS

ALL = sorted((REPO / "ros_ws" / "scenarios" / "faults").glob("*.yaml"))
# (a node's crash or hang needs its process: through the DDS graph, tests/dds/test_node_faults_graph.py)
FILES = [p for p in ALL if not p.stem.startswith("node_")]


def _first_stale_s(sc, dt: float) -> float | None:
    """message_loss: after the start, the step whose message is older than the max age - more than
    MAX_AGE_STEPS lost in a row, by the link's own draws - plus one exchange step when the topic is
    a valve's state (the supervisor judges those with the next step)."""
    (f,) = sc["faults"]
    if f["kind"] != "message_loss":
        return None
    run, dt_ns = 0, round(dt * 1e9)
    start_ns = link_faults.on_grid(f["t_s"], dt_ns, sc["exchange_rate_hz"])  # (the stamps the draws are of)
    for k in range(round(f["duration_s"] / dt)):
        run = run + 1 if link_faults.lost(sc["seed"], 0, start_ns + k * dt_ns, f["probability"]) else 0
        if run > MAX_AGE_STEPS:
            valve_state = f["topic"] in {T.valve_state(a).name for a in sc.actuator_ids}
            return k * dt + (dt if valve_state else 0.0)
    pytest.fail("the catalogue's message_loss never holds a message past the max age: choose another seed")


def _first_outlier_run_s(sc, dt: float) -> float | None:
    """position_outliers below probability 1: after the start, the sample that makes three
    outliers in a row (the cross-check's persistence), by the sensors node's own seeded draws
    (sim_nodes.models.faults.PositionFaults on the sensor's samples)."""
    (f,) = sc["faults"]
    if f["kind"] != "position_outliers" or f["probability"] >= 1.0:
        return None
    from hmr.faults import faults_json
    from sim_nodes.models.faults import PositionFaults, faults_from_json
    from sim_nodes.models.sensors import PositionSample

    faults = PositionFaults(faults_from_json(faults_json(sc["faults"])), sc["seed"])
    dt_ns, dec = round(dt * 1e9), round(sc["exchange_rate_hz"] / sc["sensors.position_rate_hz"])
    run, k0 = 0, round(f["t_s"] / dt)
    for k in range(k0, sc.n_steps + 1):
        if k % dec:
            continue
        out = faults.apply(k, k * dt_ns, PositionSample(True, 0.0, 0.0, sc["sensors.position_noise_m"]))
        run = run + 1 if abs(out.x_m) > f["magnitude_m"] / 2 else 0
        if run == 3:
            return (k - k0) * dt
    pytest.fail("the catalogue's sparse outliers never give three in a row: choose another seed")


def _first_valve_residual_s(sc) -> float | None:
    """A valve fault: after the start, the first state report of the target valve that its model
    (the supervisor's: its driver's law fed the commands the valve reports, the supervisor's own
    parameters) misses by more than valve_residual - the first step the fault shows. Before it
    a stuck valve is where a healthy one would be (the command has not moved off it): the physics,
    not the watch, sets when that is."""
    (f,) = sc["faults"]
    if not f["kind"].startswith("valve_"):
        return None
    from control_nodes.core.system_supervisor import ValveModel
    from control_nodes.core.valve import ValveDriver
    from hmr import graph, inprocess
    from hmr_runtime.node import stamp_ns

    p = next(s for s in graph.node_specs(sc) if s.name == faultcat.SUPERVISOR).params
    model = ValveModel(ValveDriver(p["valve_time_constant_s"], 1.0, p["valve_rate_limit_per_s"]))
    start_ns = round(f["t_s"] * 1e9)
    for m in inprocess.run_graph(sc)[T.valve_state(f["target"]).name]:
        e = abs(m.opening - model.expected_mean(m.command, sc.dt_s, m.fail_safe))
        if stamp_ns(m.header.stamp) >= start_ns and e > p["valve_residual"]:
            return (stamp_ns(m.header.stamp) - start_ns) / 1e9
    pytest.fail(f"{f['kind']}: the valve never leaves its model: no sign to detect")


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_each_catalogue_fault_is_detected_within_its_bound_and_the_system_goes_safe(path):
    sc = scenario.load(path)
    dt = sc.dt_s
    sample = dt * round(sc["exchange_rate_hz"] / sc["sensors.position_rate_hz"])  # (the position sensor's period)
    o = faultcat.run_case(path)
    assert o.complete, o
    kind = o.kind
    bound = {
        "valve_stuck": None,  # (after its first sign: below)
        "valve_slow": None,
        "valve_saturated": None,
        "position_dropout": sc["supervisor.position_timeout_s"] + sample + dt,
        # (on every sample at probability 1: the third; sparse: the third in a row, by the draws)
        "position_outliers": _first_outlier_run_s(sc, dt) or 2 * sample,
        # (a sample 0.5 m off: against the standard lines' position at once, three samples in a row)
        "position_bias": 2 * sample,
        "tension_bias": 0.0,
        "line_break": 2 * dt,  # (parted over the step from t_s: the next two readings are 0 - one is noise)
        "supply_loss": dt,  # (the next actuator states carry the supply pressure)
        # a link fault: the first message older than two control periods (hmr_runtime.link_faults)
        "message_delay": MAX_AGE_STEPS * dt,  # (as it starts nothing new comes: held since the step before)
        "topic_blackout": MAX_AGE_STEPS * dt,  # (held since the step before the start)
        "message_loss": _first_stale_s(sc, dt),
        # a frozen sensor: its first reading in the fault repeats the last one; frozen_repeats of them
        "position_freeze": (sc["supervisor.frozen_repeats"] - 1) * sample,
        "tension_freeze": (sc["supervisor.frozen_repeats"] - 1) * dt,
        # a drift: once it is past the tolerance against the standard lines' position (the sample's
        # noise, 5 sigma, on top), for three samples in a row
        "position_drift": (sc["supervisor.position_residual_m"] + 5 * sc["sensors.position_noise_m"])
        / sc["faults"][0].get("rate_m_s", 1.0)
        + 3 * sample,
        # random: seen when the burst's draws give five refusals (two readings clamped at 0) in a row -
        # within the burst (asserted), not at a step of their own
        "position_noise_burst": sc["faults"][0].get("duration_s", 0.0),
        "tension_noise_burst": sc["faults"][0].get("duration_s", 0.0),
    }
    assert kind in bound, f"{kind}: no detection bound (every catalogue kind has one)"
    assert o.fail_safe_s is not None, o
    if kind.startswith("valve_"):
        # seen at the step the valve's report first leaves its model (the supervisor judges a
        # valve's state with the next step), failed safe once that held valve_residual_s
        shows = _first_valve_residual_s(sc)
        assert o.first_sign.startswith("valve front_1 warning"), o
        assert shows <= o.first_sign_s <= shows + dt + 1e-9, (shows, o)
        assert o.fail_safe_s - o.first_sign_s <= sc["supervisor.valve_residual_s"] + 1e-9, o  # (held its persistence)
    else:
        assert o.fail_safe_s <= bound[kind] + 1e-9, o
    if kind in ("position_bias", "position_outliers", "position_drift"):  # (seen against the standard lines)
        assert o.fail_safe_reason.startswith("position against the lines fault: 3 samples in a row"), o
    if kind in ("position_bias", "position_outliers"):
        assert o.fail_safe_s == pytest.approx(bound[kind], abs=1e-9), o
    if kind.endswith("_freeze"):  # (exactly that reading: the one that makes frozen_repeats)
        assert o.fail_safe_s == pytest.approx(bound[kind], abs=1e-9), o
        assert " frozen: the same reading " in o.fail_safe_reason, o
    if kind == "line_break":  # (the stand-in's load cell, or the cylinders' cell against their geometry)
        parted = "parted (its stretch, unloaded) fault" if sc["system"] == "line_tension" else "parted fault"
        assert o.fail_safe_reason.startswith(f"line {sc['faults'][0]['target']} {parted}"), o
    if kind == "supply_loss":
        assert o.fail_safe_reason.startswith("supply pressure fault"), o
    if kind in LINK_KINDS:  # (exactly that step - not earlier either - and for that topic's age)
        assert o.fail_safe_s == pytest.approx(bound[kind], abs=1e-9), o
        assert f"input {sc['faults'][0]['topic']} age fault" in o.fail_safe_reason, o
    assert o.valves_closed and o.pretension_held, o


def test_the_catalogue_table_names_every_fault_and_a_bad_directory_is_refused(tmp_path, capsys):
    assert faultcat.main(str(tmp_path), [], False) == 2
    assert "no scenario" in capsys.readouterr().err
    (tmp_path / "two.yaml").write_text(
        (REPO / "ros_ws" / "scenarios" / "faults" / "valve_stuck.yaml").read_text()
        + "  - {kind: position_dropout, t_s: 20}\n"
    )
    assert faultcat.main(str(tmp_path), [], False) == 2
    assert "holds one fault, it has 2" in capsys.readouterr().err
