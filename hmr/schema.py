"""The scenario schema's building blocks: the error, and the checkers every key is validated with.

A schema entry is (checker, default, help); a default of None means "derived" (hmr.scenario)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any


class ScenarioError(ValueError):
    """A scenario key has a value that is not allowed."""


Checker = Callable[[str, Any], Any]


def _num(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{key} = {v!r}: expected a number, got {type(v).__name__}")
    try:
        f = float(v)
    except OverflowError:
        raise ScenarioError(f"{key} = {str(v)[:20]}...: too large a number") from None
    if not math.isfinite(f):
        raise ScenarioError(f"{key} = {v!r}: must be a finite number")
    return f


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False) -> Checker:
    def check(key: str, v: Any) -> float:
        f = _num(key, v)
        if lo is not None and (f <= lo if lo_open else f < lo):
            raise ScenarioError(
                f"{key} = {v!r}: must be {'>' if lo_open else '>='} {lo:g}"
                + (f" and <= {hi:g}" if hi is not None else "")
            )
        if hi is not None and f > hi:
            raise ScenarioError(f"{key} = {v!r}: must be <= {hi:g}")
        return f

    return check


def positive() -> Checker:
    return number(0.0, lo_open=True)


def non_negative() -> Checker:
    return number(0.0)


def integer(lo: int | None = None, hi: int | None = None) -> Checker:
    def check(key: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{key} = {v!r}: expected an integer, got {type(v).__name__}")
        if lo is not None and v < lo:
            raise ScenarioError(f"{key} = {v!r}: must be >= {lo}" + (f" and <= {hi}" if hi is not None else ""))
        if hi is not None and v > hi:
            raise ScenarioError(f"{key} = {v!r}: must be <= {hi}")
        return v

    return check


def choice(options: tuple[str, ...]) -> Checker:
    def check(key: str, v: Any) -> str:
        if not isinstance(v, str) or v not in options:
            raise ScenarioError(f"{key} = {v!r}: must be one of {', '.join(options)}")
        return v

    return check


def text() -> Checker:
    def check(key: str, v: Any) -> str:
        if not isinstance(v, str) or not v.replace("_", "").replace("-", "").isalnum() or len(v) > 100:
            raise ScenarioError(f"{key} = {str(v)[:40]!r}: must be a name of at most 100 letters, digits, '_' or '-'")
        return v

    return check


def components() -> Checker:
    def check(key: str, v: Any) -> list[dict[str, float]]:
        if not isinstance(v, list):
            raise ScenarioError(f"{key} = {v!r}: expected a list of {{amplitude_kn, frequency_rad_s}}")
        out = []
        for i, c in enumerate(v):
            if not isinstance(c, dict) or set(c) != {"amplitude_kn", "frequency_rad_s"}:
                raise ScenarioError(f"{key}[{i}] = {c!r}: expected exactly the keys amplitude_kn, frequency_rad_s")
            out.append(
                {
                    "amplitude_kn": positive()(f"{key}[{i}].amplitude_kn", c["amplitude_kn"]),
                    "frequency_rad_s": positive()(f"{key}[{i}].frequency_rad_s", c["frequency_rad_s"]),
                }
            )
        return out

    return check


Entry = tuple[Checker, Any, str]


AUTO = "auto"  # (qos.best_effort_topics: the HIL boundary in real time, none in lockstep; hmr.graph)


def topic_names() -> Checker:
    """AUTO, or a list of topic names of the graph's contract (hmr_runtime.topics), each named if not."""

    def check(key: str, v: Any) -> list[str] | str:
        from hmr_runtime import topics as T

        if v == AUTO:
            return v
        if not isinstance(v, list) or not all(isinstance(t, str) for t in v):
            raise ScenarioError(f"{key} = {v!r}: expected {AUTO!r} or a list of topic names")
        control = {T.CLOCK.name, T.RECORDER_PROGRESS.name, T.LOCKSTEP_PROGRESS.name, T.LOCKSTEP_FAULT.name}
        for t in v:
            try:
                c = T.contract_for(t)
            except KeyError:
                raise ScenarioError(f"{key}: {t!r} is not a topic of the graph (hmr_runtime.topics)") from None
            if c.latched or t in control:
                raise ScenarioError(f"{key}: {t!r} is a latched or control topic of the graph, not a data topic")
        return list(dict.fromkeys(v))

    return check


