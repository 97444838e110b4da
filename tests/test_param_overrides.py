"""`hmr run --param NODE.KEY=VALUE` (issue 11 item 6): a node's ROS parameter set past the scenario,
every bad input refused before any process starts, naming it."""

from __future__ import annotations

import pytest
import yaml
from conftest import SCENARIOS

from hmr import graph, scenario
from hmr.cli import main
from hmr.launcher import graph_with_recorder, write_params
from hmr.schema import ScenarioError

LEE = SCENARIOS / "line_tension_ideal_surge.yaml"


def specs():
    return graph.node_specs(scenario.load(LEE))


def test_an_override_reaches_the_node_s_params_file_with_the_parameter_s_type(tmp_path):
    sc = scenario.load(LEE)
    got, peers = graph_with_recorder(sc, tmp_path, params=["allocator.kp_n_m=2500000", "sensors.seed=7"])
    alloc = next(s for s in got if s.name == "allocator")
    assert alloc.params["kp_n_m"] == 2.5e6 and isinstance(alloc.params["kp_n_m"], float)  # an int taken as float
    write_params(alloc, peers["allocator"], tmp_path / "allocator.yaml")
    assert yaml.safe_load((tmp_path / "allocator.yaml").read_text())["allocator"]["ros__parameters"]["kp_n_m"] == 2.5e6
    assert next(s for s in got if s.name == "sensors").params["seed"] == 7
    # the scenario's own value elsewhere untouched
    assert next(s for s in graph.node_specs(sc) if s.name == "allocator").params["kp_n_m"] != 2.5e6


@pytest.mark.parametrize(
    ("item", "named"),
    [
        ("nope.kp_n_m=1", "no node 'nope'"),
        ("allocator.nope=1", "node allocator has no parameter 'nope'"),
        ("allocator.kp_n_m=fast", "'fast' is not a finite number"),
        ("allocator.kp_n_m=.nan", "not a finite number"),
        ("sensors.seed=1.5", "1.5 is not an int"),
        ("estimator.model=wave_force", "shapes the run"),
        ("allocator.dt_s=0.02", "shapes the run"),
        ("plant.mode=realtime", "shapes the run"),
        ("plant.lockstep_timeout_s=100", "shapes the run"),
        ("plant.step_budget_s=0", "shapes the run"),
        ("valve_front_1.valve_id=aft_1", "shapes the run"),
        ("allocator.actuator_directions=[1, 1]", "expected a list of 4"),
        ("allocator.actuator_ids=[a, b, c, d]", "shapes the run"),
        # (the supervisor's frozen-sensor monitor is on only for a noisy sensor: one value for both)
        ("sensors.tension_noise_n=0", "other nodes are set from sensors.tension_noise_n"),
        ("sensors.position_noise_m=0", "other nodes are set from sensors.position_noise_m"),
        ("allocator.kp_n_m", "expected NODE.KEY=VALUE"),
        ("kp_n_m=1", "expected NODE.KEY=VALUE"),
    ],
)
def test_a_bad_override_is_refused_naming_it(item, named):
    with pytest.raises(ScenarioError, match=named):
        graph.override_params(specs(), [item])


def test_hmr_run_refuses_a_bad_param_before_any_process_starts(tmp_path, capsys):
    bag = tmp_path / "bag"
    assert main(["run", str(LEE), "--bag", str(bag), "--param", "allocator.kp_n_m=fast"]) == 2
    assert "kp_n_m" in capsys.readouterr().err and not bag.exists()
