"""Clamping-system studies on the pure cores (issue 3): the free decay per valve diameter."""

from itertools import pairwise

import numpy as np
import pytest

from hmr.studies.clamp import free_decay

# (a study: `make test-all`, not `make test` - see pyproject's markers)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def decays():
    return {d: free_decay(d, record_s=120.0) for d in (0.05, 0.04, 0.03, 0.02, 0.01)}


def test_free_decay_damping_rises_as_the_control_valve_closes(decays):
    """The working principle (thesis 4.4, Table 4-1): closing the valve damps more. Protocol in
    hmr/studies/clamp.py (released from 0.05 m, inside the fender pre-compression)."""
    c2 = [decays[d].c2_n_s2_m2 for d in (0.05, 0.04, 0.03, 0.02, 0.01)]
    c1 = [decays[d].c1_n_s_m for d in (0.05, 0.04, 0.03, 0.02, 0.01)]
    assert all(b > a for a, b in pairwise(c2)), c2
    assert all(b > a for a, b in pairwise(c1)), c1
    # same order of magnitude as Table 4-1's c2 at the open end (44.3e3 thesis units)
    assert 1e7 < c2[0] < 1e8


def test_free_decay_of_the_open_clamp_rings_on_fenders_and_lines(decays):
    """What governs k_eq in our model: with the valve passing the slow free-decay flow the clamp is
    as stiff as its fenders (2 sides x 5 x 1,750 kN/m) plus the lines (1,150 kN/m)."""
    r = decays[0.05]
    assert r.k_eq_n_m == pytest.approx(10 * 1.75e6 + 1.15e6, rel=0.05)
    assert len(r.peaks_m) > 8 and np.all(np.diff(r.peaks_m) < 0)


def test_frequency_sweep_peak_falls_as_the_valve_closes():
    """Figure 4-15's working principle: with the control valve held more closed, the resonance peak
    of the cargo between the clamps is lower (1,000 kN, 5 devices per side; `hmr clamp sweep` runs
    the whole curve)."""
    from hmr.studies.clamp import frequency_response

    omegas = (0.2, 0.3, 0.4)
    open_valve = [frequency_response(0.05, w) for w in omegas]
    closed_more = [frequency_response(0.02, w) for w in omegas]
    assert max(closed_more) < 0.5 * max(open_valve)
