"""Complete message definitions in rosbag2's `ros2msg` encoding, as rosbag2 writes them
(rosbag2_cpp LocalMessageDefinitionSource): the top-level .msg text, then each dependency after a
line of 80 '=' and a line 'MSG: <name>', the name as the field refers to it (`std_msgs/Header`;
a type of the same package unqualified, `Auth` in hmr_msgs: `hmr_msgs/Auth`) - Foxglove's parser
resolves a field's type by that name. Depth first: a dependency's own dependencies follow it,
each message's in sorted order, every one once (rosbag2 docs/message_definition_encoding.md)."""

from __future__ import annotations

import json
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
    """'std_msgs/msg/Header' or 'std_msgs/Header' -> the text of Header.msg."""
    parts = full_type.split("/")
    if len(parts) == 2:
        parts.insert(1, "msg")
    pkg, kind, name = parts
    for share in _share_dirs():
        f = share / pkg / kind / f"{name}.msg"
        if f.is_file():
            return f.read_text()
    raise FileNotFoundError(f"no .msg file for {full_type} under {[str(d) for d in _share_dirs()]}")


def field_types(text: str, package: str) -> list[str]:
    """The non-primitive field types a .msg text refers to, sorted, as it names them ('pkg/Name';
    a type of its own package unqualified is named '<package>/Name')."""
    out = set()
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()[0]
        base = tok.split("[", 1)[0].split("<=", 1)[0]
        if base in PRIMITIVES:
            continue
        out.add(base if "/" in base else f"{package}/{base}")
    return sorted(out)


@cache
def full_definition(full_type: str) -> str:
    """Complete ros2msg definition of `full_type` ('pkg/msg/Name') with all dependencies appended."""
    seen: set[str] = set()

    def append(name: str, package: str) -> str:
        text = msg_text(name)
        for dep in field_types(text, package):
            if dep not in seen:
                seen.add(dep)
                text += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep, dep.split("/")[0])
        return text

    return append(full_type, full_type.split("/")[0])


@cache
def type_hash(full_type: str) -> str:
    """The type description hash of 'pkg/msg/Name' (REP 2011, 'RIHS01_...'), as its package's
    generated <Name>.json holds it; '' when that file is not there (rosbag2 leaves it empty then)."""
    pkg, kind, name = full_type.split("/")
    for share in _share_dirs():
        f = share / pkg / kind / f"{name}.json"
        if f.is_file():
            for entry in json.loads(f.read_text()).get("type_hashes", []):
                if entry.get("type_name") == full_type:
                    return str(entry["hash_string"])
    return ""
