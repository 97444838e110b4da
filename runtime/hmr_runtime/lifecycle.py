"""The managed-node state machine (issue 11 item 2), as ROS 2's (design.ros2.org "Managed nodes",
lifecycle_msgs; rcl_lifecycle's default state machine): unconfigured -> inactive -> active, and
back; shutdown from any of them to finalized. Each requested transition passes through its
transition state (configuring, activating, deactivating, cleaningup, shuttingdown) while the node's
part runs, and leaves it by transition_success (to the goal), transition_failure (back where it
came from; shutdown: finalized) or transition_error (an exception: errorprocessing, then
unconfigured) - every one of them published, as rcl does. Pure: the node (hmr_runtime.node.GraphNode,
managed=True) serves it on the standard services (~/change_state, ~/get_state,
~/get_available_states, ~/get_available_transitions, ~/get_transition_graph) and publishes each
transition on ~/transition_event - the services `ros2 lifecycle get/set` call; the
launcher arms every managed node (configure, activate) before the start gate opens.

What a node does while not active is its own (docs/lifecycle.md): every node that commands
something - the allocator, the actuator controllers, the valve drivers, the clamp valves -
publishes its safe output instead (pretension, a zero valve command, a closed valve); the
others compute as before (they command nothing). A node announces itself ready only once active,
so a run starts armed or not at all."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

# lifecycle_msgs/msg/State's states and lifecycle_msgs/msg/Transition's ids (the same numbers)
UNKNOWN, UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 0, 1, 2, 3, 4
CONFIGURING, CLEANINGUP, SHUTTINGDOWN, ACTIVATING, DEACTIVATING, ERRORPROCESSING = 10, 11, 12, 13, 14, 15
STATE_LABELS = {
    UNKNOWN: "unknown",
    UNCONFIGURED: "unconfigured",
    INACTIVE: "inactive",
    ACTIVE: "active",
    FINALIZED: "finalized",
    CONFIGURING: "configuring",
    CLEANINGUP: "cleaningup",
    SHUTTINGDOWN: "shuttingdown",
    ACTIVATING: "activating",
    DEACTIVATING: "deactivating",
    ERRORPROCESSING: "errorprocessing",
}
PRIMARY = (UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED)
CONFIGURE, CLEANUP, ACTIVATE, DEACTIVATE = 1, 2, 3, 4
UNCONFIGURED_SHUTDOWN, INACTIVE_SHUTDOWN, ACTIVE_SHUTDOWN = 5, 6, 7
# the transitions a user requests: id -> (label, start state, transition state, goal state)
TRANSITIONS: dict[int, tuple[str, int, int, int]] = {
    CONFIGURE: ("configure", UNCONFIGURED, CONFIGURING, INACTIVE),
    CLEANUP: ("cleanup", INACTIVE, CLEANINGUP, UNCONFIGURED),
    ACTIVATE: ("activate", INACTIVE, ACTIVATING, ACTIVE),
    DEACTIVATE: ("deactivate", ACTIVE, DEACTIVATING, INACTIVE),
    UNCONFIGURED_SHUTDOWN: ("shutdown", UNCONFIGURED, SHUTTINGDOWN, FINALIZED),
    INACTIVE_SHUTDOWN: ("shutdown", INACTIVE, SHUTTINGDOWN, FINALIZED),
    ACTIVE_SHUTDOWN: ("shutdown", ACTIVE, SHUTTINGDOWN, FINALIZED),
}
SUCCESS, FAILURE, ERROR = "transition_success", "transition_failure", "transition_error"
# how each transition state is left: state -> {outcome: (transition id, goal)}; failure goes back
# where the transition came from (start: resolved when it happens), shutdown's to finalized
_BACK = -1
LEAVE: dict[int, dict[str, tuple[int, int]]] = {
    CONFIGURING: {SUCCESS: (10, INACTIVE), FAILURE: (11, UNCONFIGURED), ERROR: (12, ERRORPROCESSING)},
    CLEANINGUP: {SUCCESS: (20, UNCONFIGURED), FAILURE: (21, INACTIVE), ERROR: (22, ERRORPROCESSING)},
    ACTIVATING: {SUCCESS: (30, ACTIVE), FAILURE: (31, INACTIVE), ERROR: (32, ERRORPROCESSING)},
    DEACTIVATING: {SUCCESS: (40, INACTIVE), FAILURE: (41, ACTIVE), ERROR: (42, ERRORPROCESSING)},
    SHUTTINGDOWN: {SUCCESS: (50, FINALIZED), FAILURE: (51, FINALIZED), ERROR: (52, ERRORPROCESSING)},
    ERRORPROCESSING: {SUCCESS: (60, UNCONFIGURED), FAILURE: (61, FINALIZED), ERROR: (62, FINALIZED)},
}
# every transition of the graph (~/get_transition_graph): id -> (label, start, goal)
GRAPH: dict[int, tuple[str, int, int]] = {
    **{t: (label, start, via) for t, (label, start, via, _) in TRANSITIONS.items()},
    **{t: (outcome, st, goal) for st, ways in LEAVE.items() for outcome, (t, goal) in ways.items()},
}


@dataclass
class Lifecycle:
    """The state and its transitions. `hook(label, start, goal)` is the node's part of a requested
    transition (label, from primary state start to primary state goal): it returns None to let it
    happen, or why not (transition_failure: back to start, as a ROS callback's FAILURE); an
    exception in it is transition_error (errorprocessing, then unconfigured, as rcl's default
    on_error)."""

    hook: Callable[[str, int, int], str | None] = lambda label, start, goal: None
    state: int = UNCONFIGURED
    # every transition taken, the transition states' too: (transition id, label, start, goal)
    history: list[tuple[int, str, int, int]] = field(default_factory=list)

    @property
    def label(self) -> str:
        return STATE_LABELS[self.state]

    @property
    def active(self) -> bool:
        return self.state == ACTIVE

    def available(self) -> list[int]:
        """The transition ids that can be requested from the current state."""
        return [tid for tid, (_, start, _, _) in TRANSITIONS.items() if start == self.state]

    def resolve(self, tid: int, label: str = "") -> int | None:
        """A change_state request's transition - by label when it has one (as rclcpp takes it), else
        by id - as an id available from the current state, else None."""
        if label:
            return next((t for t in self.available() if TRANSITIONS[t][0] == label), None)
        return tid if tid in self.available() else None

    def _take(self, tid: int, label: str, goal: int) -> None:
        self.history.append((tid, label, self.state, goal))
        self.state = goal

    def _leave(self, outcome: str) -> None:
        tid, goal = LEAVE[self.state][outcome]
        self._take(tid, outcome, goal)

    def trigger(self, tid: int, label: str = "") -> tuple[bool, str]:
        """Request a transition: (done, why not). A transition not available changes nothing; one
        the node refuses or fails in is taken to its failure's or error's end (module docstring)."""
        t = self.resolve(tid, label)
        if t is None:
            what = label or str(tid)
            return False, f"transition {what!r} is not available from state {self.label!r}"
        name, start, via, goal = TRANSITIONS[t]
        self._take(t, name, via)
        try:
            why = self.hook(name, start, goal)
        except Exception as e:  # (a node's part that fails: transition_error, reported)
            self._leave(ERROR)
            self._leave(SUCCESS)  # (errorprocessing: nothing of the node's to recover - to unconfigured)
            return False, f"{name} failed: {type(e).__name__}: {e} (errorprocessing -> {self.label})"
        if why is not None:
            self._leave(FAILURE)
            return False, f"{name} refused: {why}"
        self._leave(SUCCESS)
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
