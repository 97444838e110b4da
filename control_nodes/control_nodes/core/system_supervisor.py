"""A supervisor for every system (issue 11 item 4) - the pure core: limit monitors and heartbeats
over what the control side can read, and the state machine they drive.

    NORMAL ──(a warning holds)──▶ DEGRADED ──(every warning clear for `recover_s`)──▶ NORMAL
       │                              │
       └──────(a fault holds)─────────┴──────▶ FAIL_SAFE (latched: only a new run leaves it)

- A **limit** watches one reading (a line's measured tension against its SWL, a chamber pressure
  against the relief setting, a stroke against its ends, the relative motion against 0.15 m, the
  supply pressure from below, a valve's |command - opening|, the estimator's refusals in a row):
  a warning level and a fault level, each raised once the condition has held `persist_s`.
- A **heartbeat** watches how old a reading is: a reading not updated for `timeout_s` of sim time
  (a sensor gone quiet, a node lost) is a fault.
- The **fail-safe action** is each system's own (FAIL_SAFE_ACTIONS): the nodes that act on it are
  the valves and the allocator; this core only decides and says why.

Not wired into the graph yet: no node runs it (the clamping system keeps its own supervisor,
core/supervisor.py). Its tests: tests/test_system_supervisor.py."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

NORMAL, DEGRADED, FAIL_SAFE = "normal", "degraded", "fail_safe"

# What each system does on FAIL_SAFE (thesis 3.1, 2.6: a control failure leaves the cargo held
# stiff, never loose).
FAIL_SAFE_ACTIONS: dict[str, str] = {
    "clamping": "every clamp control valve closes (the devices lock)",
    "line_tension": "every 3-way valve closes and holds its actuator's fluid (the tension holds); "
    "the allocator holds the pretension setpoints",
    "line_tension_ideal": "every valve closes and holds (the tension holds); the allocator holds the pretension",
    "standard": "nothing to act on (the standard lines are passive); the state is reported",
}


@dataclass(frozen=True)
class Limit:
    """Alarm on one reading: above `warn` / `fault` (or below, with below=True), each once it has
    held its persistence (warn_persist_s, fault_persist_s)."""

    name: str
    key: str
    warn: float | None = None
    fault: float | None = None
    below: bool = False
    warn_persist_s: float = 0.0
    fault_persist_s: float = 0.0
    unit: str = ""

    def __post_init__(self) -> None:
        if self.warn is None and self.fault is None:
            raise ValueError(f"limit {self.name}: needs a warn or a fault level")
        for p in (self.warn_persist_s, self.fault_persist_s):
            if p < 0.0 or not math.isfinite(p):
                raise ValueError(f"limit {self.name}: a persistence must be a finite number of seconds >= 0")
        if self.warn is not None and self.fault is not None:
            if (self.warn > self.fault) if not self.below else (self.warn < self.fault):
                raise ValueError(f"limit {self.name}: the warning must come before the fault")

    def level(self, value: float) -> int:
        """0 within, 1 past warn, 2 past fault (a reading that is not a finite number: 2)."""
        if not math.isfinite(value):
            return 2

        def past(x: float | None) -> bool:
            return x is not None and (value < x if self.below else value > x)

        return 2 if past(self.fault) else 1 if past(self.warn) else 0


@dataclass(frozen=True)
class Heartbeat:
    """A reading not updated for timeout_s of sim time is a fault."""

    name: str
    key: str
    timeout_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0.0):
            raise ValueError(f"heartbeat {self.name}: timeout_s must be > 0")


@dataclass
class Alarm:
    name: str
    level: int  # 1 warning, 2 fault
    since_s: float
    value: float
    text: str


@dataclass
class SystemSupervisor:
    limits: Sequence[Limit]
    heartbeats: Sequence[Heartbeat] = ()
    recover_s: float = 2.0  # DEGRADED -> NORMAL once every warning has been clear this long
    state: str = NORMAL
    reason: str = ""
    fail_safe_time_s: float = math.nan
    transitions: list[tuple[float, str, str, str]] = field(default_factory=list)  # (t, from, to, why)
    _pending: dict[tuple[str, int], float] = field(default_factory=dict)  # (limit, level) -> since
    _seen: dict[str, float] = field(default_factory=dict)  # reading -> when last updated
    _values: dict[str, float] = field(default_factory=dict)
    _clear_since: float | None = None
    _started_s: float | None = None

    def __post_init__(self) -> None:
        names = [x.name for x in self.limits] + [h.name for h in self.heartbeats]
        if len(set(names)) != len(names):
            raise ValueError(f"supervisor: two monitors share a name ({sorted(names)})")
        if not (math.isfinite(self.recover_s) and self.recover_s >= 0.0):
            raise ValueError("supervisor: recover_s must be a finite number >= 0")

    def update(self, t_s: float, readings: Mapping[str, float]) -> str:
        """Take this step's readings (those that came: a missing one keeps its age), return the state."""
        if self._started_s is None:
            self._started_s = t_s
        for k, v in readings.items():
            self._seen[k] = t_s
            self._values[k] = float(v)
        alarms = self.alarms(t_s)
        if self.state == FAIL_SAFE:
            return self.state
        faults = [a for a in alarms if a.level == 2]
        if faults:
            self._go(t_s, FAIL_SAFE, "; ".join(a.text for a in faults))
            self.fail_safe_time_s = t_s
            return self.state
        warnings = [a for a in alarms if a.level == 1]
        if warnings:
            self._clear_since = None
            if self.state == NORMAL:
                self._go(t_s, DEGRADED, "; ".join(a.text for a in warnings))
            else:
                self.reason = "; ".join(a.text for a in warnings)
        elif self.state == DEGRADED:
            self._clear_since = t_s if self._clear_since is None else self._clear_since
            if t_s - self._clear_since >= self.recover_s:
                self._go(t_s, NORMAL, f"every warning clear for {self.recover_s:g} s")
        return self.state

    def alarms(self, t_s: float) -> list[Alarm]:
        """Every limit past a level for its persistence, and every heartbeat overdue, now."""
        out: list[Alarm] = []
        for lim in self.limits:
            if lim.key not in self._values:
                continue
            v = self._values[lim.key]
            lv = lim.level(v)
            for level in (1, 2):
                key = (lim.name, level)
                if lv >= level:
                    since = self._pending.setdefault(key, t_s)
                    if t_s - since >= (lim.fault_persist_s if level == 2 else lim.warn_persist_s):
                        word = "fault" if level == 2 else "warning"
                        bound = lim.fault if level == 2 else lim.warn
                        rel = "below" if lim.below else "above"
                        out.append(
                            Alarm(
                                lim.name,
                                level,
                                since,
                                v,
                                f"{lim.name} {word}: {v:.6g}{lim.unit} {rel} {bound:.6g}{lim.unit}",
                            )
                            if bound is not None
                            else Alarm(lim.name, level, since, v, f"{lim.name} {word}: {v!r}")
                        )
                else:
                    self._pending.pop(key, None)
        out = [a for a in out if not (a.level == 1 and any(b.name == a.name and b.level == 2 for b in out))]
        for hb in self.heartbeats:
            last = self._seen.get(hb.key, self._started_s if self._started_s is not None else t_s)
            if t_s - last > hb.timeout_s:
                out.append(Alarm(hb.name, 2, last, t_s - last, f"{hb.name}: no {hb.key} for {t_s - last:.3g} s"))
        return out

    def _go(self, t_s: float, to: str, why: str) -> None:
        self.transitions.append((t_s, self.state, to, why))
        self.state, self.reason = to, why


