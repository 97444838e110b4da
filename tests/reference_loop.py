"""TEST REFERENCE, not part of the project: the hand-written in-process loop as it was at fb2981f,
before hmr/inprocess.py was derived from the node specs. It calls the pure cores directly, in the
graph's order, without the node classes or the in-memory transport, so it is an independent check
of every result array (tests/test_reference_loop.py). Kept as it was; only its imports changed
(the result's dataclass is imported)."""

from __future__ import annotations

import numpy as np

from control_nodes.core.build import (
    allocator_from_params,
    clamp_valve_from_params,
    demand_from_params,
    estimator_from_params,
    force_controller_from_params,
    supervisor_from_params,
    valve_from_params,
)
from hmr.graph import node_specs
from hmr.inprocess import InProcessResult  # (the result's container, shared)
from hmr.scenario import Scenario
from sim_nodes.models.build import plant_from_params, sensors_from_params
from sim_nodes.models.interface import ActuatedPlant, ClampedPlant, PhysicalActuators


def run(sc: Scenario) -> InProcessResult:
    specs = {s.name: s for s in node_specs(sc)}
    plant = plant_from_params(specs["plant"].params)
    pos_sensor, tension_sensor = sensors_from_params(specs["sensors"].params)
    estimator = estimator_from_params(specs["estimator"].params) if "estimator" in specs else None
    act = sc.actuator_ids
    demand = demand_from_params(specs["tension_demand"].params) if sc.tracking else None
    if act and demand is None:
        pid, allocator = allocator_from_params(specs["allocator"].params)
    if act:
        ctrls = [force_controller_from_params(specs[f"actuator_{a}"].params) for a in act]
        valves = [valve_from_params(specs[f"valve_{a}"].params) for a in act]
    clamps = [clamp_valve_from_params(s.params) for s in specs.values() if s.module == "control_nodes.clamp_valve_node"]
    # (the clamping system's supervisor; a Lee loop's line tension supervisor acts only on a fault, and
    # the reference loop runs none)
    clamp_sup = specs.get("supervisor")
    supervisor = (
        supervisor_from_params(clamp_sup.params)
        if clamp_sup is not None and clamp_sup.module == "control_nodes.supervisor_node"
        else None
    )
    n, dt = sc.n_steps, sc.dt_s
    dt_ns = int(round(dt * 1e9))
    sway = sc["axis"] == "sway"
    out = {k: np.zeros(n + 1) for k in ("t", "x", "v", "xe", "ve", "fd")}
    tens = np.zeros((n + 1, len(act)))
    opens = np.zeros((n + 1, len(act)))
    diams = np.zeros((n + 1, 2))
    contact = np.zeros((n + 1, 2))
    phys = {k: np.zeros((n + 1, len(act))) for k in ("sp", "r", "q", "pw", "e")}
    supply = np.zeros(n + 1)
    excitation = np.zeros(n + 1)
    wave_model = estimator is not None and estimator.model == "wave_force"
    line_dirs = np.array(
        [line.direction for line in plant.lines] + [sc.actuator_direction(a) for a in act], dtype=float
    )
    est_cols = {k: np.full(n + 1, np.nan) for k in ("a", "fw", "fwp", "nis")}
    saturated = False
    # what this plant offers (sim_nodes.models.interface), checked once
    actuated = plant if isinstance(plant, ActuatedPlant) else None
    physical = plant if isinstance(plant, PhysicalActuators) else None
    clamped = plant if isinstance(plant, ClampedPlant) else None
    for k in range(n + 1):
        x, v = plant.position_m, plant.velocity_m_s
        # t: the step's stamp, as the plant node publishes it (k * dt in integer ns)
        out["t"][k], out["x"][k], out["v"][k] = k * dt_ns / 1e9, x, v
        excitation[k] = plant.external_force_n()
        if act and actuated is not None:
            tens[k] = actuated.actuator_tensions_n
        if physical is not None:
            outs = physical.actuator_outputs()
            phys["r"][k] = [o.retraction_m for o in outs]
            phys["q"][k] = [o.supply_flow_m3_s for o in outs]
            phys["pw"][k] = [o.power_w for o in outs]
            phys["e"][k] = [o.energy_j for o in outs]
            supply[k] = physical.supply_pa()
        if clamped is not None:
            contact[k] = [clamped.side_state(i).contact_force_n for i in range(len(clamps))]
        s = pos_sensor.sample(k, 0.0 if sway else x, x if sway else 0.0)
        if act:
            # The sensors node measures every line of /sim/line_states: standard lines first, then
            # the actuators' (the noise draw depends on the position in that list).
            all_lines = [line.tension_n(x) for line in plant.lines] + list(plant.actuator_tensions_n)  # type: ignore[union-attr]
            measured_all = tension_sensor.sample(k, all_lines)
            measured = measured_all[len(plant.lines) :]
        if estimator is not None:
            line_force = float(np.dot(line_dirs, measured_all)) if wave_model else 0.0
            est = estimator.step((s.x_m, s.y_m) if s.valid else None, line_force)
            ea = est.axis
            xe, ve = ea.x_m, ea.v_m_s
            out["xe"][k], out["ve"][k] = xe, ve
            est_cols["a"][k], est_cols["fw"][k], est_cols["fwp"][k], est_cols["nis"][k] = (
                ea.a_m_s2,
                ea.wave_force_n,
                ea.wave_force_predicted_n,
                ea.nis,
            )
        openings = []
        if act:
            if demand is not None:  # the demand node answers /clock: the stamp is the plant's k * dt_ns
                fd = demand.tension_n(k * int(round(dt * 1e9)) / 1e9)
                setpoints = [fd] * len(act)
            else:
                fd = pid.force_n(xe, ve, dt, saturated, ea.a_m_s2, ea.wave_force_predicted_n)
                alloc = allocator.allocate(fd, dt)
                saturated = alloc.saturated
                setpoints = [float(t) for t in alloc.tensions_n]
            out["fd"][k] = fd
            phys["sp"][k] = setpoints
            if k == n:
                break
            for i in range(len(act)):
                valves[i].set_command(ctrls[i].command(setpoints[i], float(measured[i])))
                openings.append(valves[i].advance(dt))
            opens[k] = openings
        if k == n:
            break
        if clamped is not None and supervisor is not None:
            # the supervisor and the clamp valve nodes answer step k: the stamp is the plant's k * dt_ns
            t_s = k * int(round(dt * 1e9)) / 1e9
            sides = [clamped.side_state(i) for i in range(len(clamps))]  # (as the plant node publishes them)
            if supervisor.check(
                t_s,
                [
                    (sid, st.p1_pa, st.p2_pa, st.u_m, st.device_force_n)
                    for sid, st in zip(("pos", "neg"), sides, strict=True)
                ],
            ):
                for c in clamps:
                    c.trip()
            diams[k] = [c.diameter_m(t_s) for c in clamps]
            plant.step(dt, list(diams[k]))
        else:
            plant.step(dt, openings)
    return InProcessResult(
        out["t"],
        out["x"],
        out["v"],
        out["xe"],
        out["ve"],
        out["fd"],
        tens,
        opens,
        diams,
        contact,
        phys["sp"],
        phys["r"],
        phys["q"],
        phys["pw"],
        phys["e"],
        supply,
        est_cols["a"],
        est_cols["fw"],
        est_cols["fwp"],
        est_cols["nis"],
        excitation,
    )
