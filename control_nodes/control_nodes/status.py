"""A supervisor's state as its status (diagnostic_msgs/DiagnosticArray, one status), published on
/supervisor/status every step and on /diagnostics (GraphNode.sim_diagnostics; in real time with the
node's deadline statistics): the level OK / WARN / ERROR for
NORMAL / DEGRADED / FAIL_SAFE, the message the state (and why, past NORMAL), the values `state`
and, failed safe, `fault_time_s` and the system's `action` (core/system_supervisor.py)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .core.system_supervisor import DEGRADED, FAIL_SAFE, FAIL_SAFE_ACTIONS, NORMAL, SystemSupervisor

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
