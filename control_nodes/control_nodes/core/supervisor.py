"""Clamp supervisor (issue 11 item 4, the clamping system's): the supervisors' state machine
(core/system_supervisor.py: NORMAL -> DEGRADED -> NORMAL, -> FAIL_SAFE latched) over the damper
states, deciding when the clamping system must go to its fail-safe: every clamp control valve
closed (the devices lock). The thesis's requirement (3.1, 2.6) is that a control failure leaves the
clamp stiff, never loose.

Its monitors, per side of the cargo (the damper states of that side's devices):
- damper state: a pressure, force or piston value that is not finite fails safe (the data the
  clamp control relies on can no longer be trusted), and so does a side whose states stop coming
  for side_timeout_s (a heartbeat) or a state of a side it does not know;
- damper pressure: a negative absolute pressure (min of P1, P2) fails safe;
- the relief valve (1 -> 2): P1 - P2 past its setting warns (degraded: the relief valve opens, a
  designed protection, reported);
and over the run:
- an injected fault at a given sim time (`supervisor.fault_at_s`: the operator's stop, or a failed
  controller rehearsed in a HIL-style run) fails safe;
- with max_input_age_s > 0: the age of the damper states it takes (an injected link fault,
  hmr_runtime.link_faults) past it fails safe.
Every clamp valve node trips (closes, and stays closed) on the first fail-safe status it sees.
Not watched: the relative motion (the clamping graph has no position sensor) and the pistons'
distance to their end stops."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from .system_supervisor import (
    FAIL_SAFE,
    Heartbeat,
    Limit,
    SystemSupervisor,
    input_age_limits,
    input_ages,
    node_limits,
)

CLAMP_SIDES = ("pos", "neg")


def clamping_limits(
    sides: Sequence[str],
    *,
    relief_pa: float = 0.0,
    fault_at_s: float = -1.0,
    input_topics: Sequence[str] = (),
    max_input_age_s: float = 0.0,
) -> list[Limit]:
    """The clamping system's monitors (the module's list); relief_pa 0: not watched."""
    if relief_pa < 0 or max_input_age_s < 0 or (input_topics and max_input_age_s == 0):
        raise ValueError("clamping_limits: relief_pa >= 0, and max_input_age_s > 0 to watch input_topics")
    limits: list[Limit] = [Limit("unknown side", "unknown", fault=0.5, say="damper states of a side it does not know")]
    for s in sides:
        limits += [
            Limit(f"damper {s} state", f"nonfinite:{s}", fault=0.5, say=f"damper {s} state not finite"),
            Limit(f"damper {s} negative absolute pressure", f"pmin:{s}", fault=0.0, below=True, unit=" Pa"),
        ]
        if relief_pa > 0:
            limits.append(Limit(f"damper {s} at its relief (P1 - P2)", f"dp:{s}", warn=relief_pa, unit=" Pa"))
    if fault_at_s >= 0:
        limits.append(
            Limit(
                "injected fault",
                "injected",
                fault=0.5,
                say=f"injected fault (supervisor.fault_at_s = {fault_at_s:g} s)",
            )
        )
    return limits + input_age_limits(input_topics, max_input_age_s)


@dataclass
class ClampSupervisor:
    fault_at_s: float = -1.0  # injected fault time; negative: none
    relief_pa: float = 0.0  # chamber 1's relief setting (0: not watched)
    recover_s: float = 2.0
    sides: tuple[str, ...] = CLAMP_SIDES
    input_topics: tuple[str, ...] = ()
    max_input_age_s: float = 0.0
    side_timeout_s: float = 0.5  # a side's damper states not updated this long (sim time): a fault
    watched_nodes: tuple[str, ...] = ()  # the graph's other nodes it watches (deadlines, lifecycle)
    watched_loss_tolerated: tuple[str, ...] = ()  # ... those whose loss is a designed fail-safe
    supervisor: SystemSupervisor = field(init=False)

    def __post_init__(self) -> None:
        limits = clamping_limits(
            self.sides,
            relief_pa=self.relief_pa,
            fault_at_s=self.fault_at_s,
            input_topics=self.input_topics,
            max_input_age_s=self.max_input_age_s,
        )
        limits += node_limits(self.watched_nodes, self.watched_loss_tolerated)
        beats = [Heartbeat(f"damper {s}", f"nonfinite:{s}", self.side_timeout_s, what="state") for s in self.sides]
        self.supervisor = SystemSupervisor(limits, beats, recover_s=self.recover_s)

    @property
    def state(self) -> str:
        return self.supervisor.state

    @property
    def fault(self) -> bool:
        return self.supervisor.state == FAIL_SAFE

    @property
    def reason(self) -> str:
        return self.supervisor.reason

    @property
    def fault_time_s(self) -> float:
        return self.supervisor.fail_safe_time_s

    def check(
        self,
        t_s: float,
        damper_values: Iterable[tuple[str, float, float, float, float]],
        ages_s: Mapping[str, float] | None = None,
    ) -> bool:
        """damper_values: per side (side id, P1 [Pa], P2 [Pa], piston position [m], device force [N]);
        ages_s: topic -> the age of the message last taken on it. Returns True once failed safe
        (latched)."""
        r: dict[str, float] = {"unknown": 0.0}
        bad: list[str] = []
        for side, p1, p2, u, f in damper_values:  # (several states of one side - a driver's per device: the worst)
            if side not in self.sides:
                r["unknown"] = 1.0
                bad.append(f"side {side!r}, not one of {', '.join(self.sides)}")
                continue
            finite = all(math.isfinite(v) for v in (p1, p2, u, f))
            r[f"nonfinite:{side}"] = max(r.get(f"nonfinite:{side}", 0.0), 0.0 if finite else 1.0)
            if finite:
                r[f"pmin:{side}"] = min(r.get(f"pmin:{side}", math.inf), p1, p2)
                r[f"dp:{side}"] = max(r.get(f"dp:{side}", -math.inf), p1 - p2)
            else:
                bad.append(f"side {side}: P1 {p1}, P2 {p2}, u {u}, F {f}")
        if self.fault_at_s >= 0:
            r["injected"] = 1.0 if t_s >= self.fault_at_s else 0.0
        r.update(input_ages(ages_s))
        was = self.supervisor.state
        now = self.supervisor.update(t_s, r)
        if now == FAIL_SAFE and was != FAIL_SAFE and bad:  # (the values that made it, in its reason)
            self.supervisor.reason += f" ({'; '.join(bad)})"
        return now == FAIL_SAFE
