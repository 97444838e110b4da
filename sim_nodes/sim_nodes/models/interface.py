"""What the plant node and the in-process run read of a plant: small protocols, checked by
attribute (the way ros2_control separates a hardware interface from its controllers). A new plant
that offers them needs no change in sim_nodes/plant_node.py or hmr/inprocess.py."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """The cargo relative to the deck: state, lines, the wave force, one exchange step."""

    y: np.ndarray
    lines: Sequence[Any]  # standard lines: name, direction, stiffness_n_per_m, tension_n(x)

    @property
    def position_m(self) -> float: ...

    @property
    def velocity_m_s(self) -> float: ...

    def external_force_n(self) -> float: ...

    def step(self, dt_s: float, inputs: Sequence[float]) -> None:
        """Advance one exchange step holding `inputs` (valve openings, or clamp-valve diameters)."""


@runtime_checkable
class ActuatedPlant(Plant, Protocol):
    """A plant with line tension actuators: inputs are their valve openings, in actuator order."""

    actuators: Sequence[Any]  # each with .direction (+1 / -1)

    @property
    def actuator_tensions_n(self) -> np.ndarray: ...

    @property
    def openings(self) -> np.ndarray: ...


@runtime_checkable
class PhysicalActuators(ActuatedPlant, Protocol):
    """Actuators with a physical model: per actuator stroke, flows, power, energy, chamber pressure
    (line_actuator.ActuatorOutputs), and the supply pressure."""

    def actuator_outputs(self) -> list[Any]: ...

    def supply_pa(self) -> float: ...


@runtime_checkable
class ClampedPlant(Plant, Protocol):
    """A plant held by damping devices on both sides: inputs are the control-valve diameters."""

    @property
    def diameters(self) -> np.ndarray: ...

    def side_state(self, i: int) -> Any: ...
