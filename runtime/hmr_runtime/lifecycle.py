"""The managed-node state machine (issue 11 item 2), as ROS 2's (design.ros2.org "Managed nodes",
lifecycle_msgs): unconfigured -> inactive -> active, and back; shutdown from any of them to
finalized. Pure: the node (hmr_runtime.node.GraphNode, managed=True) serves it on the standard
services (~/change_state, ~/get_state, ~/get_available_states, ~/get_available_transitions) and
publishes each transition on ~/transition_event - the services `ros2 lifecycle get/set` call; the
launcher arms every managed node (configure, activate) before the start gate opens.

What a node does while not active is its own (docs/lifecycle.md): every node that commands
something - the allocator, the actuator controllers, the valve drivers, the clamp valves -
publishes its safe output instead (pretension, a zero valve command, a closed valve); the
others compute as before (they command nothing). A node announces itself ready only once active,
so a run starts armed or not at all."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

# lifecycle_msgs/msg/State's primary states and lifecycle_msgs/msg/Transition's ids (the same numbers)
UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 1, 2, 3, 4
STATE_LABELS = {UNCONFIGURED: "unconfigured", INACTIVE: "inactive", ACTIVE: "active", FINALIZED: "finalized"}
CONFIGURE, CLEANUP, ACTIVATE, DEACTIVATE = 1, 2, 3, 4
UNCONFIGURED_SHUTDOWN, INACTIVE_SHUTDOWN, ACTIVE_SHUTDOWN = 5, 6, 7
# transition id -> (label, start state, goal state)
TRANSITIONS: dict[int, tuple[str, int, int]] = {
    CONFIGURE: ("configure", UNCONFIGURED, INACTIVE),
    CLEANUP: ("cleanup", INACTIVE, UNCONFIGURED),
    ACTIVATE: ("activate", INACTIVE, ACTIVE),
    DEACTIVATE: ("deactivate", ACTIVE, INACTIVE),
    UNCONFIGURED_SHUTDOWN: ("shutdown", UNCONFIGURED, FINALIZED),
    INACTIVE_SHUTDOWN: ("shutdown", INACTIVE, FINALIZED),
    ACTIVE_SHUTDOWN: ("shutdown", ACTIVE, FINALIZED),
}


@dataclass
class Lifecycle:
    """The state and its transitions. `hook(label, start, goal)` is the node's part of a transition:
    it returns None to let it happen, or why not (the state then stays where it was, as a ROS
    callback's FAILURE does); an exception in it counts as a refusal too."""

    hook: Callable[[str, int, int], str | None] = lambda label, start, goal: None
    state: int = UNCONFIGURED
    # every transition that happened: (transition id, label, start, goal)
    history: list[tuple[int, str, int, int]] = field(default_factory=list)

    @property
    def label(self) -> str:
        return STATE_LABELS[self.state]

    @property
    def active(self) -> bool:
        return self.state == ACTIVE

    def available(self) -> list[int]:
        """The transition ids that can be taken from the current state."""
        return [tid for tid, (_, start, _) in TRANSITIONS.items() if start == self.state]

    def resolve(self, tid: int, label: str = "") -> int | None:
        """A change_state request's transition - by label when it has one (as rclcpp takes it), else
        by id - as an id available from the current state, else None."""
        if label:
            return next((t for t in self.available() if TRANSITIONS[t][0] == label), None)
        return tid if tid in self.available() else None

    def trigger(self, tid: int, label: str = "") -> tuple[bool, str]:
        """Take a transition: (done, why not). Nothing changes when it is refused."""
        t = self.resolve(tid, label)
        if t is None:
            what = label or str(tid)
            return False, f"transition {what!r} is not available from state {self.label!r}"
        name, start, goal = TRANSITIONS[t]
        try:
            why = self.hook(name, start, goal)
        except Exception as e:  # (a node's part that fails: refused, reported)
            why = f"{type(e).__name__}: {e}"
        if why is not None:
            return False, f"{name} refused: {why}"
        self.state = goal
        self.history.append((t, name, start, goal))
        return True, ""

    def arm(self) -> tuple[bool, str]:
        """configure then activate, from wherever they lead to active (what the launcher does)."""
        if self.state == UNCONFIGURED:
            ok, why = self.trigger(CONFIGURE)
            if not ok:
                return ok, why
        if self.state == INACTIVE:
            return self.trigger(ACTIVATE)
        return self.active, "" if self.active else f"cannot arm from state {self.label!r}"
