"""The in-process run (the graph's nodes on the in-memory bus) against an independent reference:
the hand-written loop it replaced (tests/reference_loop.py, calling the cores directly). Every
result array, bit for bit, NaN where the reference has NaN, for every shipped scenario (shortened
as tools/digests.py shortens them) and for a few full-length ones."""

import sys

import numpy as np
import pytest
import reference_loop
from conftest import REPO, SCENARIOS

from hmr import inprocess, scenario

sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.yaml"))


def check(sc):
    new, ref = inprocess.run(sc), reference_loop.run(sc)
    assert set(new.__dict__) == set(ref.__dict__)
    for k, a in new.__dict__.items():
        b = getattr(ref, k)
        assert a.shape == b.shape, k
        assert np.array_equal(a, b, equal_nan=True), f"{sc.name}: {k} differs from the reference loop"


@pytest.mark.parametrize("name", SHIPPED)
def test_every_array_equals_the_reference_loop(name):
    check(scenario.load(SCENARIOS / name, digests.short_overrides(SCENARIOS / name)))


@pytest.mark.parametrize(
    "name,sets",
    [
        ("standard_sway.yaml", ["duration_s=200", "summary.settle_after_s=100"]),
        ("line_tension_tracking_pneumatic.yaml", []),
        ("closed_loop_beyond_lee_pneumatic.yaml", ["duration_s=200", "summary.settle_after_s=100"]),
        ("standard_surge.yaml", ["mode=realtime", "duration_s=60", "summary.settle_after_s=30"]),
        (
            "closed_loop_lee_hydraulic.yaml",
            # (half the samples lost: the line tension supervisor would fail safe on a silent sensor,
            # which the reference loop does not model - its timeout out of the way)
            [
                "sensors.dropout_probability=0.5",
                "duration_s=60",
                "summary.settle_after_s=30",
                "supervisor.position_timeout_s=60",
            ],  # fmt: skip
        ),
    ],
)
@pytest.mark.slow  # (minutes of sim time each: make test-all)
def test_longer_and_unusual_runs_equal_the_reference_loop(name, sets):
    check(scenario.load(SCENARIOS / name, sets))
