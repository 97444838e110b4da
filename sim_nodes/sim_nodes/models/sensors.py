"""What the instruments give: relative position (noise, rate, dropouts) and line tensions (noise).

Noise is drawn from a generator seeded by (seed, step index), so a sample depends only on the
scenario seed and the step, never on message arrival order: lockstep runs repeat exactly."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

# Stream identifiers keep the position and tension noise independent for the same seed.
_POSITION_STREAM = 1
_TENSION_STREAM = 2


@dataclass(frozen=True)
class PositionSample:
    valid: bool
    x_m: float
    y_m: float
    sigma_m: float


@dataclass(frozen=True)
class PositionSensor:
    """Relative position sensor sampled every `decimation` exchange steps."""

    noise_m: float
    decimation: int
    dropout_probability: float
    seed: int

    def sample(self, step: int, x_m: float, y_m: float) -> PositionSample:
        if step % self.decimation != 0:
            return PositionSample(False, 0.0, 0.0, self.noise_m)
        rng = np.random.default_rng([self.seed, _POSITION_STREAM, step])
        if self.dropout_probability > 0.0 and rng.uniform() < self.dropout_probability:
            return PositionSample(False, 0.0, 0.0, self.noise_m)
        nx, ny = rng.normal(0.0, self.noise_m, 2) if self.noise_m > 0.0 else (0.0, 0.0)
        return PositionSample(True, x_m + float(nx), y_m + float(ny), self.noise_m)


@dataclass(frozen=True)
class TensionSensor:
    """Load cells on the lines: additive Gaussian noise, never reading below zero."""

    noise_n: float
    seed: int

    def sample(self, step: int, tensions_n: np.ndarray | Sequence[float]) -> np.ndarray:
        """The readings: the transducers' signals (raw) at the bottom of their range, 0."""
        return np.maximum(0.0, self.raw(step, tensions_n))

    def raw(self, step: int, tensions_n: np.ndarray | Sequence[float]) -> np.ndarray:
        """The transducers' signals before the range's end (below 0 on a slack line: the noise)."""
        tensions_n = np.asarray(tensions_n, dtype=float)
        if self.noise_n <= 0.0:
            return tensions_n.copy()
        rng = np.random.default_rng([self.seed, _TENSION_STREAM, step])
        return tensions_n + rng.normal(0.0, self.noise_n, tensions_n.shape)


# The sensors' parameters (the node's ROS parameters; hmr.graph gives them) and their builder, here
# rather than in models.build: the sensors node then imports no plant (scipy: a second of its start).
SENSORS_PARAMS: dict[str, Any] = {
    "seed": int,
    "position_noise_m": float,
    "position_decimation": int,
    "dropout_probability": float,
    "tension_noise_n": float,
}


def sensors_from_params(p: Mapping[str, Any]) -> tuple[PositionSensor, TensionSensor]:
    return (
        PositionSensor(
            float(p["position_noise_m"]), int(p["position_decimation"]), float(p["dropout_probability"]), int(p["seed"])
        ),
        TensionSensor(float(p["tension_noise_n"]), int(p["seed"])),
    )
