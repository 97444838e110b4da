"""Plant node: the simulator. Integrates the HTV-cargo plant (models.build.PLANTS, by plant_type),
publishes /clock and ground truth each step, and applies the valve openings / clamp-valve diameters
it receives. The clock, the barrier, the start gate and the reports are hmr_runtime.lockstep's."""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from hmr_msgs.msg import (
    ActuatorState,
    ActuatorStateArray,
    ClampCommand,
    DamperState,
    DamperStateArray,
    LineState,
    LineStateArray,
    PlantState,
    ValveState,
)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from hmr_runtime import topics as T
from hmr_runtime.lockstep import Answer, Lockstep
from hmr_runtime.node import GraphNode, main_for, message_type, stamp_ns, to_stamp
from hmr_runtime.params import BOOLS, FLOAT, STR, STRS, ParamSpec, records

from .models.build import plant_from_params, plant_params
from .models.clamping import SIDES
from .models.faults import PLANT_KIND_PLANTS, Marker, PlantFaults, markers_from_json
from .models.interface import ActuatedPlant, ClampedPlant, PhysicalActuators

CLAMP_SIDE_IDS = ("pos", "neg")  # order of ClampingPlant.SIDES (+1, -1)

# The plant node's own parameters; the plant's (by plant_type, models.build.PLANTS) join them.
PARAMS: ParamSpec = {
    "plant_type": STR,
    "excitation_type": STR,
    "lockstep_timeout_s": FLOAT,
    "startup_timeout_s": FLOAT,
    "step_budget_s": FLOAT,  # wall time its own step may take (0: no watchdog)
    # The barrier, one entry per answer to wait for each step, in chain order: the node, its answer
    # topic and type, and whether its loss is a designed fail-safe (once DDS reports its publisher
    # gone, it leaves the barrier and its input takes its fail-safe value: clamp valves closed).
    "barrier_nodes": STRS,
    "barrier_topics": STRS,
    "barrier_types": STRS,
    "barrier_fail_safe": BOOLS,
    # Nodes whose /hmr/ready must arrive before the first step.
    "ready_nodes": STRS,
    # the plant's own injected faults (models.faults.PLANT_KINDS: a line that parts, a supply lost)
    "faults_json": STR,
    # every injected fault of the run, whatever node applies it: published on /sim/faults as ground
    # truth (models.faults.Marker; empty: no faults, no topic)
    "fault_markers_json": STR,
}


BARRIER_PARAMS = ("barrier_nodes", "barrier_topics", "barrier_types", "barrier_fail_safe")


def param_spec(p: dict) -> ParamSpec:
    """Every parameter the plant node takes for these values of plant_type and excitation_type."""
    return {**PARAMS, **plant_params(p)}


def fault_markers(markers: list[Marker], t_ns: int, stamp: Any) -> DiagnosticArray:
    """The injected faults at step t_ns as ground truth: one status per fault of the scenario's list,
    ERROR while it acts (its window holds t_ns), OK before and after; the values its window and
    its parameters."""
    out = DiagnosticArray()
    out.header.stamp = stamp
    for m in markers:
        on = m.active(t_ns)
        end = "end of run" if m.end_ns is None else f"{m.end_ns / 1e9:.9f}"
        st = DiagnosticStatus(
            name=f"fault {m.index}: {m.kind}",
            hardware_id=m.where,
            level=DiagnosticStatus.ERROR if on else DiagnosticStatus.OK,
            message="injected" if on else ("not yet" if t_ns < m.start_ns else "over"),
        )
        st.values = [KeyValue(key="start_s", value=f"{m.start_ns / 1e9:.9f}"), KeyValue(key="end_s", value=end)]
        st.values += [KeyValue(key=k, value=repr(v)) for k, v in m.params.items()]  # (every digit: ground truth)
        out.status.append(st)
    return out


class PlantNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("plant", PARAMS)
        p = self.p
        self.declare_params({k: t for k, t in plant_params(p).items() if k not in p})
        self.core = plant_from_params(p)
        self.faults = PlantFaults.from_json(p["faults_json"])
        for f in self.faults.faults:  # (what this plant does not model is refused, named)
            if p["plant_type"] not in PLANT_KIND_PLANTS[f.kind]:
                raise ValueError(
                    f"faults_json ({f.kind}): modelled on plant_type {', '.join(PLANT_KIND_PLANTS[f.kind])}, "
                    f"not {p['plant_type']!r}"
                )
            bank = getattr(self.core, "bank", None)
            if f.kind == "supply_loss" and bank is not None and bank.closed_return:
                raise ValueError("faults_json (supply_loss): not with the closed nitrogen loop (it conserves its gas)")
            if f.target and f.target not in p.get("actuator_ids", []):
                raise ValueError(f"faults_json ({f.kind}): target {f.target!r} is not an actuator of this plant")
        self.markers = markers_from_json(p["fault_markers_json"])
        self._marked: tuple[int, ...] | None = None  # the active faults last published (None: none yet)
        self.dt_ns = int(round(p["dt_s"] * 1e9))
        self.last_ns = int(p["n_steps"]) * self.dt_ns  # the last step (real time: no deadline after it)
        self.sway = p["axis"] == "sway"
        self.actuator_ids: list[str] = list(p.get("actuator_ids", []))
        self.publisher(T.CLOCK.name, Clock)
        self.publisher(T.RELATIVE_MOTION.name, Odometry)
        self.publisher(T.PLANT_STATE.name, PlantState)
        self.publisher(T.EXCITATION.name, WrenchStamped)
        self.publisher(T.LINE_STATES.name, LineStateArray)
        if self.actuator_ids:
            self.publisher(T.ACTUATOR_STATES.name, ActuatorStateArray)
        if self.markers:
            self.publisher(T.FAULT_MARKERS.name, DiagnosticArray)
        # What this plant offers (models.interface; checked once: the protocols test by attribute)
        core = self.core
        self.actuated: ActuatedPlant | None = core if isinstance(core, ActuatedPlant) else None
        self.physical: PhysicalActuators | None = core if isinstance(core, PhysicalActuators) else None
        self.clamped: ClampedPlant | None = core if isinstance(core, ClampedPlant) else None
        self.clamping = self.clamped is not None
        if self.clamping:
            self.publisher(T.DAMPER_STATES.name, DamperStateArray)
        # side id -> (stamp ns, diameter m) of the last clamp command
        self.clamp_commands: dict[str, tuple[int, float]] = {}
        barrier = [Answer(*row) for row in records(self.get_name(), p, *BARRIER_PARAMS)]
        self.openings: dict[str, tuple[int, float]] = {}
        self.stepper = Lockstep(
            self,
            barrier,
            list(p["ready_nodes"]),
            step_timeout_s=p["lockstep_timeout_s"],
            startup_timeout_s=p["startup_timeout_s"],
            dt_s=p["dt_s"],
            step_budget_s=p["step_budget_s"],
        )
        self.stepper.on_lost = self._on_lost
        self.rejected = self.stepper.rejected  # (in its end-of-run stats)
        # the inputs fed by answer topics (what closes when their node is lost)
        self.valve_of = {T.valve_state(a).name: a for a in self.actuator_ids}
        self.side_of = {T.clamp_command(s).name: s for s in CLAMP_SIDE_IDS} if self.clamping else {}
        self.stepper.input_topics = set(self.valve_of) | set(self.side_of)  # (their latency: state -> valve)
        self.closed: set[str] = set()  # actuator ids / clamp sides held at their fail-safe input
        self.taken: dict[str, int] = {}  # input id -> steps for which it arrived (at any time)
        for ans in barrier:
            cls = message_type(ans.type)
            if cls is ValveState:  # a valve opens at most fully either way
                on = self._input_handler(ans.topic, self.valve_of[ans.topic], "valve_id", "opening", -1.0, 1.0)
                self.stepper.handle(ans.topic, on)
            elif cls is ClampCommand:
                side = self.side_of[ans.topic]
                on = self._input_handler(ans.topic, side, "side_id", "control_valve_diameter_m", 0.0, 1.0)  # [m]
                self.stepper.handle(ans.topic, on)

    # --- inputs ----------------------------------------------------------------------------
    # The plant enforces its safe states itself, whatever arrives: an input is taken only from the
    # topic of its own id (a message naming another id is rejected), never from a step that has not
    # happened (the stepper rejects those), and once a driver reports its fail-safe the input is
    # latched at its fail-safe value (closed) for the rest of the run. Rejections are counted
    # (self.stepper.rejected -> stats/plant.json -> the summary).
    def _input_handler(self, topic: str, own_id: str, id_field: str, value_field: str, lo: float, hi: float) -> Any:
        """The handler of one input's answer topic: a message naming own_id, its value in lo..hi."""
        store = self.clamp_commands if self.clamping else self.openings

        def on_input(msg: Any) -> None:
            mid, value = getattr(msg, id_field), getattr(msg, value_field)
            if mid != own_id:
                self.stepper.reject(topic, f"{id_field} {mid!r} on the topic of {own_id!r}")
                return
            if not lo <= value <= hi:  # (also NaN)
                self.stepper.reject(topic, f"{value_field} {value!r} outside {lo:g} .. {hi:g}")
                return
            ns = stamp_ns(msg.header.stamp)
            if ns < store.get(own_id, (-1, 0.0))[0]:
                self.stepper.reject(topic, f"stamped {ns / 1e9:.3f} s, before the input it would replace")
                return
            if msg.fail_safe:
                self.closed.add(own_id)  # latched: this input stays closed whatever arrives next
            if ns > store.get(own_id, (-1, 0.0))[0] and ns < self.last_ns:
                # (steps it answered, for real time: of those with a deadline, not the last one's)
                self.taken[own_id] = self.taken.get(own_id, 0) + 1
            store[own_id] = (ns, value)

        return on_input

    def reject_input(self, topic: str, why: str) -> None:
        """A refused input (also one that failed its authentication): counted and reported by the stepper."""
        self.stepper.reject(topic, why)

    def _on_lost(self, lost: Answer) -> str:
        """A fail-safe node is gone (it left the barrier): the input its answer topic fed takes its
        fail-safe value here (_inputs). A node that feeds no input of the plant (the supervisor):
        its subscribers apply their own fail-safe (the clamp valve nodes close their valves)."""
        if lost.topic in self.side_of:
            self.closed.add(self.side_of[lost.topic])
            return "its valves are closed from now on"
        if lost.topic in self.valve_of:
            self.closed.add(self.valve_of[lost.topic])
            return "its valve is closed from now on (a closed 3-way valve holds the line tension)"
        return "it feeds no input of the plant: its subscribers apply their own fail-safe"

    # --- outputs ---------------------------------------------------------------------------
    def publish_state(self, t_ns: int) -> None:
        stamp = to_stamp(t_ns)
        core = self.core
        x, v = core.position_m, core.velocity_m_s
        self.publish(T.CLOCK.name, Clock(clock=stamp))
        if self.markers:
            active = tuple(m.index for m in self.markers if m.active(t_ns))
            if active != self._marked:  # (the first step, and each step the active set changes)
                self._marked = active
                self.publish(T.FAULT_MARKERS.name, fault_markers(self.markers, t_ns, stamp))
        odo = Odometry()
        odo.header.stamp = stamp
        odo.header.frame_id = "htv_deck"
        odo.child_frame_id = "cargo_keel"
        odo.pose.pose.orientation.w = 1.0
        if self.sway:
            odo.pose.pose.position.y, odo.twist.twist.linear.y = x, v
        else:
            odo.pose.pose.position.x, odo.twist.twist.linear.x = x, v
        self.publish(T.RELATIVE_MOTION.name, odo)
        st = PlantState()
        st.header = odo.header
        if self.sway:
            st.y_m, st.velocity_y_m_s = x, v
        else:
            st.x_m, st.velocity_x_m_s = x, v
        self.publish(T.PLANT_STATE.name, st)
        w = WrenchStamped()
        w.header.stamp = stamp
        w.header.frame_id = "cargo_keel"
        f = core.external_force_n()
        if self.sway:
            w.wrench.force.y = f
        else:
            w.wrench.force.x = f
        self.publish(T.EXCITATION.name, w)
        lines = LineStateArray()
        lines.header.stamp = stamp
        for line in core.lines:
            t = line.tension_n(x)
            lines.lines.append(
                LineState(
                    name=line.name,
                    direction=line.direction,
                    tension_n=t,
                    stiffness_n_per_m=line.stiffness_n_per_m,
                    slack=t <= 0.0,
                )
            )
        tensions: np.ndarray = np.zeros(0)
        actuators: list[Any] = []
        if self.actuated is not None:
            tensions, actuators = self.actuated.actuator_tensions_n, list(self.actuated.actuators)
        for aid, act, t in zip(self.actuator_ids, actuators, tensions, strict=True):
            lines.lines.append(
                LineState(
                    name=aid,
                    direction=act.direction,
                    tension_n=float(t),
                    stiffness_n_per_m=float(getattr(act, "k", 0.0)),
                    slack=bool(t <= 0.0),
                )
            )
        self.publish(T.LINE_STATES.name, lines)
        if self.clamped is not None:
            clamped = self.clamped
            arr = DamperStateArray()
            arr.header.stamp = stamp
            for i, (side, sid) in enumerate(zip(SIDES, CLAMP_SIDE_IDS, strict=True)):
                st = clamped.side_state(i)
                arr.dampers.append(
                    DamperState(
                        device_id=sid,
                        side=side,
                        devices=int(self.p["devices_per_side"]),
                        p1_pa=st.p1_pa,
                        p2_pa=st.p2_pa,
                        piston_position_m=st.u_m,
                        piston_velocity_m_s=st.u_dot_m_s,
                        contact_force_n=st.contact_force_n,
                        device_force_n=st.device_force_n,
                        contact=st.in_contact,
                        relief_opening=st.relief_opening,
                        control_valve_diameter_m=float(clamped.diameters[i]),
                    )
                )
            self.publish(T.DAMPER_STATES.name, arr)
        if self.actuator_ids:
            arr = ActuatorStateArray()
            arr.header.stamp = stamp
            if self.physical is not None:
                phys = self.physical
                ps = phys.supply_pa()
                for aid, out, o in zip(self.actuator_ids, phys.actuator_outputs(), phys.openings, strict=True):
                    arr.actuators.append(
                        ActuatorState(
                            actuator_id=aid,
                            model=self.p["actuator_model"],
                            tension_n=out.tension_n,
                            valve_opening=float(o),
                            stroke_m=out.retraction_m,
                            flow_m3_s=out.supply_flow_m3_s,
                            power_w=out.power_w,
                            energy_j=out.energy_j,
                            chamber_pressure_pa=out.p2_pa,
                            supply_pressure_pa=ps,
                        )
                    )
            elif self.actuated is not None:  # the idealised stand-in: tension and opening only
                for aid, t, o in zip(self.actuator_ids, tensions, self.actuated.openings, strict=True):
                    arr.actuators.append(
                        ActuatorState(
                            actuator_id=aid, model=self.p["actuator_model"], tension_n=float(t), valve_opening=float(o)
                        )
                    )
            self.publish(T.ACTUATOR_STATES.name, arr)

    # --- stepping --------------------------------------------------------------------------
    def _inputs(self, t_ns: int) -> list[float]:
        """What the plant holds over the next step: valve openings, or clamp-valve diameters. A clamp
        command older than stale_timeout_s (a lost command stream; real-time mode) closes that
        side's valves - the device-side fail-safe that leaves the clamp stiff."""
        closed = self.closed
        if self.clamping:
            stale_ns = int(self.p["stale_timeout_s"] * 1e9)
            out = []
            for sid in CLAMP_SIDE_IDS:
                ns, d = self.clamp_commands.get(sid, (-(1 << 62), 0.0))
                out.append(d if t_ns - ns <= stale_ns and sid not in closed else 0.0)
            return out
        return [0.0 if a in closed else self.openings.get(a, (0, 0.0))[1] for a in self.actuator_ids]

    def _advance(self, k: int, t_ns: int) -> str | None:
        if self.faults.faults:  # (the plant's own faults over the step from t_ns)
            core: Any = self.core
            for a in self.faults.broken(t_ns):
                i = self.actuator_ids.index(a)
                if i not in core.broken:
                    core.break_line(i)
            if any(f.kind == "supply_loss" for f in self.faults.faults):
                core.supply_override_pa = self.faults.supply_pa(t_ns)
        self.core.step(self.p["dt_s"], self._inputs(t_ns))
        if not all(math.isfinite(v) for v in self.core.y):
            return f"plant state not finite at step {k}"
        return None

    def extra_stats(self) -> dict[str, Any]:
        if self.p["mode"] != "realtime":
            return {}
        rt: dict[str, Any] = self.stepper.realtime_stats()
        inputs = list(self.actuator_ids) + (list(CLAMP_SIDE_IDS) if self.clamping else [])
        # an input of a step that never arrived at all (not late: lost), the fail-safe-closed aside
        rt["lost_inputs"] = sum(max(0, rt["steps"] - self.taken.get(i, 0)) for i in inputs if i not in self.closed)
        return {"realtime": rt}

    def _late(self, t_ns: int) -> int:
        """Real-time mode: the inputs of step t_ns that have not arrived (the last value is held)."""
        late = [a for a in self.actuator_ids if self.openings.get(a, (-1, 0.0))[0] < t_ns]
        late += [c for c in CLAMP_SIDE_IDS if self.clamping and self.clamp_commands.get(c, (-1, 0.0))[0] < t_ns]
        return len([x for x in late if x not in self.closed])

    def run(self) -> int:
        return self.stepper.run(
            int(self.p["n_steps"]), self.p["mode"] == "realtime", self.publish_state, self._advance, self._late
        )


def main(args: list[str] | None = None) -> None:
    main_for(PlantNode, args)


if __name__ == "__main__":
    main(sys.argv)
