"""Cargo between the clamping structures (issue 3, pure core): equilibrium, push-only contact,
stiffening as the control valves close."""

import numpy as np
import pytest

from control_nodes.core.clamp_valve import ClampValveController
from control_nodes.core.supervisor import ClampSupervisor
from sim_nodes.models.clamping import ClampingPlant
from sim_nodes.models.excitation import HarmonicExcitation
from sim_nodes.models.lines import standard_lines
from sim_nodes.models.plant import BodyParameters

BODY = BodyParameters(158e6, 0.0, 131.4e3)


def plant(force: HarmonicExcitation, n: int = 5) -> ClampingPlant:
    return ClampingPlant(BODY, force, standard_lines(1.15e6, 1e6), n)


def test_installed_devices_hold_the_cargo_in_equilibrium():
    p = plant(HarmonicExcitation((0.0,), (1.0,)))
    for _ in range(100):
        p.step(0.1, [0.05, 0.05])
    assert abs(p.position_m) < 1e-6
    a, b = p.side_state(0), p.side_state(1)
    assert a.in_contact and b.in_contact
    assert a.contact_force_n == pytest.approx(b.contact_force_n, rel=1e-6)
    # each pad presses with the fender pre-compression plus the settled pressure's net force
    assert a.contact_force_n == pytest.approx(a.device_force_n, rel=1e-3)


def static_push(diameter_m: float) -> float:
    """Displacement after a slow 1,000 kN push (ramped over 5 s), held to t = 30 s."""
    exc = HarmonicExcitation((1e6,), (1e-9,), (np.pi / 2,), ramp_s=5.0)  # sin(0 t + pi/2) = 1: a ramped constant
    p = plant(exc)
    for _ in range(300):
        p.step(0.1, [diameter_m, diameter_m])
    return p.position_m


def test_closed_valves_make_the_clamp_stiff():
    x_closed, x_open = static_push(0.0), static_push(0.05)
    assert 0 < x_closed < 2e-3  # of order F / (5 x 1e9 N/m) plus the contact
    assert x_open > 20 * x_closed  # the open valve lets the piston creep in


def test_devices_only_push():
    p = plant(HarmonicExcitation((25e6,), (0.63,), ramp_s=10.0))
    forces = []
    for _ in range(600):
        p.step(0.05, [0.05, 0.05])
        for i in (0, 1):
            forces.append(p.side_state(i).contact_force_n)
    forces = np.array(forces)
    assert (forces >= 0.0).all()
    assert (forces == 0.0).any()  # the cargo comes free of a side at times (open valves)


def test_clamp_valve_schedule_and_fail_safe():
    c = ClampValveController(0.05, 100.0, 700.0)
    assert c.diameter_m(50.0) == 0.05
    assert c.diameter_m(400.0) == pytest.approx(0.025)
    assert c.diameter_m(700.0) == 0.0 and c.diameter_m(900.0) == 0.0
    c.trip()
    assert c.diameter_m(50.0) == 0.0 and c.fail_safe
    with pytest.raises(ValueError, match="close_end_s"):
        ClampValveController(0.05, 700.0, 100.0)


def test_supervisor_faults_on_implausible_damper_state_or_injected_fault_and_latches():
    ok = [("pos", 6.4e5, 6.4e5, 0.1, 2e6), ("neg", 6.4e5, 6.4e5, 0.1, 2e6)]
    s = ClampSupervisor(relief_pa=300e5)
    assert not any(s.check(t, ok) for t in np.arange(0.0, 1000.0, 10.0))  # no fault of its own
    assert s.state == "normal"
    s = ClampSupervisor()
    assert s.check(5.0, [ok[0], ("neg", float("nan"), 6.4e5, 0.1, 2e6)])
    assert "damper neg state not finite" in s.reason and s.fault_time_s == 5.0 and s.state == "fail_safe"
    assert s.check(6.0, ok)  # latched
    s = ClampSupervisor()
    assert s.check(1.0, [("pos", -1.0, 6.4e5, 0.1, 2e6)]) and "damper pos negative absolute pressure" in s.reason
    s = ClampSupervisor(fault_at_s=300.0)
    assert not s.check(299.95, ok) and s.check(300.0, ok) and "injected" in s.reason


def test_clamp_supervisor_degrades_at_the_relief_setting_and_recovers_and_fails_safe_on_a_stale_input():
    """The supervisors' state machine on the clamping system (issue 11 item 4): P1 - P2 past the
    relief setting warns (degraded: the relief valve opens, a designed protection), back to normal
    once clear for recover_s; the damper states older than their max age fail safe (latched)."""
    ok = [("pos", 6.4e5, 6.4e5, 0.1, 2e6), ("neg", 6.4e5, 6.4e5, 0.1, 2e6)]
    high = [("pos", 307e5, 6.4e5, 0.1, 2e6), ok[1]]  # (P1 - P2 = 300.6 bar)
    s = ClampSupervisor(relief_pa=300e5, recover_s=2.0, input_topics=("/d",), max_input_age_s=0.1)
    assert not s.check(0.0, ok, {"/d": 0.0}) and s.state == "normal"
    assert (
        not s.check(1.0, high, {"/d": 0.0})
        and s.state == "degraded"
        and "damper pos at its relief (P1 - P2)" in s.reason
    )
    assert not s.check(2.0, ok, {"/d": 0.0}) and s.state == "degraded"  # (clear since 2.0 s)
    assert not s.check(3.9, ok, {"/d": 0.0}) and s.state == "degraded"
    assert not s.check(4.0, ok, {"/d": 0.0}) and s.state == "normal"
    assert not s.check(5.0, ok, {"/d": 0.1}) and s.state == "normal"  # (at the max age: not past it)
    assert s.check(5.05, ok, {"/d": 0.15}) and "input /d age fault: 0.15 s above 0.1 s" in s.reason
    assert s.check(6.0, ok, {"/d": 0.0}) and s.state == "fail_safe"  # latched
    with pytest.raises(ValueError, match="max_input_age_s"):
        ClampSupervisor(input_topics=("/d",))


