"""YAML for scenario files and --set values, loaded safely: at most MAX_BYTES of UTF-8 text, at
most MAX_DEPTH levels of nesting, no aliases (so no alias bomb: nothing expands), no duplicate keys
(PyYAML silently keeps the last), and numbers in exponent form without a dot (1e300, 2E-5) read as
numbers, as YAML 1.2 and every user expect (PyYAML's YAML 1.1 reads them as strings). Anything
else is a SafeYAMLError naming the line."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode

MAX_BYTES = 1 << 20  # a scenario is a few kB
MAX_DEPTH = 32


class SafeYAMLError(ValueError):
    """Input that is not a safe, plain YAML document."""


class _Loader(yaml.SafeLoader):
    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise SafeYAMLError(f"line {mark.line + 1}: aliases (*name) are not accepted in a scenario")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            mark = self.peek_event().start_mark
            raise SafeYAMLError(f"line {mark.line + 1}: nested deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = key_node.value if isinstance(key_node, ScalarNode) else None
            if key is not None and key in seen:
                raise SafeYAMLError(f"line {key_node.start_mark.line + 1}: key {key!r} given twice")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_EXP_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789"))


class _Dumper(yaml.SafeDumper):
    """Writes what _Loader reads back the same: a string that looks like an exponent number is quoted."""


_Dumper.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789"))


def dumps(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False)


def loads(text: str) -> Any:
    """One YAML document from text (None for an empty one)."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise SafeYAMLError(f"longer than {MAX_BYTES} bytes")
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except SafeYAMLError:
        raise
    except yaml.YAMLError as e:
        raise SafeYAMLError(f"not valid YAML ({e})") from None
    except ValueError as e:  # e.g. an integer of more digits than Python converts
        raise SafeYAMLError(f"not a usable value ({e})") from None
    except RecursionError:
        raise SafeYAMLError(f"nested deeper than {MAX_DEPTH} levels") from None


def load_file(path: str | Path) -> Any:
    """One YAML document from a file of at most MAX_BYTES of UTF-8 text."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise SafeYAMLError(f"{size} bytes: longer than {MAX_BYTES}")
        data = path.read_bytes()
    except OSError as e:
        raise SafeYAMLError(f"cannot read it ({e.strerror})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SafeYAMLError(f"not UTF-8 text (byte {e.start}): is it a scenario file?") from None
    if "\x00" in text:
        raise SafeYAMLError("not a text file (it holds NUL bytes)")
    return loads(text)
