"""Injected faults of the instruments (issue 11 item 5, the sensor part): what the scenario's
`faults:` list does to the relative-position sensor and to an actuator's load cell between its
start and its end.

Each fault is (kind, start, end, parameters); its window is [start, end) in integer nanoseconds of
sim time (end none: to the end of the run). Several may overlap, applied in list order (a freeze
holds what the faults before it made). A fault acts only where the sensor gives a sample (the
position sensor samples every few exchange steps; between samples there is nothing to fault). Like
the sensor noise, every random draw is seeded by (seed, a stream of its own - 3 position, 4
tension - the fault's index, the step), so a lockstep run with faults repeats exactly and a fault
changes nothing outside its window.

| kind | what the sensor then gives | parameters |
|---|---|---|
| position_dropout | no sample (valid = false), as a lost sample | - |
| position_freeze | at each sample, the last sample given before the fault (or its first, if none), claimed valid | - |
| position_bias | every sample offset | offset_m |
| position_drift | every sample offset by rate x (t - start) | rate_m_s |
| position_noise_burst | every sample with more noise | sigma_m |
| position_outliers | a sample, with the probability, off by +-magnitude | magnitude_m, probability |
| tension_bias | the target actuator's load cell offset, on its signal (the reading never below 0) | target, offset_kn |
| tension_freeze | its last reading before the fault (or its first, if none), again and again | target |
| tension_noise_burst | its readings with more noise (never below 0) | target, sigma_kn |

And the plant's own (PLANT_KINDS: the plant node applies them, PlantFaults):

| kind | what the plant then does | parameters |
|---|---|---|
| line_break | the target's lines part: no tension from the start to the end (a cylinder's rod freed) | target |
| supply_loss | the cylinders' supply at pressure_bar (a bank's: its line lost, the bank isolated) | pressure_bar |

Every fault of the list, whatever node applies it, is also the plant's ground truth for the bag
(Marker, on /sim/faults).

This module is pure (the sensors node applies it; hmr.faults checks a scenario's list)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .sensors import PositionSample

_FAULT_STREAM = 3  # (the position noise is stream 1, the tension noise 2: hmr sensors)
_TENSION_FAULT_STREAM = 4

# kind -> its parameters (each a number; the checker gives the bounds)
POSITION_KINDS: dict[str, tuple[str, ...]] = {
    "position_dropout": (),
    "position_freeze": (),
    "position_bias": ("offset_m",),
    "position_drift": ("rate_m_s",),
    "position_noise_burst": ("sigma_m",),
    "position_outliers": ("magnitude_m", "probability"),
}
# an actuator's load cell (target: the actuator's id, the line's name in the line tensions)
TENSION_KINDS: dict[str, tuple[str, ...]] = {
    "tension_bias": ("offset_kn",),
    "tension_freeze": (),
    "tension_noise_burst": ("sigma_kn",),
}
SENSOR_KINDS = {**POSITION_KINDS, **TENSION_KINDS}
# the plant's own faults, and the plant types that model each (models.build.PLANTS)
PLANT_KINDS: dict[str, tuple[str, ...]] = {"line_break": (), "supply_loss": ("pressure_bar",)}
PLANT_TARGETED = frozenset({"line_break"})  # (names the actuator: target)
PLANT_KIND_PLANTS: dict[str, tuple[str, ...]] = {
    "line_break": ("ideal_actuators", "line_tension"),
    "supply_loss": ("line_tension",),
}


@dataclass(frozen=True)
class Fault:
    kind: str
    start_ns: int
    end_ns: int | None  # (None: to the end of the run)
    params: dict[str, float] = field(default_factory=dict)
    target: str = ""  # (a tension fault's load cell: the actuator's id)

    def active(self, t_ns: int) -> bool:
        return self.start_ns <= t_ns and (self.end_ns is None or t_ns < self.end_ns)

    @property
    def start_s(self) -> float:
        return self.start_ns / 1e9


# the parameters' bounds, here and in hmr.schema (one table): (lowest, highest), None: unbounded
PARAM_BOUNDS: dict[str, tuple[float | None, float | None]] = {
    "offset_m": (None, None),
    "rate_m_s": (None, None),
    "sigma_m": (0.0, None),
    "magnitude_m": (0.0, None),
    "probability": (0.0, 1.0),
    "offset_kn": (None, None),
    "sigma_kn": (0.0, None),
    "pressure_bar": (0.0, 1000.0),
}


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def json_list(text: str, param: str) -> list[Any]:
    """A node's JSON list parameter (empty: none), or ValueError naming it."""
    try:
        raw = json.loads(text) if text else []
    except json.JSONDecodeError as e:
        raise ValueError(f"{param}: not JSON ({e})") from None
    if not isinstance(raw, list):
        raise ValueError(f"{param}: expected a list of faults")
    return raw


