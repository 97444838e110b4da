"""The registry of motion reduction systems: one module per system, each with one `System`.

To add a system: write hmr/systems/<name>.py with a System subclass and SYSTEM = <instance>, and
list it in MODULES below (see README "How to extend")."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ..schema import Entry, ScenarioError
from . import clamping, line_tension, line_tension_ideal, standard
from .base import NodeSpec, System

MODULES = (standard, line_tension_ideal, line_tension, clamping)

REGISTRY: dict[str, System] = {m.SYSTEM.name: m.SYSTEM for m in MODULES}

# The keys each module owns, in registration order (a key owned by two modules is an error).
SCHEMA: dict[str, Entry] = {}
for _m in MODULES:
    for _k, _e in getattr(_m, "SCHEMA", {}).items():
        if _k in SCHEMA:
            raise RuntimeError(f"scenario key {_k} declared by two system modules")
        SCHEMA[_k] = _e

# Consistency checks of a module's keys that hold whatever the system (every key is always present).
SECTION_CHECKS: tuple[Callable[[Mapping[str, Any]], None], ...] = tuple(
    m.check_sections for m in MODULES if hasattr(m, "check_sections")
)


def get(name: str) -> System:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ScenarioError(f"system = {name!r}: must be one of {', '.join(REGISTRY)}") from None


__all__ = ["MODULES", "REGISTRY", "SCHEMA", "SECTION_CHECKS", "NodeSpec", "System", "get"]
