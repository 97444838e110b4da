"""The registry of systems (hmr/systems/) and the graph it declares, without DDS: no system switch
outside the registry; every shipped scenario's node specs give each node exactly the parameters it
declares, with the declared types; the start gate's peer counts follow from the specs."""

import ast
import importlib

import pytest
from conftest import REPO, SCENARIOS
from rclpy.parameter import Parameter

from hmr import graph, launcher, scenario, systems
from hmr_runtime.params import ros_type

SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.yaml"))
ACT = ("front_1", "front_2", "aft_1", "aft_2")
NAMES = set(systems.REGISTRY)


def _sources():
    for d in ("runtime", "sim_nodes", "control_nodes", "hmr"):
        for p in (REPO / d).rglob("*.py"):
            if "systems" not in p.relative_to(REPO).parts and "build" not in p.parts:
                yield p


def test_no_system_switch_outside_the_registry():
    """No comparison of a system value with a system's name (==, !=, in, startswith) outside
    hmr/systems/ (a line named 'standard_*' or a summary key 'clamping' is not a system switch)."""
    offenders = []
    for p in _sources():
        for node in ast.walk(ast.parse(p.read_text())):
            consts = []
            if isinstance(node, ast.Compare):
                consts = [c for c in [node.left, *node.comparators] if isinstance(c, ast.Constant)]
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "startswith":
                consts = [a for a in node.args if isinstance(a, ast.Constant)]
            named = any(isinstance(c.value, str) and (c.value in NAMES or c.value == "line_tension") for c in consts)
            if named and "system" in ast.unparse(node):
                offenders.append(f"{p.relative_to(REPO)}:{node.lineno}")
    assert not offenders, offenders


def test_every_registered_system_runs_a_shipped_scenario_and_owns_its_keys():
    used = {scenario.load(SCENARIOS / n)["system"] for n in SHIPPED}
    assert used == NAMES
    # the run's keys, the common nodes' (hmr.graph) and the systems': each key has one owner
    owners = [set(scenario.COMMON_SCHEMA), set(graph.SCHEMA), set(systems.SCHEMA)]
    assert sum(map(len, owners)) == len(set().union(*owners))
    assert set(scenario.SCHEMA) == set().union(*owners)


def test_an_unknown_system_is_named_with_the_choices():
    with pytest.raises(scenario.ScenarioError, match="system = 'winches': must be one of standard, "):
        scenario.validate({"system": "winches"})


def _declared(spec):
    mod = importlib.import_module(spec.module)
    return mod.param_spec(spec.params) if hasattr(mod, "param_spec") else mod.PARAMS


@pytest.mark.parametrize("name", SHIPPED)
def test_node_specs_give_each_node_exactly_its_declared_typed_parameters(name, tmp_path):
    specs, peers = launcher.graph_with_recorder(scenario.load(SCENARIOS / name), tmp_path)
    for spec in specs:
        declared = _declared(spec)
        assert set(spec.params) == set(declared), (
            f"{spec.name}: not declared {sorted(set(spec.params) - set(declared))}, "
            f"not given {sorted(set(declared) - set(spec.params))}"
        )
        for k, v in spec.params.items():
            got = Parameter.Type.from_parameter_value(v)
            assert got == ros_type(declared[k]), f"{spec.name}.{k} = {v!r}: {got.name}, declared {declared[k]}"


def test_a_wrongly_typed_parameter_is_named():
    from hmr_runtime.params import check_given

    given = {"dt_s": Parameter("dt_s", value=1), "n": Parameter("n", value=2)}
    with pytest.raises(ValueError, match=r"dt_s \(expected double, got integer 1\)"):
        check_given("plant", {"dt_s": float, "n": int}, given)
    with pytest.raises(ValueError, match="parameters not given .*: seed"):
        check_given("plant", {"dt_s": float, "seed": int}, given)