def line_tension_limits(
    actuator_ids: Sequence[str],
    *,
    swl_per_line_n: float,
    lines_per_actuator: int,
    stroke_m: float,
    relief_pa: float,
    supply_min_pa: float,
    motion_limit_m: float = 0.15,
    valve_mismatch: float = 0.2,
    valve_mismatch_s: float = 1.0,
    refusals_in_a_row: int = 5,
    stale_s: float = 0.5,
) -> tuple[list[Limit], list[Heartbeat]]:
    """The line tension system's monitors (readings: tension:<id> [N, measured, all its lines],
    pressure:<id> [Pa], stroke:<id> [m], valve_error:<id> |command - opening|, motion [m, the
    estimate], supply [Pa], refusals [in a row]). Warn at 90 % of SWL, fault at the SWL; stroke ends
    within 5 % of the stroke; a valve whose opening is off its command by more than valve_mismatch
    warns at once and faults when that lasts valve_mismatch_s (stuck, slow, saturated); the motion
    limit warns (it is the requirement, not a safety limit)."""
    if swl_per_line_n <= 0 or lines_per_actuator < 1 or stroke_m <= 0 or relief_pa <= 0:
        raise ValueError("line_tension_limits: SWL, lines per actuator, stroke and relief pressure must be > 0")
    swl = swl_per_line_n * lines_per_actuator
    limits: list[Limit] = [
        Limit("relative motion", "motion", warn=motion_limit_m, unit=" m"),
        Limit("supply pressure", "supply", warn=1.1 * supply_min_pa, fault=supply_min_pa, below=True, unit=" Pa"),
        # (refused samples in a row: 3 warn, `refusals_in_a_row` fault - the gate takes the next as a jump)
        Limit("estimator refusals", "refusals", warn=2.5, fault=refusals_in_a_row - 0.5),
    ]
    beats: list[Heartbeat] = [Heartbeat("position sensor", "motion", stale_s)]
    for a in actuator_ids:
        limits += [
            Limit(f"tension {a}", f"tension:{a}", warn=0.9 * swl, fault=swl, unit=" N"),
            Limit(f"pressure {a}", f"pressure:{a}", warn=0.9 * relief_pa, fault=relief_pa, unit=" Pa"),
            Limit(f"stroke {a}", f"stroke:{a}", warn=0.9 * stroke_m, fault=0.95 * stroke_m, unit=" m"),
            Limit(
                f"valve {a}",
                f"valve_error:{a}",
                warn=valve_mismatch,
                fault=valve_mismatch,
                fault_persist_s=valve_mismatch_s,
            ),  # fmt: skip
        ]
        beats.append(Heartbeat(f"load cell {a}", f"tension:{a}", stale_s))
    return limits, beats
