"""Behaviour is preserved (issue 9): every shipped scenario, shortened, through the in-process run
gives exactly the arrays it gave when tests/digests.json was written (`tools/digests.py --update`,
run before a refactor and only re-run, said in the commit, when a figure is meant to change). The
DDS graph's bags are checked against digests in tests/dds/test_graph.py."""

import json
import os
import sys

import pytest
from conftest import REPO

sys.path.insert(0, str(REPO / "tools"))
import digests  # noqa: E402

STORED = json.loads(digests.DIGESTS.read_text())["inprocess"]


def test_every_shipped_scenario_has_a_digest():
    assert sorted(STORED) == sorted(p.name for p in digests.SCENARIOS.glob("*.yaml"))


@pytest.mark.parametrize("name", sorted(STORED))
def test_in_process_results_are_bit_identical_to_the_recorded_digest(name):
    now = digests.inprocess_digest(digests.SCENARIOS / name)
    assert now == STORED[name], (
        sorted(k for k in now if now[k] != STORED[name].get(k)),
        # (the floating-point paths the digests depend on: tools/bootstrap.sh pins them)
        {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")},
    )
