"""The registry of motion reduction systems: one module per system, each with one `System`.

Every module of this package that defines SYSTEM (a `System` instance) is a system: to add one,
write hmr/systems/<name>.py (see README "How to extend"). Modules are taken in MODULE_ORDER, then
any others alphabetically (the order of the scenario keys they own)."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Mapping
from typing import Any

from ..schema import Entry, ScenarioError
from .base import NodeSpec, System

MODULE_ORDER = ("standard", "line_tension_ideal", "line_tension", "clamping")
_names = sorted(
    {m.name for m in pkgutil.iter_modules(__path__)} - {"base"},
    key=lambda n: (n not in MODULE_ORDER, MODULE_ORDER.index(n) if n in MODULE_ORDER else 0, n),
)
MODULES = tuple(m for m in (importlib.import_module(f"{__name__}.{n}") for n in _names) if hasattr(m, "SYSTEM"))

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
