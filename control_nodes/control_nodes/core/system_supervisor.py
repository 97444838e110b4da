"""A supervisor for every system (issue 11 item 4) - the pure core: limit monitors and heartbeats
over what the control side can read, and the state machine they drive.

    NORMAL ──(a warning holds)──▶ DEGRADED ──(every warning clear for `recover_s`)──▶ NORMAL
       │                              │
       └──────(a fault holds)─────────┴──────▶ FAIL_SAFE (latched: only a new run leaves it)

- A **limit** watches one reading (a line's measured tension against its SWL, a chamber pressure
  against the relief setting, a stroke against its ends, the relative motion against 0.15 m, the
  supply pressure from below, a valve's opening against a model of it, the estimator's refusals
  in a row):
  a warning level and a fault level, each raised once the condition has held `persist_s`.
- A **heartbeat** watches how old a reading is: a reading not updated for `timeout_s` of sim time
  (a sensor gone quiet, a node lost) is a fault.
- The **fail-safe action** is each system's own (FAIL_SAFE_ACTIONS): the nodes that act on it are
  the valves and the allocator; this core only decides and says why.

The line tension systems run it (LineTensionWatch, in control_nodes.system_supervisor_node), the
clamping system (core/supervisor.py, over the damper states) and the standard system
(StandardWatch, in control_nodes.standard_supervisor_node: it reports, nothing acts on it). Its tests:
tests/test_system_supervisor.py, tests/test_clamping_plant.py."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from .valve import ValveDriver

NORMAL, DEGRADED, FAIL_SAFE = "normal", "degraded", "fail_safe"
# (a persistence of n steps holds at the n-th step after the first: sim seconds from integer
# nanoseconds differ from n x dt by round-off, which must not cost a step)
PERSIST_EPS_S = 1e-6

# What each system does on FAIL_SAFE (thesis 3.1, 2.6: a control failure leaves the cargo held
# stiff, never loose).
FAIL_SAFE_ACTIONS: dict[str, str] = {
    "clamping": "every clamp control valve closes (the devices lock)",
    "line_tension": "every 3-way valve closes and holds its actuator's fluid (the piston holds; the line "
    "then follows the cargo on its own stiffness); the allocator holds the pretension setpoints",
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
    say: str = ""  # a yes/no monitor's own words, in place of "<name> fault: <value> above <level>"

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
    what: str = ""  # what is missing, in the alarm's words (default: the key)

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

    def take(self, t_s: float, readings: Mapping[str, float]) -> None:
        """Readings to judge with the next update (those that came: a missing one keeps its age)."""
        if self._started_s is None:
            self._started_s = t_s
        for k, v in readings.items():
            self._seen[k] = t_s
            self._values[k] = float(v)

    def update(self, t_s: float, readings: Mapping[str, float]) -> str:
        """Take this step's readings (those that came: a missing one keeps its age), return the state."""
        self.take(t_s, readings)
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
                    if t_s - since >= (lim.fault_persist_s if level == 2 else lim.warn_persist_s) - PERSIST_EPS_S:
                        word = "fault" if level == 2 else "warning"
                        # (a fault level not yet held for its persistence warns, against that level)
                        bound = lim.fault if level == 2 or lim.warn is None else lim.warn
                        rel = "below" if lim.below else "above"
                        if lim.say:
                            out.append(Alarm(lim.name, level, since, v, lim.say))
                            continue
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
                out.append(
                    Alarm(hb.name, 2, last, t_s - last, f"{hb.name}: no {hb.what or hb.key} for {t_s - last:.3g} s")
                )
        return out

    def _go(self, t_s: float, to: str, why: str) -> None:
        self.transitions.append((t_s, self.state, to, why))
        self.state, self.reason = to, why