def test_supervisor_fault_closes_every_clamp_valve_in_process():
    """The whole clamping loop in one process: the injected fault at 30 s closes both sides' valves
    at once (the schedule alone would still have them 0.05 m open until 40 s), and they stay closed."""
    from hmr import inprocess, scenario

    sc = scenario.load(
        "ros_ws/scenarios/clamping_base_5.yaml",
        [
            "duration_s=50",
            "clamping.close_start_s=40",
            "clamping.close_end_s=45",
            "supervisor.fault_at_s=30",
            "summary.settle_after_s=46",
            "excitation.ramp_s=10",
        ],
    )
    r = inprocess.run(sc)
    t = r.t_s[:-1]
    d = r.clamp_diameters_m[:-1]
    assert (d[t < 30.0] == 0.05).all()
    assert (d[t >= 30.0] == 0.0).all()


@pytest.mark.parametrize("mass_kg", [2500.0, 10000.0])
def test_sensitivity_to_the_piston_mass_is_small(mass_kg):
    """Piston + rod + pad mass is our choice (5 t): a 1,000 kN push ends within 2 % of the same place."""
    from sim_nodes.models.damper import DamperParameters

    exc = HarmonicExcitation((1e6,), (1e-9,), (np.pi / 2,), ramp_s=5.0)

    def push(m):
        p = ClampingPlant(BODY, exc, standard_lines(1.15e6, 1e6), 5, DamperParameters(piston_mass_kg=m))
        for _ in range(200):
            p.step(0.1, [0.02, 0.02])
        return p.position_m

    assert push(mass_kg) == pytest.approx(push(5000.0), rel=0.02)


def test_clamp_supervisor_fails_safe_on_a_side_it_does_not_know_or_a_side_gone_quiet_naming_the_values():
    ok = [("pos", 6.4e5, 6.4e5, 0.1, 2e6), ("neg", 6.4e5, 6.4e5, 0.1, 2e6)]
    s = ClampSupervisor()
    assert s.check(1.0, [*ok, ("left", -5.0, 6.4e5, 0.1, 2e6)])  # (a hardware driver's own ids: not judged blind)
    assert "damper states of a side it does not know" in s.reason and "'left'" in s.reason
    s = ClampSupervisor(side_timeout_s=0.5)
    assert not any(s.check(t, ok) for t in (0.0, 0.05, 0.1))
    assert not s.check(0.6, ok[:1])  # (neg last seen at 0.1 s: 0.5 s, not past it)
    assert s.check(0.65, ok[:1]) and "damper neg: no state for 0.55 s" in s.reason
    s = ClampSupervisor()
    assert s.check(2.0, [ok[0], ("neg", 6.4e5, float("inf"), 0.1, 2e6)])
    assert "damper neg state not finite (side neg: P1 640000.0, P2 inf" in s.reason


def test_clamp_supervisor_judges_the_worst_of_several_states_of_one_side():
    """A hardware driver may publish one state per device under its side's id: one bad device is
    enough (the last state of a side must not hide an earlier one)."""
    ok = [("pos", 6.4e5, 6.4e5, 0.1, 2e6), ("neg", 6.4e5, 6.4e5, 0.1, 2e6)]
    assert ClampSupervisor().check(0.0, [("pos", float("nan"), 6.4e5, 0.1, 2e6), *ok])
    assert ClampSupervisor().check(0.0, [("neg", -1.0, 6.4e5, 0.1, 2e6), *ok])
    s = ClampSupervisor(relief_pa=300e5)
    assert not s.check(0.0, [("pos", 310e5, 6.4e5, 0.1, 2e6), *ok]) and s.state == "degraded"


def test_each_supervisor_status_names_its_own_system_s_fail_safe_action():
    from control_nodes.core.system_supervisor import FAIL_SAFE_ACTIONS, Limit, SystemSupervisor
    from control_nodes.status import supervisor_status

    sup = SystemSupervisor([Limit("x", "x", fault=1.0)])
    sup.update(1.0, {"x": 2.0})
    for system in ("line_tension", "line_tension_ideal", "clamping"):
        (st,) = supervisor_status(sup, "s", "hw", system, None).status
        values = {kv.key: kv.value for kv in st.values}
        assert st.level == st.ERROR and values["state"] == "fail_safe" and values["action"] == FAIL_SAFE_ACTIONS[system]
