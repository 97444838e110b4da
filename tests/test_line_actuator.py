"""Line tension actuator, pure core (issue 4): orifice and choked flow against hand calculation,
fluid balance, a closed valve holds tension, the pneumatic chamber is isentropic."""

import math

import pytest

from sim_nodes.models.excitation import regular
from sim_nodes.models.line_actuator import ActuatorParameters, LineTensionActuator, SupplyBank, gas_mass_flow_kg_s
from sim_nodes.models.line_tension_plant import LineTensionPlant
from sim_nodes.models.plant import BodyParameters

K_2X58 = 2 * 100e6 / 58.0  # two 58 m Dyneema lines, EA 100,000 kN (Table 5-2)


class Rig:
    """One actuator on its lines in the plant, the cargo moved along `motion` (a tracking run)."""

    def __init__(self, medium: str, motion=lambda t: 0.0, bank=None) -> None:
        self.actuator = LineTensionActuator(ActuatorParameters(medium=medium), K_2X58, 10e3, 1)
        self.plant = LineTensionPlant(
            BodyParameters(1e8, 0.0, 0.0),
            regular(0.0, 1.0, 0.0),
            [],
            [self.actuator],
            ["a"],
            bank,
            cargo_motion=motion,
            cargo_velocity=lambda t: (motion(t + 1e-4) - motion(t - 1e-4)) / 2e-4,
        )

    @property
    def y(self):
        return self.plant.actuator_state(0)

    @property
    def tension_n(self) -> float:
        return float(self.plant.actuator_tensions_n[0])

    def step(self, dt_s: float, opening: float) -> None:
        self.plant.step(dt_s, [opening])

    def supply_pa(self) -> float:
        return self.plant.supply_pa()


def rig(medium: str, motion=lambda t: 0.0, bank=None) -> Rig:
    return Rig(medium, motion, bank)


def test_choked_gas_flow_against_hand_calculation():
    # 300 bar, 293 K nitrogen into 1 bar through 1 cm2, kd 0.7:
    # m = kd A p0 / sqrt(T0) sqrt(gamma / R) (2 / (gamma + 1))^((gamma + 1) / (2 (gamma - 1)))
    #   = 0.7 x 1e-4 x 3e7 / 17.117 x 0.068680 x 0.578704 = 4.876 kg/s
    m = gas_mass_flow_kg_s(300e5, 293.0, 1e5, 1e-4, 0.7, 296.8, 1.4)
    assert m == pytest.approx(4.876, rel=2e-3)
    # choked: the downstream pressure does not matter below the critical ratio 0.528 (5-17)
    assert gas_mass_flow_kg_s(300e5, 293.0, 150e5, 1e-4, 0.7, 296.8, 1.4) == pytest.approx(m, rel=1e-12)
    assert gas_mass_flow_kg_s(1e5, 293.0, 300e5, 1e-4, 0.7, 296.8, 1.4) == pytest.approx(-m, rel=1e-12)


def test_unchoked_gas_flow_is_continuous_at_the_critical_ratio_and_vanishes_at_equal_pressure():
    crit = (2 / 2.4) ** (1.4 / 0.4)
    assert crit == pytest.approx(0.5283, abs=1e-4)
    below = gas_mass_flow_kg_s(100e5, 293.0, 100e5 * crit * (1 - 1e-9), 1e-4, 0.7, 296.8, 1.4)
    above = gas_mass_flow_kg_s(100e5, 293.0, 100e5 * crit * (1 + 1e-9), 1e-4, 0.7, 296.8, 1.4)
    assert above == pytest.approx(below, rel=1e-6)
    # unchoked by hand at p_d / p_u = 0.9: m = kd A p_u / sqrt(T) r^(1/g) sqrt(2 g / (R (g - 1)) (1 - r^((g - 1) / g)))
    r = 0.9
    hand = (
        0.7
        * 1e-4
        * 100e5
        / math.sqrt(293.0)
        * r ** (1 / 1.4)
        * math.sqrt(2 * 1.4 / (296.8 * 0.4) * (1 - r ** (0.4 / 1.4)))
    )
    assert gas_mass_flow_kg_s(100e5, 293.0, 90e5, 1e-4, 0.7, 296.8, 1.4) == pytest.approx(hand, rel=1e-12)
    assert gas_mass_flow_kg_s(100e5, 293.0, 100e5, 1e-4, 0.7, 296.8, 1.4, laminar_dp_pa=1e4) == 0.0


