"""The parameter types a node declares: every parameter is required, typed, and comes from the
launcher's params file (nothing falls back to a default in code that could differ from the
graph's value). A node lists `name -> type`; GraphNode checks the file has each with that type."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rclpy.parameter import Parameter

# The types, as plain Python types (a pure core can declare its parameters without rclpy).
FLOAT: Any = float
INT: Any = int
STR: Any = str
BOOL: Any = bool
FLOATS: Any = list[float]
INTS: Any = list[int]
STRS: Any = list[str]
BOOLS: Any = list[bool]

ParamSpec = Mapping[str, Any]

ROS_TYPES = {
    FLOAT: Parameter.Type.DOUBLE,
    INT: Parameter.Type.INTEGER,
    STR: Parameter.Type.STRING,
    BOOL: Parameter.Type.BOOL,
    FLOATS: Parameter.Type.DOUBLE_ARRAY,
    INTS: Parameter.Type.INTEGER_ARRAY,
    STRS: Parameter.Type.STRING_ARRAY,
    BOOLS: Parameter.Type.BOOL_ARRAY,
}


def ros_type(t: Any) -> Parameter.Type:
    try:
        return ROS_TYPES[t]
    except KeyError:
        raise ValueError(
            f"parameter type {t!r}: must be one of float, int, str, bool, list[float|int|str|bool]"
        ) from None


def records(node: str, p: Mapping[str, Any], *keys: str) -> list[tuple[Any, ...]]:
    """Parallel array parameters as records: records(name, p, "a", "b") -> [(a0, b0), ...]. ROS
    parameters have no list of records (and a params file cannot type an empty array), so a table
    travels as one array per column; the error names the columns that differ in length."""
    lengths = {k: len(p[k]) for k in keys}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"node {node}: parameters {', '.join(keys)} must have one entry each per row, got {lengths}")
    return list(zip(*(p[k] for k in keys), strict=True))


def check_given(node: str, spec: ParamSpec, given: Mapping[str, Parameter]) -> None:
    """Every key of spec is in given (the node's parameter overrides) with the declared type;
    the error names every missing or mistyped key."""
    missing = sorted(k for k in spec if k not in given)
    if missing:
        raise ValueError(f"node {node}: parameters not given (use --params-file): {', '.join(missing)}")
    bad = [
        f"{k} (expected {ros_type(spec[k]).name.lower()}, got {given[k].type_.name.lower()} {given[k].value!r})"
        for k in spec
        if given[k].type_ != ros_type(spec[k])
    ]
    if bad:
        raise ValueError(f"node {node}: parameters of the wrong type: {'; '.join(bad)}")