def line_tension_limits(
    actuator_ids: Sequence[str],
    *,
    swl_per_line_n: float,
    lines_per_actuator: int,
    line_fault_factor: float = 1.5,
    stroke_m: float = 0.0,
    relief_pa: float = 0.0,
    supply_min_pa: float = 0.0,
    motion_limit_m: float = 0.15,
    valve_residual: float = 0.05,
    valve_residual_s: float = 0.1,
    refusals_in_a_row: int = 5,
    position_timeout_s: float = 0.5,
    load_cell_timeout_s: float = 0.5,
    parted_below_n: float = 0.0,
    parted_persist_s: float = 0.0,
    parted_stretch_m: float = 0.0,
    input_topics: Sequence[str] = (),
    max_input_age_s: float = 0.0,
    position_frozen_repeats: int = 0,
    load_cell_frozen_repeats: int = 0,
    position_residual_m: float = 0.0,
    position_residual_samples: int = 3,
) -> tuple[list[Limit], list[Heartbeat]]:
    """The line tension system's monitors over its readings (LineTensionWatch makes them):

    - tension:<id> [N], the load cell (all the actuator's lines): warns past their SWL, fails safe
      past line_fault_factor x SWL. (Not at the SWL: closing and holding the valves stops the
      actuator pulling but does not lower an overload the cargo makes - the thesis's own runs go a
      few per cent past the SWL on the P loop's overshoot, which is reported, not a reason to lock
      the lines. A tension far past it - a jammed line, a runaway loop - is.);
    - valve:<id>, |reported opening - the supervisor's own model of that valve fed the reported
      command| (analytical redundancy: exactly 0 for a healthy valve): fault once it exceeds
      valve_residual for valve_residual_s (stuck, slow, saturated);
    - motion [m], |the estimated position|: warns past motion_limit_m (the requirement, not a
      safety limit: it never fails safe);
    - refusals, the estimator's refused samples in a row: 3 warn, refusals_in_a_row fault;
    - heartbeats: position (a position sample, used or refused) and tension:<id> (a load cell);
    - with stroke_m > 0 (cylinders): stroke_margin:<id> [m], the piston's distance to the nearer
      end, warns below 5 % of the stroke, faults below 2 %;
    - with relief_pa > 0: pressure:<id> [Pa], the chamber, warns at 95 % of the relief, faults at it;
    - with supply_min_pa > 0: supply [Pa], the lowest supply pressure, warns below 110 % of the
      minimum, faults below it;
    - with parted_below_n > 0: the actuator's lines parted, for parted_persist_s (two readings: one
      low reading is noise) - the idealised actuators, whose tension never leaves its setpoints'
      range: tension:<id> below it; with parted_stretch_m > 0, the cylinders, whose lines go slack
      in service: unloaded_stretch:<id> [m], the stretch the rod's retraction and the cargo's
      estimated position give the line (LineGeometry) while its load cell reads below
      parted_below_n (0 otherwise, and while the load cells' message is one a link held or the
      position sample is off the standard lines' position: LineTensionWatch), past
      parted_stretch_m - a line the geometry says is taut, yet carrying nothing (the tolerance
      covers the estimate's error; a line slack in service has no stretch);
    - with max_input_age_s > 0: age:<topic> [s] for each of input_topics, how old the message last
      taken on it was (0 in lockstep, but under an injected link fault: hmr_runtime.link_faults),
      fails safe past max_input_age_s (a message delayed, lost or blacked out for longer);
    - with position_frozen_repeats / load_cell_frozen_repeats > 0: the position sensor, each load
      cell, frozen (frozen_limits: the same reading that many more times in a row);
    - with position_residual_m > 0: position_residual [m], |the position sample - the position the
      standard lines' load cells give| (analytical redundancy: a second, independent measure of
      the cargo's position while every standard line is taut, lines_position): warns past it;
      position_residual_run, the samples in a row past it (LineTensionWatch counts them): fails
      safe at position_residual_samples (a drift, a bias, outliers of the position sensor, once
      larger than the tolerance - which must take the lines' stiffness's uncertainty and a
      difference of their pretensions: on a rig a few per cent of the motion)."""
    if (
        swl_per_line_n <= 0
        or lines_per_actuator < 1
        or line_fault_factor < 1
        or min(stroke_m, relief_pa, supply_min_pa, parted_below_n, parted_stretch_m) < 0
        or (parted_stretch_m > 0 and parted_below_n <= 0)
    ):
        raise ValueError(
            "line_tension_limits: the SWL and lines per actuator must be > 0, line_fault_factor >= 1, stroke, relief, "
            "supply minimum and the parted monitor's levels >= 0 (parted_stretch_m needs parted_below_n > 0)"
        )
    if position_residual_m < 0 or position_residual_samples < 1:
        raise ValueError("line_tension_limits: position_residual_m must be >= 0, position_residual_samples >= 1")
    if valve_residual <= 0 or valve_residual_s < 0:
        raise ValueError("line_tension_limits: valve_residual > 0, valve_residual_s >= 0")
    swl = swl_per_line_n * lines_per_actuator
    limits, beats = motion_limits(motion_limit_m, refusals_in_a_row, position_timeout_s, position_frozen_repeats)
    if position_residual_m > 0:
        n = position_residual_samples
        limits += [
            Limit("position against the lines", "position_residual", warn=position_residual_m, unit=" m"),
            Limit("position against the lines, in a row", "position_residual_run", fault=n - 0.5,
                  say=f"position against the lines fault: {n} samples in a row off it by more than "
                      f"{position_residual_m:g} m"),
        ]  # fmt: skip
    if supply_min_pa > 0:
        limits.append(Limit("supply pressure", "supply", warn=1.1 * supply_min_pa, fault=supply_min_pa, below=True,
                            unit=" Pa"))  # fmt: skip
    for a in actuator_ids:
        limits += [
            Limit(f"tension {a}", f"tension:{a}", warn=swl, fault=line_fault_factor * swl, unit=" N"),
            Limit(
                f"valve {a}", f"valve:{a}", warn=valve_residual, fault=valve_residual, fault_persist_s=valve_residual_s
            ),  # fmt: skip
        ]
        if stroke_m > 0:
            limits.append(Limit(f"stroke {a}", f"stroke_margin:{a}", warn=0.05 * stroke_m, fault=0.02 * stroke_m,
                                below=True, unit=" m"))  # fmt: skip
        if relief_pa > 0:
            limits.append(Limit(f"pressure {a}", f"pressure:{a}", warn=0.95 * relief_pa, fault=relief_pa, unit=" Pa"))
        if parted_stretch_m > 0:
            limits.append(Limit(f"line {a} parted (its stretch, unloaded)", f"unloaded_stretch:{a}",
                                fault=parted_stretch_m, fault_persist_s=parted_persist_s, unit=" m"))  # fmt: skip
        elif parted_below_n > 0:
            limits.append(Limit(f"line {a} parted", f"tension:{a}", fault=parted_below_n, below=True,
                                fault_persist_s=parted_persist_s, unit=" N"))  # fmt: skip
        limits += frozen_limits([(f"load cell {a}", f"tension:{a}")], load_cell_frozen_repeats)
        beats.append(Heartbeat(f"load cell {a}", f"tension:{a}", load_cell_timeout_s))
        # (its driver lost: the plant holds that valve closed, the loop runs on with the others - degraded)
        limits.append(Limit(f"valve {a} driver lost", f"lost:{a}", warn=0.5))
    limits += input_age_limits(input_topics, max_input_age_s)
    return limits, beats


