"""Valve driver and spool: first-order lag (5-22), saturation, optional rate limit, fail-safe;
and the faults a scenario may inject into it (stuck, slow, saturated)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class ValveDriver:
    """x_spool' = (u_c - x_spool) / T, integrated exactly over each step; |x_spool| <= max_opening;
    |dx_spool/dt| <= rate_limit (per second, fraction of full opening) when rate_limit > 0.
    On fail-safe the command becomes 0: a closed 3-way valve holds the actuator's fluid, and with
    it the line tension - the stiff, safe state (thesis 3.1, 2.6)."""

    time_constant_s: float
    max_opening: float = 1.0
    rate_limit_per_s: float = 0.0
    opening: float = 0.0
    command: float = 0.0
    fail_safe: bool = False
    _last_step_s: float | None = field(default=None, repr=False)

    def set_command(self, command: float) -> None:
        self.command = max(-self.max_opening, min(self.max_opening, command))

    def trip(self) -> None:
        """Go to the fail-safe state (closed) and stay there."""
        self.fail_safe = True
        self.command = 0.0

    def advance(self, dt_s: float, faults: ValveFaultState | None = None) -> float:
        """Move the spool over dt_s toward the held command; returns the mean opening over the
        interval (what a plant holding one value per step should apply: for a tension rate
        proportional to opening, the mean gives the exact change over the step). `faults`: what
        injected faults do to the spool over this step (ValveFaults.state; None: nothing)."""
        if dt_s <= 0.0 or (faults is not None and faults.stuck):
            return self.opening  # (a stuck spool does not move - not even to its fail-safe)
        start = self.opening
        target = 0.0 if self.fail_safe else self.command
        if faults is not None and faults.limit < self.max_opening:  # (saturated: the drive commands
            target = max(-faults.limit, min(faults.limit, target))  # no more; the spool goes there with its lag)
        tau = self.time_constant_s if faults is None else self.time_constant_s * faults.slow_factor
        if tau > 0.0:
            decay = math.exp(-dt_s / tau)
            new = target + (start - target) * decay
            mean = target + (start - target) * tau / dt_s * (1.0 - decay)
        else:
            new = mean = target
        if self.rate_limit_per_s > 0.0:
            dmax = self.rate_limit_per_s * dt_s
            limited = start + max(-dmax, min(dmax, new - start))
            if limited != new:
                new, mean = limited, 0.5 * (start + limited)
        self.opening = max(-self.max_opening, min(self.max_opening, new))
        return max(-self.max_opening, min(self.max_opening, mean))


# --- injected valve faults (issue 11 item 5; the scenario's faults:, hmr.graph) ----------------
# kind -> its parameters: stuck (the spool does not move), slow (its time constant x factor; the
# rate limit, if any, stays), saturated (the drive commands at most +-limit: the spool goes there
# with its own lag)
MAX_SLOW_FACTOR = 1e3  # (a time constant 1000 times its own: as good as stuck; beyond, the lag's arithmetic cancels)
VALVE_KINDS: dict[str, tuple[str, ...]] = {
    "valve_stuck": (),
    "valve_slow": ("factor",),
    "valve_saturated": ("limit",),
}


@dataclass(frozen=True)
class ValveFaultState:
    stuck: bool = False
    slow_factor: float = 1.0
    limit: float = math.inf


@dataclass(frozen=True)
class ValveFault:
    kind: str
    start_ns: int
    end_ns: int | None  # (None: to the end of the run)
    params: dict[str, float] = field(default_factory=dict)


class ValveFaults:
    """The faults of one valve (its node's `faults_json` parameter, checked again here)."""

    def __init__(self, text: str) -> None:
        self.faults = _parse(text)

    def state(self, t_ns: int) -> ValveFaultState | None:
        """What the faults active at sim time t_ns do (None: none active); windows [start, end)."""
        active = [f for f in self.faults if f.start_ns <= t_ns and (f.end_ns is None or t_ns < f.end_ns)]
        if not active:
            return None
        slow = 1.0
        for f in active:
            if f.kind == "valve_slow":
                slow *= f.params["factor"]
        limits = [f.params["limit"] for f in active if f.kind == "valve_saturated"]
        return ValveFaultState(
            stuck=any(f.kind == "valve_stuck" for f in active),
            slow_factor=slow,
            limit=min(limits) if limits else math.inf,
        )


def _parse(text: str) -> list[ValveFault]:
    import json

    try:
        raw = json.loads(text) if text else []
    except json.JSONDecodeError as e:
        raise ValueError(f"faults_json: not JSON ({e})") from None
    if not isinstance(raw, list):
        raise ValueError("faults_json: expected a list of faults")
    out = []
    for i, f in enumerate(raw):
        kind = f.get("kind") if isinstance(f, dict) else None
        if not isinstance(kind, str) or kind not in VALVE_KINDS:
            raise ValueError(f"faults_json[{i}]: kind must be one of {', '.join(VALVE_KINDS)}")
        params = f.get("params", {})
        if not isinstance(params, dict) or set(params) != set(VALVE_KINDS[kind]):
            raise ValueError(f"faults_json[{i}] ({kind}): expected the parameters {list(VALVE_KINDS[kind])}")
        start, end = f.get("start_s"), f.get("end_s")
        values = [start, *([] if end is None else [end]), *params.values()]
        if not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in values):
            raise ValueError(f"faults_json[{i}] ({kind}): start_s, end_s and parameters must be finite numbers")
        if not (0.0 <= start and (end is None or start < end)):
            raise ValueError(f"faults_json[{i}] ({kind}): needs 0 <= start_s < end_s (or end_s null)")
        if kind == "valve_slow" and not 1.0 <= params["factor"] <= MAX_SLOW_FACTOR:
            raise ValueError(f"faults_json[{i}] (valve_slow): factor must be 1 .. {MAX_SLOW_FACTOR:g}")
        if kind == "valve_saturated" and not 0.0 <= params["limit"] <= 1.0:
            raise ValueError(f"faults_json[{i}] (valve_saturated): limit must be 0 .. 1")
        values_ = {k: float(x) for k, x in params.items()}
        out.append(ValveFault(kind, int(round(start * 1e9)), None if end is None else int(round(end * 1e9)), values_))
    return out
