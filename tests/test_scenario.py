"""Scenario validation: every bad input is named, with its value and what is allowed."""

from pathlib import Path

import pytest
import yaml

from hmr.scenario import SCHEMA, ScenarioError, load, parse_override, validate
from hmr_runtime import topics as T

SCENARIOS = Path(__file__).resolve().parents[1] / "ros_ws" / "scenarios"


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_validate(path):
    sc = load(path)
    assert sc.name == path.stem
    assert sc.n_steps > 0


def test_contract_keys_exist():
    for key in (
        "system",
        "axis",
        "duration_s",
        "seed",
        "excitation.type",
        "excitation.amplitude_kn",
        "excitation.frequency_rad_s",
        "excitation.ramp_s",
        "excitation.components",
        "excitation.hs_m",
        "excitation.tp_s",
        "excitation.gamma",
    ):
        assert key in SCHEMA


def test_defaults_follow_the_axis():
    sway = validate({"axis": "sway"})
    surge = validate({"axis": "surge"})
    assert sway["plant.added_mass_t"] == 80000 and sway["plant.line_stiffness_kn_m"] == 1150
    assert surge["plant.added_mass_t"] == 7500 and surge["plant.damping_t_s"] == 1.0
    assert sway.total_mass_kg == pytest.approx(158.5e6)


@pytest.mark.parametrize(
    "raw,words",
    [
        ({"system": "magic"}, ["system", "'magic'", "standard", "line_tension_ideal"]),
        ({"axis": "heave"}, ["axis", "surge", "sway"]),
        ({"plant": {"mass_t": -5}}, ["plant.mass_t", "-5", ">"]),
        ({"duration_s": float("nan")}, ["duration_s", "finite"]),
        ({"duration_s": "long"}, ["duration_s", "'long'", "number"]),
        ({"seed": 1.5}, ["seed", "integer"]),
        ({"excitation": {"amplitude": 3}}, ["excitation.amplitude", "unknown key", "excitation.amplitude_kn"]),
        ({"bogus": 1}, ["bogus", "unknown key"]),
        ({"excitation": {"type": "bichromatic"}}, ["excitation.components", "at least one"]),
        ({"excitation": {"components": [{"amplitude_kn": 1}]}}, ["excitation.components[0]", "frequency_rad_s"]),
        ({"sensors": {"position_rate_hz": 7}}, ["sensors.position_rate_hz", "divide"]),
        ({"sensors": {"dropout_probability": 1.5}}, ["sensors.dropout_probability", "1.5", "<= 1"]),
        ({"system": True}, ["system", "True"]),
        ({"tracking": {"demand": "thesis"}}, ["tracking.demand", "line_tension", "standard"]),
        (
            {"system": "line_tension", "axis": "sway", "tracking": {"demand": "sinusoid"}},
            ["tracking.demand", "surge", "sway"],
        ),
        ({"actuators": {"medium": "steam"}}, ["actuators.medium", "hydraulic", "pneumatic"]),
        ({"actuators": {"controller": "pid"}}, ["actuators.controller", "ff_pi"]),
        ({"system": "line_tension", "bank": {"volume_m3": 2, "precharge_bar": 300}}, ["bank.precharge_bar", "300"]),
    ],
)
def test_bad_input_is_named(raw, words):
    with pytest.raises(ScenarioError) as e:
        validate(raw)
    for w in words:
        assert w in str(e.value)


