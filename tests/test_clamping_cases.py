"""The thesis's clamping cases (issue 3, SPEC 3) end to end in one process - the same cores and
order as the DDS graph - on a compressed schedule so the suite stays short: valves open until
20 s, closed by 200 s, 300 s in all (the scenarios' own 100 -> 700 s over 1,000 s run through the
graph for the README's table)."""

import numpy as np
import pytest

from hmr import inprocess, scenario

# (a study: `make test-all`, not `make test` - see pyproject's markers)
pytestmark = pytest.mark.slow

COMPRESSED = [
    "duration_s=300",
    "clamping.close_start_s=20",
    "clamping.close_end_s=200",
    "excitation.ramp_s=20",
    "summary.settle_after_s=220",
]


def run(name: str, *extra: str):
    sc = scenario.load(f"ros_ws/scenarios/{name}.yaml", COMPRESSED + list(extra))
    r = inprocess.run(sc)
    settled = r.t_s >= sc["summary.settle_after_s"]
    return float(np.abs(r.x_m[settled]).max()), float(r.contact_force_n.max())


@pytest.fixture(scope="module")
def base():
    return {n: run("clamping_base_5", f"clamping.devices_per_side={n}") for n in (5, 10)}


def test_base_case_ends_within_the_limit_with_5_and_with_10_devices_per_side(base):
    assert base[5][0] <= 0.15 and base[10][0] <= 0.15


def test_more_devices_share_the_load(base):
    assert base[10][1] < base[5][1]


def test_near_standard_resonance_stays_within_the_limit():
    final, _ = run("clamping_near_standard_resonance")
    assert final <= 0.15


def test_near_the_new_resonance_within_the_limit_once_closed():
    final, _ = run("clamping_near_new_resonance")
    assert final <= 0.15
