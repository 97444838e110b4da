"""Plant node: owns sim time. Integrates the HTV-cargo plant, publishes /clock and ground truth,
and in lockstep waits for every node's answer to step k before integrating to k+1."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from hmr_msgs.msg import (
    ActuatorState,
    ActuatorStateArray,
    ClampCommand,
    DamperState,
    DamperStateArray,
    LineState,
    LineStateArray,
    ValveState,
)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from hmr_runtime import topics as T
from hmr_runtime.node import STOP, GraphNode, LeanExecutor, main_for, make_executor, message_type, stamp_ns, to_stamp
from hmr_runtime.params import FLOAT, STR, STRS, ParamSpec
from hmr_runtime.topics import LATCHED_QOS

from .models.build import plant_from_params, plant_params
from .models.clamping import SIDES, ClampingPlant
from .models.ideal_actuator import IdealTensionActuator
from .models.line_actuator import LineTensionActuator
from .models.line_tension_plant import LineTensionPlant
from .models.plant import Plant1Dof

CLAMP_SIDE_IDS = ("pos", "neg")  # order of ClampingPlant.SIDES (+1, -1)

# The plant node's own parameters; the plant's (by plant_type, models.build.PLANTS) join them.
PARAMS: ParamSpec = {
    "plant_type": STR,
    "excitation_type": STR,
    "lockstep_timeout_s": FLOAT,
    "startup_timeout_s": FLOAT,
    # [[node, topic, type, fail_safe], ...] in chain order: the answers to wait for each step.
    # fail_safe: the node's loss is a designed fail-safe: once DDS reports its publisher gone, it
    # leaves the barrier and its input takes its fail-safe value (clamp valves: closed).
    "barrier_json": STR,
    # Nodes whose /hmr/ready must arrive before the first step.
    "ready_nodes": STRS,
}


def param_spec(p: dict) -> ParamSpec:
    """Every parameter the plant node takes for these values of plant_type and excitation_type."""
    return {**PARAMS, **plant_params(p)}


class PlantNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("plant", PARAMS)
        p = self.p
        self.declare_params({k: t for k, t in plant_params(p).items() if k not in p})
        self.core = plant_from_params(p)
        self.dt_ns = int(round(p["dt_s"] * 1e9))
        self.sway = p["axis"] == "sway"
        self.actuator_ids: list[str] = list(p.get("actuator_ids", []))
        self.publisher(T.CLOCK.name, Clock)
        self.publisher(T.RELATIVE_MOTION.name, Odometry)
        self.publisher(T.EXCITATION.name, WrenchStamped)
        self.publisher(T.LINE_STATES.name, LineStateArray)
        if self.actuator_ids:
            self.publisher(T.ACTUATOR_STATES.name, ActuatorStateArray)
        self.clamping = isinstance(self.core, ClampingPlant)
        if self.clamping:
            self.publisher(T.DAMPER_STATES.name, DamperStateArray)
        # side id -> (stamp ns, diameter m) of the last clamp command
        self.clamp_commands: dict[str, tuple[int, float]] = {}
        barrier = json.loads(p["barrier_json"])
        self.barrier = [(node, topic, tname) for node, topic, tname, _ in barrier]
        self.fail_safe_nodes = {node for node, _, _, fail_safe in barrier if fail_safe}
        self.answers: dict[str, int] = {}
        self.openings: dict[str, tuple[int, float]] = {}
        for _node, topic, tname in self.barrier:
            cls = message_type(tname)
            if cls is ValveState:
                self.subscription(topic, cls, self._on_valve_state)
            elif cls is ClampCommand:
                self.subscription(topic, cls, self._on_clamp_command)
            else:
                self.subscription(topic, cls, self._answer_cb(topic, cls))
        self.ready_from: set[str] = set()
        self.create_subscription(DiagnosticStatus, T.READY.name, self._on_ready_msg, LATCHED_QOS)
        self.deadline_misses = 0
        self.lost: set[str] = set()

    # --- inputs ----------------------------------------------------------------------------
    def _answer_cb(self, topic: str, cls: type):
        if cls is Clock:

            def cb(msg) -> None:
                self.answers[topic] = stamp_ns(msg.clock)
        else:

            def cb(msg) -> None:
                self.answers[topic] = stamp_ns(msg.header.stamp)

        return cb

    def _on_valve_state(self, msg: ValveState) -> None:
        ns = stamp_ns(msg.header.stamp)
        self.answers[T.valve_state(msg.valve_id).name] = ns
        self.openings[msg.valve_id] = (ns, msg.opening)

    def _on_clamp_command(self, msg: ClampCommand) -> None:
        ns = stamp_ns(msg.header.stamp)
        self.answers[T.clamp_command(msg.side_id).name] = ns
        self.clamp_commands[msg.side_id] = (ns, msg.control_valve_diameter_m)

    def _on_ready_msg(self, msg: DiagnosticStatus) -> None:
        self.ready_from.add(msg.name)

    # --- outputs ---------------------------------------------------------------------------
    def publish_state(self, t_ns: int) -> None:
        stamp = to_stamp(t_ns)
        core = self.core
        x, v = core.position_m, core.velocity_m_s
        self.publish(T.CLOCK.name, Clock(clock=stamp))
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
        actuators: list[IdealTensionActuator | LineTensionActuator] = []
        if not isinstance(core, ClampingPlant):
            tensions, actuators = core.actuator_tensions_n, list(core.actuators)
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
        if isinstance(core, ClampingPlant):
            arr = DamperStateArray()
            arr.header.stamp = stamp
            for i, (side, sid) in enumerate(zip(SIDES, CLAMP_SIDE_IDS, strict=True)):
                st = core.side_state(i)
                arr.dampers.append(
                    DamperState(
                        device_id=sid,
                        side=side,
                        devices=int(self.p["clamp_devices_per_side"]),
                        p1_pa=st.p1_pa,
                        p2_pa=st.p2_pa,
                        piston_position_m=st.u_m,
                        piston_velocity_m_s=st.u_dot_m_s,
                        contact_force_n=st.contact_force_n,
                        device_force_n=st.device_force_n,
                        contact=st.in_contact,
                        relief_opening=st.relief_opening,
                        control_valve_diameter_m=float(core.diameters[i]),
                    )
                )
            self.publish(T.DAMPER_STATES.name, arr)
        if self.actuator_ids:
            arr = ActuatorStateArray()
            arr.header.stamp = stamp
            if isinstance(core, Plant1Dof):  # the idealised stand-in
                for act, t, o in zip(core.actuators, tensions, core.openings, strict=True):
                    arr.actuators.append(
                        ActuatorState(
                            actuator_id=act.actuator_id, model="ideal", tension_n=float(t), valve_opening=float(o)
                        )
                    )
            elif isinstance(core, LineTensionPlant):
                ps = core.supply_pa()
                for aid, out, o in zip(self.actuator_ids, core.actuator_outputs(), core.openings, strict=True):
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
            self.publish(T.ACTUATOR_STATES.name, arr)

    # --- the loop ---------------------------------------------------------------------------
    def fault(self, reason: str, node: str, **extra) -> int:
        info = {"node": node, "reason": reason, **extra}
        run_dir = os.environ.get("HMR_RUN_DIR")
        if run_dir:
            Path(run_dir, "fault.json").write_text(json.dumps(info, indent=1))
        print(f"FAULT node={node}: {reason}", flush=True)
        return 3

    def run(self) -> int:
        ex = make_executor()
        ex.add_node(self)
        want_ready = set(self.p["ready_nodes"])
        t0 = time.monotonic()
        while not (self.ready and want_ready <= self.ready_from):
            if STOP.is_set():
                return 130
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() - t0 > self.p["startup_timeout_s"]:
                missing = sorted(want_ready - self.ready_from) + (["plant"] if not self.ready else [])
                short = {t: f"{a}/{b}" for t, (a, b) in self.unmatched().items()}
                return self.fault(
                    f"start-up: no ready from {', '.join(missing)} within {self.p['startup_timeout_s']:g} s"
                    + (f"; plant endpoints short of peers: {short}" if short else ""),
                    missing[0] if missing else "plant",
                )
        print(f"START nodes={len(want_ready) + 1} startup_s={time.monotonic() - t0:.2f}", flush=True)
        n = int(self.p["n_steps"])
        if self.p["mode"] == "realtime":
            return self._run_realtime(ex, n)
        return self._run_lockstep(ex, n)

    def _wait_barrier(self, ex: LeanExecutor, k: int, t_ns: int) -> int | None:
        timeout = self.p["lockstep_timeout_s"]
        t_start = time.monotonic()
        while True:
            missing = [b for b in self.barrier if self.answers.get(b[1], -1) < t_ns]
            for b in missing:
                if b[0] in self.fail_safe_nodes and self._subs[b[1]].get_publisher_count() == 0:
                    self._lose(b, k)
            missing = [b for b in self.barrier if self.answers.get(b[1], -1) < t_ns]
            if not missing:
                return None
            if STOP.is_set():
                print(f"STOPPED at step {k} (signal)", flush=True)
                return 130
            ex.spin_once(timeout_sec=0.5)
            if time.monotonic() - t_start > timeout:
                node, topic, _ = missing[0]
                return self.fault(
                    f"no answer on {topic} for step {k} (t = {t_ns / 1e9:.3f} s) within {timeout:g} s wall"
                    + (f"; also waiting for {', '.join(m[0] for m in missing[1:])}" if len(missing) > 1 else ""),
                    node,
                    step=k,
                    t_s=t_ns / 1e9,
                    topic=topic,
                    waiting_for=[m[0] for m in missing],
                )

    def _lose(self, entry: tuple, k: int) -> None:
        """A fail-safe node is gone: drop it from the barrier. A clamp valve node: its side's valves
        close here (_inputs). The supervisor: the clamp valve nodes close their valves themselves."""
        node, topic, _ = entry
        self.barrier = [b for b in self.barrier if b[0] != node]
        self.lost.add(node)
        if node.startswith("clamp_valve_"):
            self.clamp_commands[node[len("clamp_valve_") :]] = (-(1 << 62), 0.0)
            what = "its valves are closed from now on"
        elif node.startswith("valve_"):
            self.openings[node[len("valve_") :]] = (1 << 62, 0.0)
            what = "its valve is closed from now on (a closed 3-way valve holds the line tension)"
        else:
            what = "the clamp valve nodes close their valves"
        print(f"FAILSAFE node={node} lost at step {k}: publisher on {topic} gone; {what}", flush=True)

    def _inputs(self, t_ns: int) -> list[float]:
        """What the plant holds over the next step: valve openings, or clamp-valve diameters. A clamp
        command older than clamp_stale_timeout_s (a lost command stream; real-time mode) closes that
        side's valves - the device-side fail-safe that leaves the clamp stiff."""
        if self.clamping:
            stale_ns = int(self.p["clamp_stale_timeout_s"] * 1e9)
            out = []
            for sid in CLAMP_SIDE_IDS:
                ns, d = self.clamp_commands.get(sid, (-(1 << 62), 0.0))
                out.append(d if t_ns - ns <= stale_ns and f"clamp_valve_{sid}" not in self.lost else 0.0)
            return out
        return [0.0 if f"valve_{a}" in self.lost else self.openings.get(a, (0, 0.0))[1] for a in self.actuator_ids]

    def _progress(self, k: int, n: int, wall0: float, last: list[float], final: bool = False) -> None:
        now = time.monotonic()
        if final or now - last[0] >= 1.0:
            last[0] = now
            sim = k * self.p["dt_s"]
            rtf = sim / max(now - wall0, 1e-9)
            print(f"PROGRESS step={k} of={n} t_s={sim:.2f} rtf={rtf:.2f} misses={self.deadline_misses}", flush=True)

    def _run_lockstep(self, ex: LeanExecutor, n: int) -> int:
        wall0 = time.monotonic()
        last = [wall0]
        for k in range(n + 1):
            t_ns = k * self.dt_ns
            self.publish_state(t_ns)
            code = self._wait_barrier(ex, k, t_ns)
            if code is not None:
                return code
            if k == n:
                break
            self.core.step(self.p["dt_s"], self._inputs(t_ns))
            if not all(math.isfinite(v) for v in self.core.y):
                return self.fault(f"plant state not finite at step {k}", "plant")
            self._progress(k + 1, n, wall0, last)
        self._progress(n, n, wall0, last, final=True)
        print("DONE", flush=True)
        return 0

    def _run_realtime(self, ex: LeanExecutor, n: int) -> int:
        """Steps on the wall clock; commands that are late are counted as deadline misses and the
        last value is held."""
        dt = self.p["dt_s"]
        wall0 = time.monotonic()
        last = [wall0]
        for k in range(n + 1):
            t_ns = k * self.dt_ns
            self.publish_state(t_ns)
            if k == n:
                break
            deadline = wall0 + (k + 1) * dt
            while (rem := deadline - time.monotonic()) > 0:
                ex.spin_once(timeout_sec=rem)
            if STOP.is_set():
                print(f"STOPPED at step {k} (signal)", flush=True)
                return 130
            late = [a for a in self.actuator_ids if self.openings.get(a, (-1, 0.0))[0] < t_ns]
            late += [c for c in CLAMP_SIDE_IDS if self.clamping and self.clamp_commands.get(c, (-1, 0.0))[0] < t_ns]
            self.deadline_misses += len(late)
            self.core.step(dt, self._inputs(t_ns))
            self._progress(k + 1, n, wall0, last)
        # Let the last answers arrive before declaring the run done.
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        self._progress(n, n, wall0, last, final=True)
        print(f"DONE deadline_misses={self.deadline_misses}", flush=True)
        return 0


def main(args: list[str] | None = None) -> None:
    main_for(PlantNode, args)


if __name__ == "__main__":
    main(sys.argv)
