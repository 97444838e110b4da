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
        lim = self.max_opening if faults is None else min(self.max_opening, faults.limit)
        start = self.opening
        target = 0.0 if self.fail_safe else self.command
        target = max(-lim, min(lim, target))  # (no fault: the command is within max_opening already)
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
        self.opening = max(-lim, min(lim, new))
        return max(-lim, min(lim, mean))


# --- injected valve faults (issue 11 item 5; the scenario's faults:, hmr.graph) ----------------
# kind -> its parameters: stuck (the spool does not move), slow (its time constant x factor),
# saturated (its travel limited to +-limit of full opening)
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
    start_s: float
    end_s: float
    params: dict[str, float] = field(default_factory=dict)


class ValveFaults:
    """The faults of one valve (its node's `faults_json` parameter, checked again here)."""

    def __init__(self, text: str) -> None:
        self.faults = _parse(text)

    def state(self, t_s: float) -> ValveFaultState | None:
        """What the faults active at t_s do (None: none active)."""
        active = [f for f in self.faults if f.start_s <= t_s < f.end_s]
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
        if not isinstance(f, dict) or f.get("kind") not in VALVE_KINDS:
            raise ValueError(f"faults_json[{i}]: kind must be one of {', '.join(VALVE_KINDS)}")
        params = f.get("params", {})
        if not isinstance(params, dict) or set(params) != set(VALVE_KINDS[f["kind"]]):
            raise ValueError(f"faults_json[{i}] ({f['kind']}): expected the parameters {list(VALVE_KINDS[f['kind']])}")
        values = [f.get("start_s"), f.get("end_s"), *params.values()]
        if not all(isinstance(x, int | float) and math.isfinite(x) for x in values):
            raise ValueError(f"faults_json[{i}] ({f['kind']}): start_s, end_s and parameters must be finite numbers")
        if not 0.0 <= f["start_s"] < f["end_s"]:
            raise ValueError(f"faults_json[{i}] ({f['kind']}): needs 0 <= start_s < end_s")
        if f["kind"] == "valve_slow" and not params["factor"] >= 1.0:
            raise ValueError(f"faults_json[{i}] (valve_slow): factor must be >= 1")
        if f["kind"] == "valve_saturated" and not 0.0 <= params["limit"] <= 1.0:
            raise ValueError(f"faults_json[{i}] (valve_saturated): limit must be 0 .. 1")
        out.append(
            ValveFault(f["kind"], float(f["start_s"]), float(f["end_s"]), {k: float(v) for k, v in params.items()})
        )
    return out
