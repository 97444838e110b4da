"""Sensors node: turns ground truth into what instruments give (noise, rate, dropouts), and the
scenario's injected sensor faults (models/faults.py).
The measurement-side HIL boundary: on hardware, a driver publishing the same topics replaces it."""

from __future__ import annotations

import sys

from hmr_msgs.msg import LineState, LineStateArray, PlantState, PositionMeasurement

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import BOOL, FLOAT, STR, ParamSpec

from .models.faults import PositionFaults, TensionFaults, faults_from_json
from .models.sensors import SENSORS_PARAMS, sensors_from_params

# faults_json: the scenario's injected faults (hmr.graph.faults_json; models/faults.py checks them)
PARAMS: ParamSpec = {"dt_s": FLOAT, **SENSORS_PARAMS, "actuated": BOOL, "faults_json": STR}


class SensorsNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("sensors", PARAMS)
        self.position, self.tension = sensors_from_params(self.p)
        faults = faults_from_json(self.p["faults_json"])
        self.faults = PositionFaults(faults, int(self.p["seed"]))
        self.tension_faults = TensionFaults(faults, int(self.p["seed"]))
        self.dt_ns = int(round(self.p["dt_s"] * 1e9))
        self.publisher(T.MEAS_POSITION.name, PositionMeasurement)
        self.subscription(T.PLANT_STATE.name, PlantState, self.on_motion)
        if self.p["actuated"]:
            self.publisher(T.MEAS_TENSIONS.name, LineStateArray)
            self.subscription(T.LINE_STATES.name, LineStateArray, self.on_lines)

    def step_of(self, stamp) -> int:
        return int(round(stamp_ns(stamp) / self.dt_ns))

    def on_motion(self, msg: PlantState) -> None:
        k = self.step_of(msg.header.stamp)
        s = self.faults.apply(k, stamp_ns(msg.header.stamp), self.position.sample(k, msg.x_m, msg.y_m))
        out = PositionMeasurement(valid=s.valid, x_m=s.x_m, y_m=s.y_m, sigma_m=s.sigma_m)
        out.header.stamp = msg.header.stamp
        out.header.frame_id = msg.header.frame_id
        self.publish(T.MEAS_POSITION.name, out)

    def on_lines(self, msg: LineStateArray) -> None:
        k = self.step_of(msg.header.stamp)
        measured = self.tension_faults.apply(
            k,
            stamp_ns(msg.header.stamp),
            [line.name for line in msg.lines],
            self.tension.raw(k, [line.tension_n for line in msg.lines]),  # (faulted, then at the range's end)
        )
        out = LineStateArray()
        out.header = msg.header
        for line, t in zip(msg.lines, measured, strict=True):
            out.lines.append(
                LineState(
                    name=line.name,
                    direction=line.direction,
                    tension_n=float(t),
                    stiffness_n_per_m=line.stiffness_n_per_m,
                    slack=bool(t <= 0.0),
                )
            )
        self.publish(T.MEAS_TENSIONS.name, out)


def main(args: list[str] | None = None) -> None:
    main_for(SensorsNode, args)


if __name__ == "__main__":
    main(sys.argv)