def faults_from_json(
    text: str, kinds: dict[str, tuple[str, ...]] = SENSOR_KINDS, targeted: Any = TENSION_KINDS
) -> list[Fault]:
    """A node's `faults_json` parameter -> faults of these kinds (the sensors node's by default; the
    plant's: PLANT_KINDS, PLANT_TARGETED), every field checked again with the scenario's bounds (a
    parameter file is input from outside; hmr.faults wrote it, but nothing here trusts that)."""
    raw = json_list(text, "faults_json")
    out = []
    for i, f in enumerate(raw):
        kind = f.get("kind") if isinstance(f, dict) else None
        if not isinstance(kind, str) or kind not in kinds:
            raise ValueError(f"faults_json[{i}]: kind must be one of {', '.join(kinds)}")
        names = kinds[kind]
        target = f.get("target", "")
        if (kind in targeted) != (isinstance(target, str) and bool(target)):
            raise ValueError(f"faults_json[{i}] ({kind}): {', '.join(sorted(targeted))} take a target, the others none")
        params = f.get("params", {})
        if not isinstance(params, dict) or set(params) != set(names):
            raise ValueError(f"faults_json[{i}] ({kind}): expected the parameters {list(names)}")
        start, end = f.get("start_s"), f.get("end_s")
        if not (_number(start) and start >= 0.0 and (end is None or (_number(end) and end > start))):
            raise ValueError(f"faults_json[{i}] ({kind}): needs 0 <= start_s < end_s (or end_s null)")
        for n, v in params.items():
            lo, hi = PARAM_BOUNDS[n]
            if not _number(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
                raise ValueError(f"faults_json[{i}] ({kind}): {n} = {v!r} out of its bounds {lo} .. {hi}")
        out.append(
            Fault(
                kind,
                int(round(start * 1e9)),
                None if end is None else int(round(end * 1e9)),
                {k: float(v) for k, v in params.items()},
                target,
            )
        )
    return out


class PositionFaults:
    """Applies the active position faults to each sample, in step order."""

    def __init__(self, faults: list[Fault], seed: int) -> None:
        self.faults = [f for f in faults if f.kind in POSITION_KINDS]
        self.seed = seed
        self._last_out: PositionSample | None = None  # the last sample given (after every fault)
        self._held: dict[int, PositionSample] = {}  # freeze fault index -> the sample it holds

    def apply(self, step: int, t_ns: int, s: PositionSample) -> PositionSample:
        out = s
        for i, f in enumerate(self.faults):
            if not f.active(t_ns):
                self._held.pop(i, None)
                continue
            out = self._one(i, f, step, t_ns, out)
        if out.valid:
            self._last_out = out
        return out

    def _one(self, i: int, f: Fault, step: int, t_ns: int, s: PositionSample) -> PositionSample:
        k = f.kind
        if not s.valid:  # (no sample this step - between samples, or dropped: nothing to fault)
            return s
        if k == "position_dropout":
            return replace(s, valid=False, x_m=0.0, y_m=0.0)
        if k == "position_freeze":  # (held: the last sample given before it, else its first)
            return self._held.setdefault(i, self._last_out if self._last_out is not None else s)
        if k == "position_bias":
            d = f.params["offset_m"]
            return replace(s, x_m=s.x_m + d, y_m=s.y_m + d)
        if k == "position_drift":
            d = f.params["rate_m_s"] * (t_ns - f.start_ns) / 1e9
            return replace(s, x_m=s.x_m + d, y_m=s.y_m + d)
        rng = np.random.default_rng([self.seed, _FAULT_STREAM, i, step])
        if k == "position_noise_burst":
            nx, ny = rng.normal(0.0, f.params["sigma_m"], 2)
            return replace(s, x_m=s.x_m + float(nx), y_m=s.y_m + float(ny))
        if k == "position_outliers":
            if rng.uniform() >= f.params["probability"]:
                return s
            d = f.params["magnitude_m"] * (1.0 if rng.uniform() < 0.5 else -1.0)
            return replace(s, x_m=s.x_m + d, y_m=s.y_m + d)
        raise ValueError(f"unknown fault kind {k!r}")  # (faults_from_json refuses it first)


class TensionFaults:
    """Applies the active load-cell faults to each step's readings, in step order."""

    def __init__(self, faults: list[Fault], seed: int) -> None:
        self.faults = [f for f in faults if f.kind in TENSION_KINDS]
        self.seed = seed
        self._last_out: dict[str, float] = {}  # load cell -> its last reading given
        self._held: dict[int, float] = {}

    def apply(self, step: int, t_ns: int, names: list[str], values_n: np.ndarray) -> np.ndarray:
        """values_n: the transducers' signals (TensionSensor.raw); returns the readings, faulted, at
        the bottom of the range (0). A bias and a noise burst act on the signal, before that end,
        as on a real cell: a slack line's biased cell reads the offset and its noise, not the
        offset exactly, step after step."""
        if not self.faults:
            return np.maximum(0.0, values_n)
        out = np.array(values_n, dtype=float)
        index = {n: j for j, n in enumerate(names)}
        for i, f in enumerate(self.faults):
            j = index.get(f.target)
            if j is None:
                continue
            if not f.active(t_ns):
                self._held.pop(i, None)
                continue
            if f.kind == "tension_bias":
                out[j] = out[j] + f.params["offset_kn"] * 1e3
            elif f.kind == "tension_freeze":  # (the last reading given before it, else its first)
                out[j] = self._held.setdefault(i, self._last_out.get(f.target, max(0.0, float(out[j]))))
            elif f.kind == "tension_noise_burst":
                rng = np.random.default_rng([self.seed, _TENSION_FAULT_STREAM, i, step])
                out[j] = out[j] + float(rng.normal(0.0, f.params["sigma_kn"] * 1e3))
        out = np.maximum(0.0, out)
        for n, j in index.items():
            self._last_out[n] = float(out[j])
        return out


@dataclass
class PlantFaults:
    """The plant's own faults (PLANT_KINDS) from its `faults_json`, and what they make of the plant
    at a step: the actuators whose lines have parted, and the supply pressure, if one is forced."""

    faults: list[Fault]

    @classmethod
    def from_json(cls, text: str) -> PlantFaults:
        faults = faults_from_json(text, PLANT_KINDS, PLANT_TARGETED)
        for f in faults:
            if f.kind == "line_break" and f.end_ns is not None:
                raise ValueError("faults_json (line_break): a parted line stays parted (no end_s)")
        return cls(faults)

    def broken(self, t_ns: int) -> list[str]:
        """The actuators whose lines have parted by t_ns."""
        return [f.target for f in self.faults if f.kind == "line_break" and f.start_ns <= t_ns]

    def supply_pa(self, t_ns: int) -> float | None:
        """The supply pressure forced at t_ns (the last active supply_loss), or None."""
        active = [f for f in self.faults if f.kind == "supply_loss" and f.active(t_ns)]
        return active[-1].params["pressure_bar"] * 1e5 if active else None


@dataclass(frozen=True)
class Marker:
    """One fault of the scenario's list, whatever node applies it, as ground truth for the bag
    (the plant publishes which are active, hmr_runtime.topics.FAULT_MARKERS): its place in the
    list, kind, where it acts (a load cell's, a valve's, a line's actuator, a node, a topic, the
    position sensor, the supply) and its window on the exchange steps' grid, [start_ns, end_ns)."""

    index: int
    kind: str
    where: str
    start_ns: int
    end_ns: int | None  # (None: to the end of the run)
    params: dict[str, float] = field(default_factory=dict)

    def active(self, t_ns: int) -> bool:
        return self.start_ns <= t_ns and (self.end_ns is None or t_ns < self.end_ns)


def markers_from_json(text: str) -> list[Marker]:
    """The plant's `fault_markers_json` parameter (hmr.faults.markers_json) -> the markers, every
    field checked (a parameter file is input from outside): a list of {index, kind, where,
    start_ns, end_ns (null: to the end), params: {name: number}}."""
    raw = json_list(text, "fault_markers_json")
    out = []
    for i, m in enumerate(raw):
        if not isinstance(m, dict) or set(m) != {"index", "kind", "where", "start_ns", "end_ns", "params"}:
            raise ValueError(f"fault_markers_json[{i}]: expected index, kind, where, start_ns, end_ns and params")
        start, end, params = m["start_ns"], m["end_ns"], m["params"]

        def whole(x: Any) -> bool:
            return isinstance(x, int) and not isinstance(x, bool) and x >= 0

        if not (whole(m["index"]) and isinstance(m["kind"], str) and m["kind"] and isinstance(m["where"], str)):
            raise ValueError(f"fault_markers_json[{i}]: index a whole number, kind and where strings")
        if not whole(start) or not (end is None or (whole(end) and end > start)):
            raise ValueError(
                f"fault_markers_json[{i}] ({m['kind']}): start_ns a whole number >= 0, end_ns null or after it"
            )
        if not isinstance(params, dict) or not all(isinstance(k, str) and _number(v) for k, v in params.items()):
            raise ValueError(f"fault_markers_json[{i}] ({m['kind']}): params must map names to finite numbers")
        out.append(Marker(m["index"], m["kind"], m["where"], start, end, {k: float(v) for k, v in params.items()}))
    return out
