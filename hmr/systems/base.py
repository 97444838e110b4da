"""What a motion reduction system declares: the `System` interface of the registry.

A system is one module under hmr/systems/ with one `System` subclass. It declares its part of the
scenario schema, which plant the plant node builds and with which extra parameters, its nodes
(after the plant, the sensors and the estimator every run has), and its hooks into the summary,
the report and the campaign. Everything that differs between systems is here; hmr.graph,
hmr.scenario, hmr.summary, hmr.report and hmr.campaign ask the registry (hmr.systems.get)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hmr_runtime.topics import Topic

from ..schema import Entry

if TYPE_CHECKING:
    from ..scenario import Scenario


@dataclass
class NodeSpec:
    """One process of the graph: its console entry point / module, ROS parameters and topics."""

    name: str
    module: str  # python -m <module>
    params: dict[str, Any]
    publishes: list[Topic] = field(default_factory=list)
    subscribes: list[Topic] = field(default_factory=list)
    # The topic this node's answer for a step is recognised by, in the plant's barrier.
    answer: Topic | None = None
    # True for a node whose loss is a designed fail-safe (a clamp valve driver: its valves close;
    # the clamp supervisor: the clamp valves close).
    # The run goes on without it; the plant drops it from the barrier once DDS reports it gone.
    fail_safe_on_loss: bool = False
    # The console script its package installs (`<module>:main`, setup.py entry_points); the
    # launcher starts the node by it. Default: the module's last part (sim_nodes.plant_node -> plant_node).
    executable: str = ""

    def __post_init__(self) -> None:
        if not self.executable:
            self.executable = self.module.rsplit(".", 1)[-1]


class System:
    """The default of every hook: a system with no actuators and nothing of its own to report."""

    name: str = ""
    help: str = ""
    # The scenario keys this system's module owns (dotted key -> (checker, default, help)). Every
    # scenario carries every registered key, so one --set works across systems (the campaign).
    schema: Mapping[str, Entry] = {}
    # Defaults of derived keys (schema default None) that depend on the system.
    defaults: Mapping[str, Any] = {"valves.time_constant_s": 0.05}
    plant_type: str = "rigid"  # the key of sim_nodes.models.build.PLANTS
    actuated: bool = False  # line tension actuators on the cargo (their line forces are measured)
    has_damper_states: bool = False

    # --- scenario ---------------------------------------------------------------------------
    def tracking(self, v: Mapping[str, Any]) -> bool:
        """A tension-tracking run: the tension is demanded, the cargo moved along a given motion."""
        return False

    def actuator_ids(self, v: Mapping[str, Any]) -> list[str]:
        return []

    def check(self, v: Mapping[str, Any]) -> None:
        """Consistency checks of this system's keys (raise ScenarioError naming the key)."""

    # --- graph ------------------------------------------------------------------------------
    def plant_params(self, sc: Scenario) -> dict[str, Any]:
        """The plant node's parameters beyond the common ones (body, lines, excitation, timing)."""
        return {}

    def plant_subscribes(self, sc: Scenario) -> list[Topic]:
        return []

    def nodes(self, sc: Scenario) -> list[NodeSpec]:
        """The nodes after plant, sensors and estimator, in chain order."""
        return []

    # --- results ----------------------------------------------------------------------------
    def judges_estimator(self, sc: Scenario) -> bool:
        """Whether the summary reports the estimator's health (it drives a controller)."""
        return not self.tracking(sc.values)

    def compares_to_standard(self) -> bool:
        """Whether the report draws the standard system's envelope beside this one's."""
        return True

    def lines_per_actuator(self, sc: Scenario) -> int:
        return 1

    def summarize(self, bag_dir: Path, sc: Scenario, out: dict[str, Any], t: Any, x: Any) -> None:
        """Add this system's keys to the summary (out) of a bag; t, x: the relative motion."""

    def report(self, bag_dir: Path, sc: Scenario, out_dir: Path, written: list[Path], ax: Any) -> None:
        """Add this system's figures (ax: the envelope figure's axes, drawn on before it is saved)."""

    def report_after(self, bag_dir: Path, sc: Scenario, out_dir: Path, written: list[Path]) -> None:
        """Figures after the common ones (the actuators' tensions)."""

    # Wall time per exchange step of the in-process run [s], measured on the 2-core development
    # machine (JONSWAP, one run per core); only for the estimate a campaign prints before it starts.
    step_cost: float = 1.0e-3

    def step_cost_s(self, sc: Scenario) -> float:
        return self.step_cost
