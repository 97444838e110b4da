"""A supervisor's state as its status (diagnostic_msgs/DiagnosticArray, one status), published on
/supervisor/status every step and on /diagnostics (GraphNode.sim_diagnostics; in real time with the
node's deadline statistics): the level OK / WARN / ERROR for
NORMAL / DEGRADED / FAIL_SAFE, the message the state (and why, past NORMAL), the values `state`
and, failed safe, `fault_time_s` and the system's `action` (core/system_supervisor.py)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lifecycle_msgs.msg import TransitionEvent

from hmr_runtime import topics as T
from hmr_runtime.auth import StatusVerifier
from hmr_runtime.lifecycle import ACTIVE
from hmr_runtime.timing import LATENCY_OF

from .core.system_supervisor import (
    DEGRADED,
    FAIL_SAFE,
    FAIL_SAFE_ACTIONS,
    NODE_STATE_LEVEL,
    NORMAL,
    SystemSupervisor,
)


def node_levels(
    msg: DiagnosticArray, nodes: Iterable[str], check: Callable[[DiagnosticStatus], str | None] | None = None
) -> tuple[dict[str, float], list[str]]:
    """The readings of node_limits in one /diagnostics message - each watched node's state in the
    clock owner's latency status (its value "state", hmr_runtime.timing.NODE_STATES) - and why
    any such status was refused. With check (the run's StatusVerifier: the owner signs them), a
    status that fails it is refused, not read: a forged "silent" would trip every supervisor, a
    forged "ok" hide a hung node. A status of another node, or without a state this names, is no
    reading."""
    want, out, refused = set(nodes), {}, []
    for st in msg.status:
        owner, sep, node = st.name.partition(LATENCY_OF)
        if not sep or not owner or node not in want:
            continue
        why = check(st) if check is not None else None
        if why is not None:
            refused.append(f"{st.name}: {why}")
            continue
        state = next((kv.value for kv in st.values if kv.key == "state"), None)
        if state in NODE_STATE_LEVEL:
            out[f"deadline:{node}"] = NODE_STATE_LEVEL[state]
    return out, refused


class NodeWatch:
    """A supervisor node's watch of the graph's other nodes (core node_limits); each judged step
    takes the readings that came since the last - the worst of each, so a good one after a bad one
    does not hide it:

    - in real time their deadlines, from /diagnostics (node_levels; in lockstep no such status
      comes: a silent node stops the run there);
    - over DDS their lifecycle state, from each one's ~/transition_event (latched: the arming
      before the start comes too; a node that is not managed has none). In process the bus arms
      every node and no event is published: nothing to watch."""

    def __init__(self, node: Any, nodes: Iterable[str]) -> None:
        self.node = node
        self.nodes = [n for n in nodes if n]
        self._new: dict[str, float] = {}
        self._was_active: set[str] = set()
        self._active = ACTIVE
        self._check = None
        if not getattr(node, "over_dds", False) or not self.nodes:
            return
        key = node.run_key
        if key is not None:
            self._check = StatusVerifier(key, T.DIAGNOSTICS.name).check
        if node.timing is not None:  # (real time; not GraphNode.subscription: its stamp is not this node's input)
            node.create_subscription(DiagnosticArray, T.DIAGNOSTICS.name, self.on_diagnostics, T.DATA_QOS)
        for n in self.nodes:
            node.create_subscription(
                TransitionEvent, T.transition_event(n), lambda m, n=n: self.on_transition(n, m), T.LATCHED_QOS
            )

    def _take(self, key: str, value: float) -> None:
        self._new[key] = max(value, self._new.get(key, value))

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        got, refused = node_levels(msg, self.nodes, self._check)
        for k, v in got.items():
            self._take(k, v)
        for why in refused:
            self.node.reject_input(T.DIAGNOSTICS.name, why)

    def on_transition(self, node: str, msg: Any) -> None:
        """A node's transition, in the order it took them: active again -> 0; out of active, or any
        transition after it had been active -> 1; the arming before that (configure) -> no reading
        (the launcher arms every node before the first step; its events come when they come)."""
        if msg.goal_state.id == self._active:
            self._was_active.add(node)
            self._new[f"inactive:{node}"] = 0.0  # (active again: the latest, not the worst)
        elif node in self._was_active:
            self._take(f"inactive:{node}", 1.0)

    def readings(self) -> dict[str, float]:
        out, self._new = self._new, {}
        return out


LEVEL = {NORMAL: DiagnosticStatus.OK, DEGRADED: DiagnosticStatus.WARN, FAIL_SAFE: DiagnosticStatus.ERROR}


def supervisor_status(sup: SystemSupervisor, name: str, hardware_id: str, system: str, stamp: Any) -> DiagnosticArray:
    """The status of supervisor `name` (its hardware_id: the system, "line_tension" for both line
    tension systems) of `system` (a key of FAIL_SAFE_ACTIONS: its action), stamped stamp."""
    out = DiagnosticArray()
    out.header.stamp = stamp
    st = DiagnosticStatus(
        name=name,
        hardware_id=hardware_id,
        level=LEVEL[sup.state],
        message=sup.state if sup.state == NORMAL else f"{sup.state}: {sup.reason}",
    )
    st.values = [KeyValue(key="state", value=sup.state)]
    if sup.state == FAIL_SAFE:
        st.values += [
            KeyValue(key="fault_time_s", value=f"{sup.fail_safe_time_s:.6f}"),
            KeyValue(key="action", value=FAIL_SAFE_ACTIONS[system]),
        ]
    out.status = [st]
    return out


def publish_state(
    node: Any,
    to_diagnostics: Callable[[Any, list[DiagnosticStatus], bool], None],
    was: str,
    sup: SystemSupervisor,
    t_s: float,
    status: DiagnosticArray,
    on_fail_safe: str = "",
) -> None:
    """Every supervisor node's end of a judged step: a change of state logged (ERROR on FAIL_SAFE,
    with on_fail_safe - what follows -, info otherwise: a degraded run is reported on its status and
    in the summary), the status published on /supervisor/status and given to /diagnostics
    (node.sim_diagnostics' publisher: in lockstep on a change and once a sim second)."""
    if sup.state != was:
        # (one call site per severity: rclpy refuses another severity at the same site)
        text = f"{was} -> {sup.state} at t = {t_s:.3f} s: {sup.reason}"
        if sup.state == FAIL_SAFE:
            node.get_logger().error(text + on_fail_safe)
        else:
            node.get_logger().info(text)
    node.publish(T.SUPERVISOR_STATUS.name, status)
    to_diagnostics(status.header.stamp, list(status.status), sup.state != was)