def _fault_param_checks() -> dict[str, Checker]:
    """Every fault parameter's checker, from the bounds the nodes check them against again."""
    from control_nodes.core.valve import MAX_SLOW_FACTOR
    from hmr_runtime.link_faults import MAX_DELAY_S
    from sim_nodes.models.faults import PARAM_BOUNDS

    out = {n: number(lo, hi) for n, (lo, hi) in PARAM_BOUNDS.items()}
    out["factor"] = number(1.0, MAX_SLOW_FACTOR)  # (valve_slow: its time constant x factor)
    out["limit"] = number(0.0, 1.0)  # (valve_saturated: the drive's command at most +-limit)
    out["delay_s"] = number(0.0, MAX_DELAY_S)  # (message_delay; > 0: checked in the scenario)
    return out


def fault_list() -> Checker:
    """The scenario's `faults:` - a list of {kind, t_s, duration_s (default: to the end), target (a
    load cell's or valve's fault: the actuator's id), and the kind's parameters} (sim_nodes.models.
    faults.SENSOR_KINDS, control_nodes.core.valve.VALVE_KINDS), every field named when wrong."""

    def check(key: str, v: Any) -> list[dict[str, Any]]:
        from control_nodes.core.valve import VALVE_KINDS
        from hmr_runtime.link_faults import LINK_KINDS
        from hmr_runtime.node_faults import NODE_KINDS
        from sim_nodes.models.faults import PLANT_KINDS, PLANT_TARGETED, SENSOR_KINDS, TENSION_KINDS

        kinds = {**SENSOR_KINDS, **VALVE_KINDS, **PLANT_KINDS, **NODE_KINDS, **LINK_KINDS}
        checks = _fault_param_checks()
        if not isinstance(v, list):
            raise ScenarioError(f"{key} = {str(v)[:60]!r}: expected a list of {{kind, t_s, duration_s, ...}}")
        out = []
        for i, f in enumerate(v):
            where = f"{key}[{i}]"
            if not isinstance(f, dict) or not isinstance(f.get("kind"), str) or f.get("kind") not in kinds:
                kind = f.get("kind") if isinstance(f, dict) else f
                raise ScenarioError(f"{where}.kind = {kind!r}: must be one of {', '.join(kinds)}")
            names = kinds[f["kind"]]
            targeted = (
                f["kind"] in VALVE_KINDS
                or f["kind"] in TENSION_KINDS
                or f["kind"] in PLANT_TARGETED
                or f["kind"] in NODE_KINDS  # (a node's name)
            )
            linked = f["kind"] in LINK_KINDS  # (names its topic)
            named = (("target",) if targeted else ()) + (("topic",) if linked else ())
            extra = set(f) - {"kind", "t_s", "duration_s", *names, *named}
            if extra:
                raise ScenarioError(f"{where} ({f['kind']}): unknown keys {sorted(extra)} (takes {list(names)})")
            missing = [n for n in ("t_s", *names, *named) if n not in f]
            if missing:
                raise ScenarioError(f"{where} ({f['kind']}): missing {missing}")
            g: dict[str, Any] = {"kind": f["kind"], "t_s": non_negative()(f"{where}.t_s", f["t_s"])}
            if targeted:
                g["target"] = text()(f"{where}.target", f["target"])  # (an actuator id of the run: scenario checks)
            if linked:
                # (a data topic of the contract here; one a node of the run takes: the scenario checks)
                g["topic"] = topic_names()(f"{where}.topic", [f["topic"]])[0]
            if "duration_s" in f:
                g["duration_s"] = positive()(f"{where}.duration_s", f["duration_s"])
            for n in names:  # (offsets and rates signed; spreads and magnitudes >= 0; a probability in 0..1)
                g[n] = checks[n](f"{where}.{n}", f[n])
            out.append(g)
        return out

    return check
