"""`hmr bag info BAG`: what `ros2 bag info` tells of a bag, from the MCAP's summary (nothing is
decompressed): files and size, storage and compression, ROS distro, duration, start and end (log
time: sim time, from 0), message count, and per topic its type, count, serialization format,
offered QoS and type description hash."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader

from .bag import BagError, _unreadable, mcap_path


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024  # type: ignore[assignment]
    raise AssertionError


def _qos(text: str) -> list[dict[str, Any]]:
    try:
        offered = yaml.safe_load(text) or []
    except yaml.YAMLError:
        return []
    return offered if isinstance(offered, list) else []


def info(bag_dir: str | Path) -> dict[str, Any]:
    path = mcap_path(bag_dir)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            records = list(reader.iter_metadata()) if summary is not None else []
    except Exception as e:  # noqa: BLE001 - every way a foreign or broken file fails the reader
        raise BagError(f"{_unreadable(path, e)}; if it was cut off, `hmr bag recover {bag_dir}` completes it") from None
    if summary is None or summary.statistics is None:
        raise BagError(f"{path}: no MCAP summary (cut off by a crash? `hmr bag recover {bag_dir}` completes it)")
    st = summary.statistics
    counts = st.channel_message_counts
    topics = []
    for cid, ch in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        schema = summary.schemas.get(ch.schema_id)
        topics.append(
            {
                "topic": ch.topic,
                "type": schema.name if schema else "",
                "count": int(counts.get(cid, 0)),
                "serialization_format": ch.message_encoding,
                "offered_qos": _qos(ch.metadata.get("offered_qos_profiles", "")),
                "type_description_hash": ch.metadata.get("topic_type_hash", ""),
            }
        )
    chunks = summary.chunk_indexes
    distro = next((m.metadata.get("ROS_DISTRO", "") for m in records if m.name == "rosbag2"), "")
    files = sorted(Path(bag_dir).glob("*.mcap"))
    return {
        "files": [p.name for p in files],
        "bag_size_bytes": sum(p.stat().st_size for p in files),
        "storage_id": "mcap",
        "compression": sorted({c.compression or "none" for c in chunks}),
        "chunks": len(chunks),
        "uncompressed_bytes": sum(c.uncompressed_size for c in chunks),
        "ros_distro": distro,
        "start_ns": int(st.message_start_time),
        "end_ns": int(st.message_end_time),
        "duration_ns": int(st.message_end_time - st.message_start_time),
        "messages": int(st.message_count),
        "topics": topics,
    }


def _qos_text(offered: list[dict[str, Any]]) -> str:
    if not offered:
        return "-"
    q = offered[0]  # (history: 'unknown' in what DDS discovery tells of a publisher, as in rosbag2's)
    history = {"keep_last": f", keep_last {q.get('depth')}", "keep_all": ", keep_all"}.get(str(q.get("history")), "")
    more = f" (+{len(offered) - 1} more publishers)" if len(offered) > 1 else ""
    return f"{q.get('reliability')}, {q.get('durability')}{history}{more}"


def format_info(i: dict[str, Any]) -> str:
    w = max((len(t["topic"]) for t in i["topics"]), default=0)
    wt = max((len(t["type"]) for t in i["topics"]), default=0)
    lines = [
        f"Files:             {', '.join(i['files'])}",
        f"Bag size:          {_size(i['bag_size_bytes'])}",
        f"Storage id:        {i['storage_id']} ({', '.join(i['compression'])} chunks: {i['chunks']}, "
        f"{_size(i['uncompressed_bytes'])} uncompressed)",
        f"ROS Distro:        {i['ros_distro'] or 'unknown'}",
        f"Duration:          {i['duration_ns'] / 1e9:.9f}s",
        f"Start:             {i['start_ns'] / 1e9:.9f} s (log time: sim time)",
        f"End:               {i['end_ns'] / 1e9:.9f} s",
        f"Messages:          {i['messages']}",
        "Topic information:",
    ]
    for t in i["topics"]:
        lines.append(
            f"  {t['topic']:<{w}} | {t['type']:<{wt}} | Count: {t['count']:>6} | {t['serialization_format']} | "
            f"QoS: {_qos_text(t['offered_qos'])}"
        )
    return "\n".join(lines)