def test_overrides_are_yaml_and_validated(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("system: standard\naxis: surge\n")
    sc = load(f, ["excitation.amplitude_kn=8000", "system=line_tension_ideal"])
    assert sc["excitation.amplitude_kn"] == 8000.0 and sc["system"] == "line_tension_ideal"
    assert parse_override("excitation.components=[{amplitude_kn: 1, frequency_rad_s: 2}]")[1] == [
        {"amplitude_kn": 1, "frequency_rad_s": 2}
    ]
    with pytest.raises(ScenarioError, match="plant.mass_t"):
        load(f, ["plant.mass_t=-1"])
    with pytest.raises(ScenarioError, match="dotted.key=value"):
        load(f, ["nonsense"])


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("- a list\n")
    with pytest.raises(ScenarioError, match="mapping"):
        load(bad)


def test_every_shipped_scenario_round_trips_through_its_dump():
    """A bag's scenario.yaml (the dump) loads back to the same values: no derived key left null
    (regression: controller.force_limit_kn = null broke `hmr summary` of every bag)."""
    import yaml

    from hmr.scenario import load, validate

    for f in sorted((Path(__file__).resolve().parents[1] / "ros_ws" / "scenarios").glob("*.yaml")):
        sc = load(f)
        assert validate(yaml.safe_load(sc.to_yaml()), default_name=sc.name).values == sc.values, f.name


SHIPPED = sorted([*SCENARIOS.glob("*.yaml"), *(SCENARIOS / "faults").glob("*.yaml")])


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(SCENARIOS)))
def test_any_shipped_scenario_can_be_shortened_with_duration_s_alone(path):
    """Issue 11 item 9: `--set duration_s=20` on a scenario that pins its settle window is a run, not
    a refusal - the window starts at the same fraction of the run as the file's (the fault
    catalogue's too: each fault starts within the 20 s; test_a_shortened_scenario_runs runs them)."""
    full = load(path)
    short = load(path, ["duration_s=20"])
    assert short["duration_s"] == 20.0 and 0.0 <= short["summary.settle_after_s"] < 20.0
    pinned = (yaml.safe_load(path.read_text()).get("summary") or {}).get("settle_after_s")
    if pinned is not None and pinned >= 20.0:  # (unpinned, the default window follows the duration anyway)
        assert short["summary.settle_after_s"] == pytest.approx(
            full["summary.settle_after_s"] * 20.0 / full["duration_s"]
        )
    # what the user set is taken as set: refused when it does not fit
    with pytest.raises(ScenarioError, match="summary.settle_after_s"):
        load(path, ["duration_s=20", "summary.settle_after_s=25"])


def test_best_effort_topics_are_topics_of_the_graph():
    """Issue 11 item 6: qos.best_effort_topics names topics of the contract; anything else is
    refused, naming it."""
    path = SCENARIOS / "line_tension_ideal_surge.yaml"
    sc = load(path, ["qos.best_effort_topics=[/sensors/relative_position, /valves/front_1/state]"])
    assert sc["qos.best_effort_topics"] == [T.MEAS_POSITION.name, T.valve_state("front_1").name]
    assert load(path)["qos.best_effort_topics"] == "auto"
    with pytest.raises(ScenarioError, match="'/sensors/typo' is not a topic"):
        load(path, ["qos.best_effort_topics=[/sensors/typo]"])
    with pytest.raises(ScenarioError, match="expected 'auto' or a list of topic names"):
        load(path, ["qos.best_effort_topics=/sensors/relative_position"])
    with pytest.raises(ScenarioError, match="latched or control topic"):
        load(path, [f"qos.best_effort_topics=[{T.READY.name}]"])
    with pytest.raises(ScenarioError, match="latched or control topic"):
        load(path, [f"qos.best_effort_topics=[{T.CLOCK.name}]"])


def test_best_effort_by_default_is_the_hil_boundary_in_real_time_and_nothing_in_lockstep():
    """qos.best_effort_topics: auto - in real time every topic the hardware-driver stand-ins
    (HIL_DRIVER_KINDS: sensors, valve drivers, clamp valve drivers) publish, their data topics only;
    in lockstep none (a lost sample would stall its step); a list as given, [] none."""
    from hmr import graph
    from hmr.systems.clamping import CLAMP_SIDES

    def resolved(name, *sets):
        sc = load(SCENARIOS / name, list(sets))
        return graph.best_effort_topics(sc, graph.node_specs(sc))

    lee = "line_tension_ideal_surge.yaml"
    assert resolved(lee) == [] and resolved(lee, "mode=realtime", "qos.best_effort_topics=[]") == []
    rt = resolved(lee, "mode=realtime")
    ids = load(SCENARIOS / lee).actuator_ids
    assert set(rt) == {T.MEAS_POSITION.name, T.MEAS_TENSIONS.name, *(T.valve_state(a).name for a in ids)}
    clamp = resolved("clamping_base_5.yaml", "mode=realtime")
    assert set(clamp) == {T.MEAS_POSITION.name, *(T.clamp_command(s).name for s in CLAMP_SIDES)}
    assert resolved(lee, "mode=realtime", f"qos.best_effort_topics=[{T.ESTIMATE.name}]") == [T.ESTIMATE.name]
