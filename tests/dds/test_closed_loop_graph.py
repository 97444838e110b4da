"""Issue 8 end to end: a shortened surge base case through the complete system over DDS in lockstep
meets the target, and is bit-identical to the in-process run."""

import json

import numpy as np
import pytest

from hmr import inprocess, scenario, summary
from hmr_runtime import topics as T

# (a study: `make test-all`, not `make test` - see pyproject's markers)
pytestmark = pytest.mark.slow


@pytest.mark.dds
def test_shortened_beyond_lee_base_case_over_dds_in_lockstep_meets_the_target(runs):
    rc, out, err, bag = runs.run(
        "closed_loop_beyond_lee_hydraulic.yaml",
        "duration_s=150",
        "excitation.ramp_s=30",
        "summary.settle_after_s=100",
        name="beyond",
    )
    assert rc == 0, err
    s = json.loads((bag / "summary.json").read_text())
    assert s["recording"]["complete"], s["recording"]
    for key in (
        "settled_max_abs_surge_m",
        "max_line_tension_kn",
        "min_line_tension_kn",
        "system_peak_power_mw",
        "system_mean_power_mw",
        "installed_power_exceeded",
    ):
        assert key in s
    assert (
        s["settled_max_abs_surge_m"] <= 0.15 and s["max_line_tension_kn"] <= 1100 and not s["installed_power_exceeded"]
    )
    assert s["estimator"]["nis_consistent"]
    sc = scenario.load(bag / "scenario.yaml")
    ref = inprocess.run(sc)
    x = summary.series(bag, T.RELATIVE_MOTION.name, {"x": lambda m: m.pose.pose.position.x})["x"]
    assert np.array_equal(x, ref.x_m)
