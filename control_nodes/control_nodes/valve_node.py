"""Valve node (one per valve): the actuation-side HIL boundary. In simulation it models the valve
driver and spool (first-order lag, saturation, rate limit); on hardware it would drive the valve.
Fail-safe (closed and latched; a closed 3-way valve holds its cylinder's fluid and the tension): in
real-time mode a command stream older than stale_timeout_s; supervised (Lee's loop), the line
tension supervisor's FAIL_SAFE - its status of step k-1 is joined with the command of step k, so
a lockstep run repeats exactly - and the supervisor lost (its publisher gone or, on this host, its
process ended: then the valve answers its commands alone)."""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hmr_msgs.msg import ValveCommand, ValveState
from rclpy.clock import Clock, ClockType

from hmr_runtime import topics as T
from hmr_runtime.node import GraphNode, main_for, stamp_ns
from hmr_runtime.params import BOOL, FLOAT, STR, ParamSpec

from .core.build import VALVE_PARAMS, valve_from_params
from .core.valve import ValveFaults

# faults_json: this valve's injected faults (stuck, slow, saturated; hmr.graph.faults_json)
PARAMS: ParamSpec = {
    "dt_s": FLOAT,
    "valve_id": STR,
    "mode": STR,
    **VALVE_PARAMS,
    "stale_timeout_s": FLOAT,
    "faults_json": STR,
    "supervised": BOOL,  # acts on the line tension supervisor's /supervisor/status
}
STATUS_TOPIC = T.SUPERVISOR_STATUS.name
(SUPERVISOR,) = T.contract_for(STATUS_TOPIC).publisher  # (its node name: one per run)


class ValveNode(GraphNode):
    def __init__(self) -> None:
        # managed (hmr_runtime.lifecycle): until active, and when deactivated, the valve is driven
        # closed (it holds its cylinder) and reports the zero command it acts on
        super().__init__("valve", PARAMS, managed=True)  # the launcher remaps the name to valve_<id>
        self.vid = self.p["valve_id"]
        if not self.vid:
            raise ValueError("parameter valve_id is empty: which valve is this?")
        self.core = valve_from_params(self.p)
        self.faults = ValveFaults(self.p["faults_json"])
        self.topic = T.valve_state(self.vid).name
        self.publisher(self.topic, ValveState)
        self.subscription(T.valve_command(self.vid).name, ValveCommand, self.on_command)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.join = None
        self.supervised = bool(self.p["supervised"])
        self.status_ns = 0  # real time: the newest supervisor status's step
        if self.supervised:
            self.dt_ns = int(round(self.p["dt_s"] * 1e9))
            if self.p["mode"] != "realtime":  # (lockstep: exactly repeatable; real time: the latest status)
                self.join = self.stamp_join(["command", "status"])
                self.join.put("status", 0, False)  # (step 0: no status judged before it)
            self.supervisor_lost = False
            self.subscription(STATUS_TOPIC, DiagnosticArray, self.on_status)
            self.on_publisher_lost(STATUS_TOPIC, SUPERVISOR, self._supervisor_gone)
        self._last_rx: int | None = None
        self._last_stamp: Any = None
        if self.p["mode"] == "realtime":
            self.create_timer(self.p["dt_s"], self.watchdog, clock=self._steady)

    def on_command(self, msg: ValveCommand) -> None:
        if self.join is not None:
            self._fire(self.join.put("command", stamp_ns(msg.header.stamp), msg))
            return
        if self.supervised and not self.supervisor_lost:
            # real time: a supervisor whose statuses stop (hung, its messages lost) is a lost one
            behind_s = (stamp_ns(msg.header.stamp) - self.status_ns) / 1e9
            if behind_s > self.p["stale_timeout_s"]:
                self._trip(f"supervisor status {behind_s:.2f} s behind the commands (stale)")
        self._act(msg)

    def on_status(self, msg: DiagnosticArray) -> None:
        """The supervisor's status of step k: acted on with the command of step k + 1 (real time:
        from the next command on)."""
        faulted = any(s.level >= DiagnosticStatus.ERROR for s in msg.status)
        why = "; ".join(s.message for s in msg.status) if faulted else ""
        if self.join is None:
            self.status_ns = max(self.status_ns, stamp_ns(msg.header.stamp))
            if why:
                self._trip(f"supervisor fail-safe ({why})")
            return
        self._fire(self.join.put("status", stamp_ns(msg.header.stamp) + self.dt_ns, why))

    def _supervisor_gone(self) -> None:
        self.supervisor_lost = True
        self._trip("supervisor gone (its publisher left the graph or its process ended)")
        if self.join is not None:
            self._fire(self.join.require(["command"]))

    def _fire(self, steps: list[tuple[int, dict[str, Any]]]) -> None:
        for _, v in steps:
            if v.get("status"):
                self._trip(f"supervisor fail-safe ({v['status']})")
            self._act(v["command"])

    def _trip(self, why: str) -> None:
        if not self.core.fail_safe:
            self.get_logger().error(f"valve {self.vid}: {why}: closing and holding (fail-safe)")
        self.core.trip()

    def _act(self, msg: ValveCommand) -> None:
        self._last_rx = self._steady.now().nanoseconds  # (the watchdog: the commands acted on)
        self._last_stamp = msg.header.stamp
        command = msg.command if self.active else 0.0  # (not active: commands refused, closed)
        if not self.core.fail_safe:
            self.core.set_command(command)
        mean = self.core.advance(self.p["dt_s"], self.faults.state(stamp_ns(msg.header.stamp)))
        self._publish(msg.header.stamp, command, mean)

    def _publish(self, stamp, command: float, opening: float) -> None:
        out = ValveState(valve_id=self.vid, command=command, opening=opening, fail_safe=self.core.fail_safe)
        out.header.stamp = stamp
        self.publish(self.topic, out)

    def watchdog(self) -> None:
        """Real-time mode: no command for stale_timeout_s of wall time -> fail-safe (closed)."""
        if self._last_rx is None or self.core.fail_safe or not self.ready:
            return
        age_s = (self._steady.now().nanoseconds - self._last_rx) / 1e9
        if age_s > self.p["stale_timeout_s"]:
            self.core.trip()
            self.get_logger().error(f"valve {self.vid}: command stream stale for {age_s:.2f} s, closing (fail-safe)")
            t_ns = stamp_ns(self._last_stamp) if self._last_stamp is not None else 0
            self._publish(self._last_stamp, 0.0, self.core.advance(self.p["dt_s"], self.faults.state(t_ns)))


def main(args: list[str] | None = None) -> None:
    main_for(ValveNode, args)


if __name__ == "__main__":
    main(sys.argv)
