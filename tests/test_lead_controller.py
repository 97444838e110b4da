"""The example force controller `lead` (README "How to extend": a new controller is its module in
control_nodes/core/ and one entry in FORCE_CONTROLLERS)."""

import numpy as np
import pytest
from conftest import SCENARIOS

from control_nodes.core.actuator_controller import ProportionalForceController
from control_nodes.core.build import FORCE_CONTROLLERS
from control_nodes.core.lead_controller import LeadForceController
from hmr import inprocess, scenario


def test_without_lead_it_is_the_thesis_p_loop():
    lead, p = LeadForceController(2e-6, 0.0, 0.05), ProportionalForceController(2e-6)
    for sp, meas in [(1e5, 0.0), (3e5, 2.9e5), (0.0, 4e5), (2e6, 0.0)]:
        assert lead.command(sp, meas) == p.command(sp, meas)


def test_a_ramping_error_gets_the_lead_and_the_command_saturates():
    c = LeadForceController(1e-6, 0.5, 0.05)
    assert c.command(1e5, 0.0) == pytest.approx(0.1)  # first step: no derivative yet
    assert c.command(1.1e5, 0.0) == pytest.approx(1e-6 * (1.1e5 + 0.5 * 1e4 / 0.05))  # e + tau de/dt
    assert c.command(1e7, 0.0) == 1.0 and c.command(-1e7, 0.0) == -1.0
    with pytest.raises(ValueError, match="dt_s"):
        LeadForceController(1e-6, 0.5, 0.0)


def test_it_is_a_scenario_choice_and_cancelling_the_spool_lag_tracks_lee_s_setpoints_closer():
    """Lee's loop on the four hydraulic cylinders (0.5 s spool): with the lead the cylinders follow
    the allocator's setpoints with less than half P's error (measured 89 vs 281 kN RMS; both loops
    mostly saturated, the lead switching ahead of the error), and the motion stays in the limit."""
    assert "lead" in FORCE_CONTROLLERS
    err = {}
    for c in ("p", "lead"):
        sc = scenario.load(
            SCENARIOS / "closed_loop_lee_hydraulic.yaml",
            ["duration_s=60", "summary.settle_after_s=20", f"actuators.controller={c}"],
        )
        r = inprocess.run(sc)
        w = r.t_s >= 20
        err[c] = float(np.sqrt(np.mean((r.setpoints_n - r.tensions_n)[w] ** 2)))
        assert np.abs(r.x_m[w]).max() < 0.15
    assert err["lead"] < 0.5 * err["p"], err
    with pytest.raises(scenario.ScenarioError, match="must be one of p, ff_pi, lead"):
        scenario.load(SCENARIOS / "closed_loop_lee_hydraulic.yaml", ["actuators.controller=pid"])
