"""Complete message definitions in rosbag2's `ros2msg` encoding: the top-level .msg text, then
every dependency (recursively, each once) after a line of 80 '=' and a line 'MSG: pkg/msg/Name'
(rosbag2 docs/message_definition_encoding.md)."""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
DELIMITER = "=" * 80


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


@cache
def msg_text(full_type: str) -> str:
    """'std_msgs/msg/Header' -> the text of Header.msg."""
    pkg, kind, name = full_type.split("/")
    for share in _share_dirs():
        f = share / pkg / kind / f"{name}.msg"
        if f.is_file():
            return f.read_text()
    raise FileNotFoundError(f"no .msg file for {full_type} under {[str(d) for d in _share_dirs()]}")


def field_types(text: str, package: str) -> list[str]:
    """The non-primitive field types a .msg text refers to, as 'pkg/msg/Name'."""
    out = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()[0]
        base = tok.split("[", 1)[0].split("<=", 1)[0]
        if base in PRIMITIVES:
            continue
        parts = base.split("/")
        if len(parts) == 1:
            full = "std_msgs/msg/Header" if base == "Header" else f"{package}/msg/{base}"
        elif len(parts) == 2:
            full = f"{parts[0]}/msg/{parts[1]}"
        else:
            full = base
        if full not in out:
            out.append(full)
    return out


@cache
def full_definition(full_type: str) -> str:
    """Complete ros2msg definition of `full_type` with all dependencies appended."""
    main = msg_text(full_type)
    seen: list[str] = []
    stack = field_types(main, full_type.split("/")[0])
    while stack:
        t = stack.pop(0)
        if t in seen:
            continue
        seen.append(t)
        stack.extend(d for d in field_types(msg_text(t), t.split("/")[0]) if d not in seen)
    parts = [main.rstrip("\n")]
    for t in seen:
        parts.append(f"{DELIMITER}\nMSG: {t}\n{msg_text(t).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"