def motion_limits(
    motion_limit_m: float = 0.15,
    refusals_in_a_row: int = 5,
    position_timeout_s: float = 0.5,
    position_frozen_repeats: int = 0,
) -> tuple[list[Limit], list[Heartbeat]]:
    """The monitors of the relative motion and of its measurement, every supervised system's (its
    readings: estimate_readings, and Repeats for a frozen sensor): motion [m], |the estimated
    position|, warns past motion_limit_m (the requirement, not a safety limit: it never fails
    safe); refusals, the estimator's refused position samples in a row: 3 warn, refusals_in_a_row
    fault (the gate then takes the next as a jump); the heartbeat of the position sensor (a
    sample, used or refused); with position_frozen_repeats > 0, the position sensor frozen
    (frozen_limits)."""
    if not (motion_limit_m > 0 and math.isfinite(motion_limit_m)) or refusals_in_a_row < 3:
        raise ValueError("motion_limits: motion_limit_m must be a finite number > 0, refusals_in_a_row >= 3")
    return [
        Limit("relative motion", "motion", warn=motion_limit_m, unit=" m"),
        Limit("estimator refusals", "refusals", warn=2.5, fault=refusals_in_a_row - 0.5),
        *frozen_limits([("position sensor", "position")], position_frozen_repeats),
    ], [Heartbeat("position sensor", "position", position_timeout_s)]


def frozen_limits(sensors: Sequence[tuple[str, str]], repeats: int) -> list[Limit]:
    """(name, key) of each sensor: its reading the same, exactly, `repeats` more times in a row
    (its readings: Repeats, key frozen:<key>) fails safe - a frozen sensor (a stuck transmitter, a
    fieldbus value held), whose readings stay plausible and pass every other monitor. A live
    sensor's noise never repeats a float exactly - but at the end of its range it does (a load
    cell's 0 on a slack line: not counted, Repeats.forget); a noiseless stand-in does too, so the
    system turns this off there (repeats = 0). So must a rig whose sensor quantises coarser than
    its noise: a quantised reading of a still cargo or a steady line repeats without end, and no
    count of repeats tells that from a frozen sensor (docs/supervisor.md)."""
    if repeats < 0:
        raise ValueError("frozen_limits: repeats must be >= 0 (0: not watched)")
    if not repeats:
        return []
    return [
        Limit(
            f"{name} frozen",
            f"frozen:{key}",
            fault=repeats - 0.5,
            say=f"{name} frozen: the same reading {repeats + 1} times in a row",
        )  # fmt: skip
        for name, key in sensors
    ]