def test_hydraulic_valve_flow_against_the_orifice_law():
    a = LineTensionActuator(ActuatorParameters(), K_2X58, 10e3, 1)
    y = a.initial_state()
    p2 = a.pressure_pa(y)
    m_in, m_out, _ = a.mass_flows(y, 0.5, 300e5)
    area = math.pi / 4 * (0.5 * 0.1) ** 2  # half the spool travel: a 0.05 m orifice
    rho_s = 872.0 * math.exp((300e5 - 1e5) / 2.2e9)
    assert m_in / rho_s == pytest.approx(0.7 * area * math.sqrt(2 * (300e5 - p2) / rho_s), rel=1e-3)
    assert m_out == 0.0
    m_in, m_out, _ = a.mass_flows(y, -1.0, 300e5)
    assert m_in == 0.0 and m_out > 0.0
    assert a.mass_flows(y, 0.0, 300e5)[:2] == (0.0, 0.0)


@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_fluid_delivered_by_the_supply_is_the_fluid_gained_by_the_chamber(medium):
    r = rig(medium)
    m0 = r.y[1]
    for _ in range(100):
        r.step(0.02, 0.3)  # supply -> chamber only
    rho_s = r.actuator.supply_density(300e5)
    assert r.y[1] - m0 == pytest.approx(rho_s * r.actuator.supplied_volume_m3(r.y), rel=1e-6)
    assert r.tension_n > 500e3  # and it pulled the lines in


@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_a_closed_valve_holds_the_tension(medium):
    r = rig(medium)
    while r.tension_n < 2000e3:
        r.step(0.02, 0.3)
    for _ in range(10):
        r.step(0.02, 0.0)  # let the seal-friction transient settle
    held = r.tension_n
    for _ in range(1500):  # 30 s closed
        r.step(0.02, 0.0)
    assert r.tension_n == pytest.approx(held, rel=1e-6)


def test_pneumatic_closed_chamber_is_isentropic():
    """Valve closed, cargo moved slowly 0.2 m away from the actuator: P V^gamma stays what it was
    (5-15 with no flow)."""
    r = rig("pneumatic", motion=lambda t: -0.2 * min(max(t, 0.0), 20.0) / 20.0)
    a = r.actuator

    def pv_gamma():
        return a.pressure_pa(r.y) * a.volume_m3(r.y[0]) ** 1.4

    while r.tension_n < 1500e3:
        r.step(0.02, 0.5)
    r.plant.t = -1.0  # the cargo starts moving 1 s from now
    start, t0 = pv_gamma(), r.tension_n
    for _ in range(1000):
        r.step(0.02, 0.0)
    assert pv_gamma() == pytest.approx(start, rel=1e-5)
    assert r.tension_n > t0  # the gas spring took up the cargo's pull


def test_pressure_bank_pressure_falls_with_outflow_and_the_pump_recovers_it():
    bank = SupplyBank("hydraulic", volume_m3=2.0, precharge_pa=150e5, pump_power_w=2e6)
    r = rig("hydraulic", bank=bank)
    assert r.supply_pa() == pytest.approx(300e5, rel=1e-9)
    for _ in range(100):
        r.step(0.02, 0.6)
    low = r.supply_pa()
    assert low < 290e5  # the bank gave oil
    for _ in range(3000):
        r.step(0.02, 0.0)  # valve closed: the pump refills
    assert r.supply_pa() > low + 0.9 * (300e5 - low)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="medium"):
        ActuatorParameters(medium="steam")
    with pytest.raises(ValueError, match="line_stiffness"):
        LineTensionActuator(ActuatorParameters(), 0.0, 10e3, 1)
    with pytest.raises(ValueError, match="precharge"):
        SupplyBank("hydraulic", volume_m3=1.0, precharge_pa=400e5)


