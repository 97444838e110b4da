"""Injected faults of the instruments (issue 11 item 5, the sensor part): what the scenario's
`faults:` list does to the relative-position sensor and to an actuator's load cell between its
start and its end.

Each fault is (kind, start, end, parameters); several may overlap (applied in list order). Like the
sensor noise, every random draw is seeded by (seed, a stream of its own, the fault's index, the
step), so a lockstep run with faults repeats exactly and a fault changes nothing outside its window.

| kind | what the sensor then gives | parameters |
|---|---|---|
| position_dropout | no sample (valid = false), as a lost sample | - |
| position_freeze | the last valid sample before the fault, again and again, claimed valid | - |
| position_bias | every sample offset | offset_m |
| position_drift | every sample offset by rate x (t - start) | rate_m_s |
| position_noise_burst | every sample with more noise | sigma_m |
| position_outliers | a sample, with the probability, off by +-magnitude | magnitude_m, probability |
| tension_bias | the target actuator's load cell offset (never below 0) | target, offset_kn |
| tension_freeze | its last reading before the fault, again and again | target |
| tension_noise_burst | its readings with more noise (never below 0) | target, sigma_kn |

This module is pure (the sensors node applies it; hmr.faults checks a scenario's list)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace

import numpy as np

from .sensors import PositionSample

_FAULT_STREAM = 3  # (the position noise is stream 1, the tension noise 2: hmr sensors)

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


@dataclass(frozen=True)
class Fault:
    kind: str
    start_s: float
    end_s: float  # (inf: to the end of the run)
    params: dict[str, float] = field(default_factory=dict)
    target: str = ""  # (a tension fault's load cell: the actuator's id)

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


def faults_from_json(text: str) -> list[Fault]:
    """The sensors node's `faults_json` parameter -> faults, every field checked again (a parameter
    file is input from outside; hmr.faults wrote it, but nothing here trusts that)."""
    try:
        raw = json.loads(text) if text else []
    except json.JSONDecodeError as e:
        raise ValueError(f"faults_json: not JSON ({e})") from None
    if not isinstance(raw, list):
        raise ValueError("faults_json: expected a list of faults")
    out = []
    for i, f in enumerate(raw):
        if not isinstance(f, dict) or f.get("kind") not in SENSOR_KINDS:
            raise ValueError(f"faults_json[{i}]: kind must be one of {', '.join(SENSOR_KINDS)}")
        names = SENSOR_KINDS[f["kind"]]
        target = f.get("target", "")
        if (f["kind"] in TENSION_KINDS) != (isinstance(target, str) and bool(target)):
            raise ValueError(f"faults_json[{i}] ({f['kind']}): a tension fault has a target, a position fault none")
        params = f.get("params", {})
        if not isinstance(params, dict) or set(params) != set(names):
            raise ValueError(f"faults_json[{i}] ({f['kind']}): expected the parameters {list(names)}")
        values = [f.get("start_s"), f.get("end_s"), *params.values()]
        if not all(isinstance(x, int | float) and not math.isnan(x) for x in values):
            raise ValueError(f"faults_json[{i}] ({f['kind']}): start_s, end_s and parameters must be numbers")
        if not 0.0 <= f["start_s"] < f["end_s"]:
            raise ValueError(f"faults_json[{i}] ({f['kind']}): needs 0 <= start_s < end_s")
        values_ = {k: float(v) for k, v in params.items()}
        out.append(Fault(f["kind"], float(f["start_s"]), float(f["end_s"]), values_, target))
    return out


class PositionFaults:
    """Applies the active position faults to each sample, in step order (freeze keeps the last
    valid sample it saw before its window)."""

    def __init__(self, faults: list[Fault], seed: int) -> None:
        self.faults = [f for f in faults if f.kind in POSITION_KINDS]
        self.seed = seed
        self._last_valid: PositionSample | None = None
        self._held: dict[int, PositionSample | None] = {}  # freeze fault index -> the sample it holds

    def apply(self, step: int, t_s: float, s: PositionSample) -> PositionSample:
        out = s
        for i, f in enumerate(self.faults):
            if not f.active(t_s):
                if f.kind == "position_freeze":
                    self._held.pop(i, None)
                continue
            out = self._one(i, f, step, t_s, out)
        if s.valid and not any(f.active(t_s) for f in self.faults):
            self._last_valid = s
        return out

    def _one(self, i: int, f: Fault, step: int, t_s: float, s: PositionSample) -> PositionSample:
        k = f.kind
        if k == "position_dropout":
            return replace(s, valid=False, x_m=0.0, y_m=0.0)
        if k == "position_freeze":
            held = self._held.setdefault(i, self._last_valid)
            return held if held is not None else s  # (nothing valid before it: nothing to hold)
        if not s.valid:  # (no sample this step: nothing to offset)
            return s
        if k == "position_bias":
            d = f.params["offset_m"]
            return replace(s, x_m=s.x_m + d, y_m=s.y_m + d)
        if k == "position_drift":
            d = f.params["rate_m_s"] * (t_s - f.start_s)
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
    """Applies the active load-cell faults to each step's readings (freeze keeps the target's last
    reading before its window), in step order."""

    def __init__(self, faults: list[Fault], seed: int) -> None:
        self.faults = [f for f in faults if f.kind in TENSION_KINDS]
        self.seed = seed
        self._last: dict[str, float] = {}
        self._held: dict[int, float | None] = {}

    def apply(self, step: int, t_s: float, names: list[str], values_n: np.ndarray) -> np.ndarray:
        if not self.faults:
            return values_n
        out = np.array(values_n, dtype=float)
        index = {n: j for j, n in enumerate(names)}
        for i, f in enumerate(self.faults):
            j = index.get(f.target)
            if j is None:
                continue
            if not f.active(t_s):
                self._held.pop(i, None)
                continue
            if f.kind == "tension_bias":
                out[j] = max(0.0, out[j] + f.params["offset_kn"] * 1e3)
            elif f.kind == "tension_freeze":
                held = self._held.setdefault(i, self._last.get(f.target))
                out[j] = out[j] if held is None else held
            elif f.kind == "tension_noise_burst":
                rng = np.random.default_rng([self.seed, _FAULT_STREAM, i, step])
                out[j] = max(0.0, out[j] + float(rng.normal(0.0, f.params["sigma_kn"] * 1e3)))
        for n, j in index.items():
            if not any(f.active(t_s) and f.target == n for f in self.faults):
                self._last[n] = float(values_n[j])
        return out