@dataclass
class Repeats:
    """The readings of frozen_limits: per sensor, how many times in a row its reading has been the
    one before, exactly (NaN never equals: a reading that is not a number is the other monitors')."""

    _last: dict[str, tuple[float, ...]] = field(default_factory=dict)
    _count: dict[str, int] = field(default_factory=dict)

    def see(self, key: str, *values: float) -> dict[str, float]:
        """Take a reading of sensor `key` (its values): {frozen:<key>: its repeats in a row}."""
        last = self._last.get(key)
        # (value by value: a tuple's == takes an object as equal to itself, NaN too)
        same = last is not None and len(last) == len(values) and all(a == b for a, b in zip(last, values, strict=True))
        n = self._count.get(key, 0) + 1 if same else 0
        self._last[key], self._count[key] = tuple(values), n
        return {f"frozen:{key}": float(n)}

    def forget(self, key: str) -> dict[str, float]:
        """A reading that is no sign (a load cell at the end of its range, 0, on a slack line: it
        repeats in service): the count starts again."""
        self._last.pop(key, None)
        self._count[key] = 0
        return {f"frozen:{key}": 0.0}


def estimate_readings(estimate: tuple[float, bool, bool] | None, refusals: int) -> tuple[dict[str, float], int]:
    """The readings of motion_limits from one step's estimate (position, sample used, sample
    refused; None: no estimate this step), and the refused samples in a row so far -> (readings,
    the refusals in a row now)."""
    if estimate is None:
        return {}, refusals
    pos, used, refused = estimate
    r = {"motion": abs(float(pos))}
    if used or refused:
        r["position"] = 1.0
        refusals = refusals + 1 if refused else 0
    r["refusals"] = float(refusals)
    return r, refusals


def lines_position(lines: Sequence[tuple[int, float, float]], taut_above_n: float = 0.0) -> float | None:
    """The cargo's position the standard lines' load cells give, (direction, measured tension,
    stiffness) of each: a pretensioned line's tension is T0 - direction k x, the two opposing
    groups' pretensions the same (sim_nodes.models.lines.standard_lines), so x = -sum(direction T)
    / sum(k) - while every one is taut: each reading above taut_above_n (a slack line's cell reads
    its noise, clamped at 0: above 0 half the time - the caller gives 5 sigma of it; None, as
    without lines)."""
    if not lines or any(not (t > taut_above_n) for _, t, _ in lines):
        return None
    k = sum(float(k) for _, _, k in lines)
    return -sum(int(d) * float(t) for d, t, _ in lines) / k if k > 0 else None


# A node's state as the clock owner's latency status gives it (hmr_runtime.timing.NODE_STATES) ->
# the reading of node_limits
NODE_STATE_LEVEL = {"ok": 0.0, "late": 1.0, "lost": 1.0, "silent": 2.0}


def node_limits(nodes: Sequence[str], loss_tolerated: Sequence[str] = ()) -> list[Limit]:
    """Every supervisor's watch of the graph's other nodes:

    - their deadlines and heartbeats, as the clock owner measures them in real time (each node's
      latency status on /diagnostics, signed: hmr_runtime.timing; readings deadline:<node>,
      NODE_STATE_LEVEL): answers later than a step, steps left unanswered, or the node lost (its
      publisher gone: its own designed fail-safe applies - a valve held closed) degrade; a node
      silent - owing an answer for half a second of wall time, hung or its answers lost on the
      way - fails safe, but one of loss_tolerated (whose loss is a designed fail-safe: a driver the
      plant then holds closed; silent, on a rig's other host, before DDS reports it lost)
      degrades. In lockstep no such reading comes: there a node that does not answer stops the
      run, the stepper naming it;
    - their lifecycle state (a managed node's ~/transition_event; readings inactive:<node>, 1 when
      its last transition left it other than active after it had been active): a driver or
      controller then refuses its inputs and holds its safe output, the estimator computes on
      (docs/lifecycle.md) - degraded, while it lasts."""
    out = []
    for n in nodes:
        out += [
            Limit(f"node {n} not active", f"inactive:{n}", warn=0.5,
                  say=f"node {n} not active (lifecycle; docs/lifecycle.md: what it then does)"),
            Limit(f"node {n} deadline", f"deadline:{n}", warn=0.5,
                  say=f"node {n}: answers late, steps unanswered, lost or silent (its latency on /diagnostics)"),
        ]  # fmt: skip
        if n not in loss_tolerated:
            out.append(Limit(f"node {n} silent", f"deadline:{n}", fault=1.5,
                             say=f"node {n} silent: no answer for half a second while steps were due (hung, or "
                                 "its answers lost)"))  # fmt: skip
    return out