def test_closed_nitrogen_loop_conserves_gas_and_the_return_tank_fills():
    """Pneumatic, bank with a closed return tank (the thesis's E.3 proposal): the actuator draws
    from the supply tank and vents into the return tank, the compressor moves gas back - the gas in
    supply tank + return tank + chamber stays what it was, and the return pressure rises with venting."""
    from sim_nodes.models.excitation import regular
    from sim_nodes.models.line_tension_plant import LineTensionPlant
    from sim_nodes.models.plant import BodyParameters

    bank = SupplyBank("pneumatic", volume_m3=5.0, pump_power_w=0.5e6, return_volume_m3=5.0, return_precharge_pa=2e5)
    act = LineTensionActuator(ActuatorParameters(medium="pneumatic"), K_2X58, 10e3, 1)
    plant = LineTensionPlant(
        BodyParameters(1e8, 0.0, 0.0),
        regular(0.0, 1.0, 0.0),
        [],
        [act],
        ["front_1"],
        bank,
        cargo_motion=lambda t: 0.0,
        cargo_velocity=lambda t: 0.0,
    )
    i = plant._bank_index

    def gas():
        return plant.y[i] + plant.y[i + 2] + plant.actuator_state(0)[1]

    m0, p_ret0 = gas(), plant.return_pa()
    for k in range(400):  # fill to ~2,000 kN, then vent, 8 s each
        plant.step(0.02, [0.4 if k < 200 else -0.4])
    assert gas() == pytest.approx(m0, rel=1e-6)
    assert plant.return_pa() > p_ret0 + 0.2e5
    with pytest.raises(ValueError, match="return_volume_m3"):
        SupplyBank("hydraulic", volume_m3=2.0, return_volume_m3=1.0)


@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_a_parted_line_carries_nothing_and_the_freed_rod_runs_to_its_stroke_end_not_past_it(medium):
    """faults.line_break on the thesis's cylinders: from the step it parts, no tension whatever the
    valve does; with the supply open the rod, free of its lines, retracts to the end of its stroke
    (the end stop holds it there: a penetration of the stop's stiffness, not beyond)."""
    r = rig(medium)
    while r.tension_n < 1000e3:
        r.step(0.02, 0.3)
    r.plant.break_line(0)
    stroke = r.actuator.p.stroke_m
    for _ in range(500):  # 10 s with the supply open, as a force loop that lost its line would command
        r.step(0.02, 1.0)
        assert r.tension_n == 0.0
        assert r.y[0] <= stroke + 0.01  # (never far past the end stop)
    assert r.y[0] > stroke - 0.01  # it got there
    p_end = r.actuator.pressure_pa(r.y)
    assert p_end == pytest.approx(300e5, rel=0.02)  # the chamber at the supply: nothing left to pull
    for _ in range(50):
        r.step(0.02, -1.0)  # vented: still nothing on the line
        assert r.tension_n == 0.0


@pytest.mark.parametrize("medium", ["hydraulic", "pneumatic"])
def test_a_lost_supply_line_isolates_the_bank_the_cylinders_see_the_forced_pressure(medium):
    """faults.supply_loss with a pressure bank: the supply line from the bank lost - the cylinders'
    valves see pressure_bar, and the bank, drawn from by nothing, keeps its charge; once the line is
    back the cylinders see the bank again."""
    bank = SupplyBank(medium, volume_m3=2.0, precharge_pa=150e5, pump_power_w=2e6)
    r = rig(medium, bank=bank)
    i = r.plant._bank_index
    r.plant.supply_override_pa = 50e5
    stored = r.plant.y[i]
    assert r.supply_pa() == 50e5
    for _ in range(100):
        r.step(0.02, 0.6)  # supply open, as a force loop short of tension commands
        assert r.plant.y[i] >= stored - 1e-9 * abs(stored)  # nothing drawn from the bank
        assert r.actuator.pressure_pa(r.y) <= 50e5 * 1.001  # the chamber never above the supply it sees
    r.plant.supply_override_pa = None
    assert r.supply_pa() == pytest.approx(bank.pressure_pa(r.plant.y[i]), rel=1e-12)
    assert r.supply_pa() > 290e5
