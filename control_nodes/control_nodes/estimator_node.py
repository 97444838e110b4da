"""Estimator node: Kalman-filtered relative motion from the position sensor (and, for the
wave_force model, the measured line tensions of the same step), one estimate per step."""

from __future__ import annotations

import sys
from typing import Any

from hmr_msgs.msg import LineStateArray, MotionEstimate, PositionMeasurement
from nav_msgs.msg import Odometry

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import ParamSpec

from .core.build import ESTIMATOR_PARAMS, WAVE_PARAMS, estimator_from_params, estimator_params
from .core.estimator import STATE_NAMES, Estimate


def param_spec(p: dict) -> ParamSpec:
    """Every parameter the estimator node takes for this model."""
    return estimator_params(p)


ODOM_AXIS = {"surge": 0, "sway": 1}  # Odometry covariances: 6x6 row-major over (x, y, z, rot_x, rot_y, rot_z)


def line_force_n(msg: LineStateArray) -> float:
    """Net force of every measured line on the cargo along the axis [N]."""
    return float(sum(int(line.direction) * line.tension_n for line in msg.lines))


class EstimatorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("estimator", ESTIMATOR_PARAMS, managed=True)  # (armed; it estimates, inactive too)
        self.wave = self.p["model"] == "wave_force"
        if self.wave:
            self.declare_params(WAVE_PARAMS)  # the controller's own model of its cargo and sea
        self.core = estimator_from_params(self.p)
        self.state_names = list(STATE_NAMES[self.p["model"]])
        self.publisher(T.ESTIMATE.name, Odometry)
        self.publisher(T.ESTIMATOR_STATE.name, MotionEstimate)
        self.join = self.stamp_join(["position", "force"])
        self.subscription(T.MEAS_POSITION.name, PositionMeasurement, self.on_measurement)
        if self.wave:
            self.subscription(T.MEAS_TENSIONS.name, LineStateArray, self.on_tensions)

    def on_measurement(self, msg: PositionMeasurement) -> None:
        if not self.wave:
            self.process(msg, 0.0)
            return
        self._drain(self.join.put("position", stamp_ns(msg.header.stamp), msg))

    def on_tensions(self, msg: LineStateArray) -> None:
        self._drain(self.join.put("force", stamp_ns(msg.header.stamp), line_force_n(msg)))

    def _drain(self, steps: list[tuple[int, dict[str, Any]]]) -> None:
        """Steps in stamp order, each once both its position sample and its line tensions are in."""
        dropped = self.join.dropped
        for _, v in steps:
            self.process(v["position"], v["force"])
        if self.join.dropped > dropped:
            self.get_logger().warning(f"{self.join.dropped - dropped} step(s) dropped incomplete (an input lost)")

    def process(self, msg: PositionMeasurement, force_n: float) -> None:
        # (a sample an injected link fault holds - taken already, or older than the max age - is none)
        p = T.MEAS_POSITION.name
        sample = (msg.x_m, msg.y_m) if msg.valid and not self.stale(p) and not self.repeated(p) else None
        est = self.core.step(sample, force_n)
        self.publish(T.ESTIMATE.name, self.odometry(msg, est))
        a = est.axis
        out = MotionEstimate(
            axis=self.p["axis"],
            model=self.p["model"],
            position_m=a.x_m,
            velocity_m_s=a.v_m_s,
            acceleration_m_s2=a.a_m_s2,
            wave_force_n=a.wave_force_n,
            wave_force_predicted_n=a.wave_force_predicted_n,
            prediction_horizon_s=float(self.p.get("prediction_horizon_s", 0.0)),
            bias_force_n=a.bias_force_n,
            state_names=self.state_names,
            covariance=[float(c) for c in a.covariance.ravel()],
            measurement_used=a.measurement_used,
            measurement_rejected=a.measurement_rejected,
            innovation_m=a.innovation_m,
            nis=a.nis,
            rejected_count=a.rejected_count,
        )
        out.header.stamp = msg.header.stamp
        out.header.frame_id = "htv_deck"
        self.publish(T.ESTIMATOR_STATE.name, out)

    def odometry(self, msg: PositionMeasurement, est: Estimate) -> Odometry:
        out = Odometry()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = "htv_deck"
        out.child_frame_id = "cargo_keel"
        out.pose.pose.position.x, out.pose.pose.position.y = est.x_m, est.y_m
        out.pose.pose.orientation.w = 1.0
        out.twist.twist.linear.x, out.twist.twist.linear.y = est.vx_m_s, est.vy_m_s
        pc: list[float] = [0.0] * 36
        tc: list[float] = [0.0] * 36
        for filt, name in ((est.axis, self.p["axis"]), (est.other, "sway" if self.p["axis"] == "surge" else "surge")):
            i = ODOM_AXIS[name]
            pc[7 * i] = float(filt.covariance[0, 0])
            tc[7 * i] = float(filt.covariance[1, 1])
        out.pose.covariance = pc
        out.twist.covariance = tc
        return out


def main(args: list[str] | None = None) -> None:
    main_for(EstimatorNode, args)


if __name__ == "__main__":
    main(sys.argv)
