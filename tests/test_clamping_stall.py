"""A defect found by the fresh-clone run of 2026-12-17, fixed and kept as a regression test: the
clamping plant with one side's control valves closed from step 1 (its clamp valve node killed at
the start) stalled at step 628 (t = 31.4 s). The open side's chamber 1 reached the vapour-pressure
floor, which was a switch in the right-hand side (dP1/dt set to 0 at Pv): the chamber emptied
faster than the valves filled it, the state sat on the switch, and the adaptive integrator
(RK45 and LSODA alike) took ~90 s of wall time - millions of evaluations - for one 50 ms step.
The floor is now continuous (DampingDevice.vapour_factor). Counted in right-hand-side
evaluations, not seconds."""

from __future__ import annotations

from conftest import SCENARIOS

from hmr import graph, scenario
from sim_nodes.models.build import plant_from_params

EVALUATIONS = 200_000  # a normal step takes a few hundred (the worst here ~1,600); the stall, millions


class Stalled(Exception):
    pass


def test_one_side_closed_from_the_start_steps_through_the_cavitation_floor():
    sc = scenario.load(
        SCENARIOS / "clamping_base_5.yaml",
        ["duration_s=60", "clamping.close_start_s=40", "clamping.close_end_s=55", "summary.settle_after_s=56",
         "excitation.ramp_s=10"],
    )  # fmt: skip
    p = graph.node_specs(sc)[0].params
    core = plant_from_params(p)
    count = [0]
    rhs = core.rhs

    def counted(t, y, d):
        count[0] += 1
        if count[0] > EVALUATIONS:
            raise Stalled(f"step over {EVALUATIONS} evaluations at t = {t:.4f} s")
        return rhs(t, y, d)

    core.rhs = counted
    most = 0
    for k in range(700):  # (the stall is at step 628)
        count[0] = 0
        core.step(p["dt_s"], [0.0 if k >= 1 else 0.05, 0.05])  # pos closed from step 1, neg open
        most = max(most, count[0])
    assert most <= EVALUATIONS  # (a stalled step raises Stalled before it gets here)
