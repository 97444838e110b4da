"""Actuator controller node (one per actuator): the force loop from tension setpoint and measured
line tension to a valve command. It fires once both inputs of a step have arrived, whatever their
order, so lockstep runs repeat exactly."""

from __future__ import annotations

import sys

from hmr_msgs.msg import LineStateArray, TensionSetpoints, ValveCommand

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns, to_stamp
from hmr_runtime.params import STR, ParamSpec

from .core.build import FORCE_LOOP_PARAMS, force_controller_from_params

PARAMS: ParamSpec = {"actuator_id": STR, **FORCE_LOOP_PARAMS}


class ActuatorNode(GraphNode):
    def __init__(self) -> None:
        # managed (hmr_runtime.lifecycle): not active, it commands its valve closed (0), its loop not stepped
        super().__init__("actuator", PARAMS, managed=True)  # the launcher remaps the name to actuator_<id>
        self.aid = self.p["actuator_id"]
        if not self.aid:
            raise ValueError("parameter actuator_id is empty: which actuator does this controller drive?")
        self.core = force_controller_from_params(self.p)
        self.topic = T.valve_command(self.aid).name
        self.publisher(self.topic, ValveCommand)
        self.join = self.stamp_join(["setpoint", "measured"])
        self.subscription(T.SETPOINTS.name, TensionSetpoints, self.on_setpoints)
        self.subscription(T.MEAS_TENSIONS.name, LineStateArray, self.on_tensions)

    def on_lifecycle(self, label: str, goal: int) -> str | None:
        if label == "activate":  # bumpless: a fresh loop, not the state it had when it was deactivated
            self.core = force_controller_from_params(self.p)
        return None

    def on_setpoints(self, msg: TensionSetpoints) -> None:
        try:
            i = list(msg.actuator_ids).index(self.aid)
        except ValueError:
            self.get_logger().error(f"setpoints carry no entry for actuator {self.aid!r}")
            return
        self._fire(self.join.put("setpoint", stamp_ns(msg.header.stamp), msg.tension_n[i]))

    def on_tensions(self, msg: LineStateArray) -> None:
        for line in msg.lines:
            if line.name == self.aid:
                self._fire(self.join.put("measured", stamp_ns(msg.header.stamp), line.tension_n))
                return
        self.get_logger().error(f"line tensions carry no line named {self.aid!r}")

    def _fire(self, steps: list[tuple[int, dict[str, float]]]) -> None:
        for ns, v in steps:
            command = self.core.command(v["setpoint"], v["measured"]) if self.active else 0.0
            out = ValveCommand(valve_id=self.aid, command=command)
            out.header.stamp = to_stamp(ns)
            self.publish(self.topic, out)


def main(args: list[str] | None = None) -> None:
    main_for(ActuatorNode, args)


if __name__ == "__main__":
    main(sys.argv)