def input_age_limits(topics: Sequence[str], max_age_s: float) -> list[Limit]:
    """Every supervisor's watch of its inputs' age (an injected link fault, hmr_runtime.link_faults):
    the message last taken on a topic older than max_age_s fails safe. Readings: input_ages."""
    if max_age_s < 0 or (topics and max_age_s == 0):
        raise ValueError("input_age_limits: max_input_age_s must be > 0 to watch input_topics")
    return [Limit(f"input {t} age", f"age:{t}", fault=max_age_s, unit=" s") for t in topics]


def input_ages(ages_s: Mapping[str, float] | None) -> dict[str, float]:
    """The readings of input_age_limits: topic -> the age of the message last taken on it."""
    return {f"age:{t}": float(a) for t, a in (ages_s or {}).items()}


@dataclass
class ValveModel:
    """The supervisor's own model of one valve: its driver's law (the lag, rate limit and
    saturation of core/valve.py) fed the command the valve reports, tripped when it reports its
    fail-safe; its mean opening over a step is what a healthy valve reports, bit for bit."""

    driver: ValveDriver

    def expected_mean(self, command: float, dt_s: float, fail_safe: bool) -> float:
        if fail_safe and not self.driver.fail_safe:
            self.driver.trip()
        if not self.driver.fail_safe:
            self.driver.set_command(command)
        return self.driver.advance(dt_s)


@dataclass(frozen=True)
class LineGeometry:
    """One cylinder's lines as the plant builds them (sim_nodes.models.line_actuator): stretch =
    initial_stretch_m + (retraction - initial_retraction_m) - direction x (the cargo's position);
    initial_stretch_m = the initial tension / the lines' stiffness."""

    initial_stretch_m: float
    initial_retraction_m: float
    direction: int

    def stretch_m(self, retraction_m: float, x_m: float) -> float:
        return self.initial_stretch_m + (retraction_m - self.initial_retraction_m) - self.direction * x_m


