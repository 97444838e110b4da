"""Estimator node: Kalman-filtered relative motion from the position sensor, one estimate per step."""
from __future__ import annotations

import sys

from hmr_msgs.msg import PositionMeasurement
from nav_msgs.msg import Odometry

from hmr.ros.node import GraphNode, main_for

from .core.build import estimator_from_params
from .core.estimator import IVX, IVY, IX, IY

DEFAULTS = {"dt_s": 0.02, "measurement_sigma_m": 0.01, "jerk_psd_m2_s5": 1e-5}
# Odometry covariances are 6x6 row-major over (x, y, z, rot_x, rot_y, rot_z).
_POSE = {(0, 0): (IX, IX), (0, 1): (IX, IY), (1, 0): (IY, IX), (1, 1): (IY, IY)}
_TWIST = {(0, 0): (IVX, IVX), (0, 1): (IVX, IVY), (1, 0): (IVY, IVX), (1, 1): (IVY, IVY)}


class EstimatorNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("estimator", DEFAULTS)
        self.core = estimator_from_params(self.p)
        self.publisher("/estimator/relative_motion", Odometry)
        self.subscription("/sensors/relative_position", PositionMeasurement, self.on_measurement)

    def on_measurement(self, msg: PositionMeasurement) -> None:
        est = self.core.step((msg.x_m, msg.y_m) if msg.valid else None)
        out = Odometry()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = "htv_deck"
        out.child_frame_id = "cargo_keel"
        out.pose.pose.position.x, out.pose.pose.position.y = est.x_m, est.y_m
        out.pose.pose.orientation.w = 1.0
        out.twist.twist.linear.x, out.twist.twist.linear.y = est.vx_m_s, est.vy_m_s
        pc = [0.0] * 36
        tc = [0.0] * 36
        for (r, c), (i, j) in _POSE.items():
            pc[6 * r + c] = float(est.covariance[i, j])
        for (r, c), (i, j) in _TWIST.items():
            tc[6 * r + c] = float(est.covariance[i, j])
        out.pose.covariance = pc
        out.twist.covariance = tc
        self.publish("/estimator/relative_motion", out)


def main(args: list[str] | None = None) -> None:
    main_for(EstimatorNode, args)


if __name__ == "__main__":
    main(sys.argv)
