"""StampJoin: the fire rule of a node with several inputs per step, as plain Python (unit-tested
without DDS, tests/test_join.py).

Each input of a step arrives on its own topic, stamped with the step's sim time, in any order. A
step is complete once every required input of it is in; complete steps come out in stamp order,
each exactly once; when a step comes out, whatever is left of older steps is dropped (a step
that can no longer complete - an input lost in real time - must not hold memory or come out
late). In lockstep at most one step is in flight, so this is simply "fire when both are in"."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class StampJoin:
    def __init__(self, inputs: Iterable[str]) -> None:
        self.inputs = tuple(inputs)
        if not self.inputs or len(set(self.inputs)) != len(self.inputs):
            raise ValueError(f"StampJoin inputs {self.inputs!r}: need one or more distinct names")
        self.required = set(self.inputs)
        self._pending: dict[int, dict[str, Any]] = {}
        self.last_out: int | None = None
        self.dropped = 0  # steps dropped incomplete

    def require(self, inputs: Iterable[str]) -> list[tuple[int, dict[str, Any]]]:
        """Change which inputs a step needs (e.g. a lost peer: its input no longer awaited); returns
        the steps this completes."""
        req = set(inputs)
        if not req <= set(self.inputs) or not req:
            raise ValueError(f"StampJoin.require({sorted(req)}): must be a non-empty subset of {self.inputs}")
        self.required = req
        return self._complete()

    def put(self, name: str, stamp_ns: int, value: Any) -> list[tuple[int, dict[str, Any]]]:
        """Store one input; returns the steps now complete, oldest first: (stamp_ns, {input: value})."""
        if name not in self.inputs:
            raise KeyError(f"StampJoin: unknown input {name!r} (inputs: {', '.join(self.inputs)})")
        if self.last_out is not None and stamp_ns <= self.last_out:
            return []  # a step that already came out (or was dropped): never twice
        self._pending.setdefault(stamp_ns, {})[name] = value
        return self._complete()

    def _complete(self) -> list[tuple[int, dict[str, Any]]]:
        out = []
        for ns in sorted(self._pending):
            got = self._pending[ns]
            if not self.required <= set(got):
                continue
            for old in [s for s in self._pending if s < ns]:
                del self._pending[old]
                self.dropped += 1
            out.append((ns, self._pending.pop(ns)))
            self.last_out = ns
        return out

    def __len__(self) -> int:
        return len(self._pending)