@dataclass
class LineTensionWatch:
    """The line tension system's supervisor over one step's messages (the node maps them here):
    the readings its monitors take (line_tension_limits), into a SystemSupervisor."""

    supervisor: SystemSupervisor
    valves: dict[str, ValveModel]
    dt_s: float
    stroke_m: float = 0.0
    axis_index: int = 0  # the position sample's coordinate along the run's axis (x: surge, y: sway)
    position_residual_m: float = 0.0  # the cross-check's tolerance (0: off)
    # the cylinders' parted-line monitor (line_tension_limits' parted_stretch_m): each one's lines,
    # and the load cell's reading below which a line carries nothing (empty: off)
    geometry: Mapping[str, LineGeometry] = field(default_factory=dict)
    parted_below_n: float = 0.0
    _refusals: int = 0
    _residual_run: int = 0
    _repeats: Repeats = field(default_factory=Repeats)

    def residual(self, a: str, command: float, opening: float, fail_safe: bool) -> float:
        """One state report of valve a (in the order it sent them): |reported mean opening - the
        model's|, the model advanced one exchange step on the reported command."""
        return abs(float(opening) - self.valves[a].expected_mean(float(command), self.dt_s, bool(fail_safe)))

    def step(
        self,
        t_s: float,
        tensions_n: Mapping[str, float],
        estimate: tuple[float, bool, bool] | None,
        actuators: Mapping[str, tuple[float, float, float]] | None,
        residuals: Mapping[str, float] | None,
        lost: Sequence[str] = (),
        ages_s: Mapping[str, float] | None = None,
        sample: tuple[float, ...] | None = None,
        tensions_new: bool = True,
        lines_x_m: float | None = None,
    ) -> str:
        """tensions_n: actuator -> its load cell; estimate: (position, sample used, sample
        refused); sample: the step's position sample as the sensor gave it (None: none this step,
        or one the link held: no reading); tensions_new: false when the load cells' message is
        one the link held (no reading: not counted as a repeat - its age is the monitor);
        lines_x_m: the position the standard lines' load cells give (lines_position; None: none);
        actuators: id -> (chamber pressure, retraction, supply pressure) - None for the
        ideal stand-in; residuals: valve -> its latest residual (None: none yet); lost: the valves
        whose driver is gone; ages_s: topic -> the age of the message last taken on it. Returns the
        state."""
        r: dict[str, float] = {f"tension:{a}": float(t) for a, t in tensions_n.items()}
        for a, t in tensions_n.items() if tensions_new else ():  # (at its range's end, 0 - a slack line - a
            # cell repeats in service)
            r.update(self._repeats.see(f"tension:{a}", float(t)) if t > 0 else self._repeats.forget(f"tension:{a}"))
        if sample is not None:
            r.update(self._repeats.see("position", *sample))
            if self.position_residual_m > 0:
                # (a sample without the lines' position - slack, or their cells held - counts as within:
                # the run of samples off it starts again)
                e = (
                    abs(float(sample[self.axis_index]) - float(lines_x_m))
                    if lines_x_m is not None and tensions_new
                    else 0.0
                )
                self._residual_run = self._residual_run + 1 if e > self.position_residual_m else 0
                r["position_residual"], r["position_residual_run"] = e, float(self._residual_run)
        motion, self._refusals = estimate_readings(estimate, self._refusals)
        r.update(motion)
        if actuators:
            for a, (p, stroke, _) in actuators.items():
                r[f"pressure:{a}"] = float(p)
                if self.stroke_m > 0:
                    r[f"stroke_margin:{a}"] = min(float(stroke), self.stroke_m - float(stroke))
                g = self.geometry.get(a)
                if g is not None and estimate is not None and a in tensions_n:
                    # (not judged on a load cell the link held, nor while the position is off the
                    # standard lines' own: the geometry would take a sensor's fault for a parted line)
                    doubtful = not tensions_new or self._residual_run > 0
                    unloaded = float(tensions_n[a]) < self.parted_below_n and not doubtful
                    r[f"unloaded_stretch:{a}"] = (
                        max(0.0, g.stretch_m(float(stroke), float(estimate[0]))) if unloaded else 0.0
                    )
            r["supply"] = min(float(v[2]) for v in actuators.values())
        for a, e in (residuals or {}).items():
            if a not in lost:
                r[f"valve:{a}"] = float(e)
        for a in self.valves:
            r[f"lost:{a}"] = 1.0 if a in lost else 0.0
        r.update(input_ages(ages_s))
        return self.supervisor.update(t_s, r)


@dataclass
class StandardWatch:
    """The standard system's supervisor (lines and winches: passive, nothing to act on): the
    relative motion and its measurement (motion_limits) and its input's age, into a
    SystemSupervisor whose FAIL_SAFE is reported, not acted on (FAIL_SAFE_ACTIONS["standard"])."""

    supervisor: SystemSupervisor
    _refusals: int = 0
    _repeats: Repeats = field(default_factory=Repeats)

    def step(
        self,
        t_s: float,
        estimate: tuple[float, bool, bool] | None,
        ages_s: Mapping[str, float] | None = None,
        sample: tuple[float, ...] | None = None,
    ) -> str:
        """estimate: (position, sample used, sample refused); ages_s: topic -> the age of the
        message last taken on it; sample: the step's position sample as the sensor gave it (None:
        none this step, or one the link held: no reading). Returns the state."""
        r, self._refusals = estimate_readings(estimate, self._refusals)
        if sample is not None:
            r.update(self._repeats.see("position", *sample))
        r.update(input_ages(ages_s))
        return self.supervisor.update(t_s, r)


def standard_limits(
    *,
    motion_limit_m: float = 0.15,
    refusals_in_a_row: int = 5,
    position_timeout_s: float = 0.5,
    input_topics: Sequence[str] = (),
    max_input_age_s: float = 0.0,
    position_frozen_repeats: int = 0,
) -> tuple[list[Limit], list[Heartbeat]]:
    """The standard system's monitors (StandardWatch): motion_limits and input_age_limits. No
    line's tension: the standard lines have no load cells in this graph (docs/supervisor.md)."""
    limits, beats = motion_limits(motion_limit_m, refusals_in_a_row, position_timeout_s, position_frozen_repeats)
    return limits + input_age_limits(input_topics, max_input_age_s), beats