@pytest.mark.parametrize("name", SHIPPED)
def test_expected_peers_follow_from_the_specs(name):
    """Each endpoint's peer count is the number of nodes on the other end (+1 recorder for every
    publisher; the plant also reads every answer)."""
    specs = graph.node_specs(scenario.load(SCENARIOS / name))
    peers = graph.expected_peers(specs)
    for s in specs:
        for t in s.publishes:
            readers = {o.name for o in specs if o is not s and t in o.subscribes}
            if s.answer == t and s.name != "plant":
                readers.add("plant")
            assert peers[s.name][t.name] == len(readers) + 1, (s.name, t.name)
        for t in s.subscribes:
            writers = [o.name for o in specs if o is not s and t in o.publishes]
            assert writers, f"{s.name} subscribes {t.name}, which no node publishes"
            assert peers[s.name][t.name] == len(writers), (s.name, t.name)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_plant_offers_the_interface_the_plant_node_reads(name):
    """sim_nodes.models.interface: what the plant node and the in-process run read of a plant."""
    from sim_nodes.models import interface as I
    from sim_nodes.models.build import plant_from_params

    sc = scenario.load(SCENARIOS / name)
    plant = plant_from_params(graph.node_specs(sc)[0].params)
    assert isinstance(plant, I.Plant)
    assert isinstance(plant, I.ClampedPlant) == (sc.system.has_damper_states)
    if sc.actuator_ids:
        assert isinstance(plant, I.ActuatedPlant) and len(plant.actuators) == len(sc.actuator_ids)
        if isinstance(plant, I.PhysicalActuators):  # what the plant node publishes per actuator
            assert len(plant.actuator_outputs()) == len(sc.actuator_ids) and plant.supply_pa() > 0


@pytest.mark.parametrize(
    "name",
    [
        "clamping_base_5.yaml",
        "line_tension_tracking_hydraulic.yaml",
        "standard_sway.yaml",
        "closed_loop_lee_hydraulic.yaml",
    ],
)
def test_every_node_is_started_by_its_package_s_console_script(name, tmp_path):
    """The launcher starts each node the ROS way: the console script its package declares
    (setup.py / pyproject entry points), `<module>:main`."""
    from importlib.metadata import entry_points

    scripts = {e.name: e.value for e in entry_points(group="console_scripts")}
    specs, _ = launcher.graph_with_recorder(scenario.load(SCENARIOS / name), tmp_path)
    for spec in specs:
        assert scripts.get(spec.executable) == f"{spec.module}:main", spec.name


def test_the_chain_depth_of_a_step_follows_from_the_specs():
    depth = {n: graph.chain_depth(graph.node_specs(scenario.load(SCENARIOS / n))) for n in SHIPPED}
    assert depth["standard_sway.yaml"] == 4  # plant -> sensors -> estimator -> supervisor -> plant
    assert depth["line_tension_ideal_surge.yaml"] == 6  # ... -> allocator -> actuator -> valve -> plant
    assert depth["closed_loop_beyond_lee_hydraulic.yaml"] == 6
    assert depth["line_tension_tracking_hydraulic.yaml"] == 4  # plant -> demand -> actuator -> valve -> plant
    assert depth["clamping_base_5.yaml"] == 3  # plant -> supervisor -> clamp valve -> plant


WATCHED = {  # (every node that answers a step, but the plant and the supervisor; those whose loss is designed)
    "standard_sway": (["sensors", "estimator"], [""]),
    "clamping_base_5": (
        ["sensors", "estimator", "clamp_valve_pos", "clamp_valve_neg"],
        ["clamp_valve_pos", "clamp_valve_neg"],
    ),
    "line_tension_ideal_surge": (
        ["sensors", "estimator", "allocator", *[f"{k}_{a}" for k in ("actuator", "valve") for a in ACT]],
        [""],
    ),
    "closed_loop_lee_hydraulic": (
        ["sensors", "estimator", "allocator", *[f"{k}_{a}" for k in ("actuator", "valve") for a in ACT]],
        [f"valve_{a}" for a in ACT],
    ),
}


@pytest.mark.parametrize("name", sorted(WATCHED))
def test_every_system_s_supervisor_watches_every_other_node_that_answers_a_step(name):
    """Item 4's "deadlines and heartbeats of every node": the supervisor takes the clock owner's
    latency status and the lifecycle state of each node that answers a step - every one but the
    plant (the clock owner) and itself - and knows those whose loss is a designed fail-safe."""
    specs = graph.node_specs(scenario.load(SCENARIOS / f"{name}.yaml"))
    (sup,) = [s for s in specs if s.name == graph.SUPERVISOR_NODE]
    nodes, tolerated = WATCHED[name]
    assert sorted(sup.params["watched_nodes"]) == sorted(nodes)
    assert sorted(sup.params["watched_loss_tolerated"]) == sorted(tolerated)
