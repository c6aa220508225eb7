"""``info``: what an MCAP weld log holds — channels, sample counts, rates, duration,
gaps, metadata."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import mcap


def _timing(t: np.ndarray) -> dict[str, Any]:
    n = int(len(t))
    out: dict[str, Any] = {"samples": n}
    if n == 0:
        return out
    out["start_s"] = float(t[0])
    out["end_s"] = float(t[-1])
    out["duration_s"] = float(t[-1] - t[0])
    if n >= 2:
        d = np.diff(t)
        med = float(np.median(d))
        out["median_period_s"] = med
        out["rate_hz"] = (1.0 / med) if med > 0 else None
        big = d > 1.5 * med
        out["gaps"] = int(np.count_nonzero(big))
        i = int(np.argmax(d))
        out["largest_gap_s"] = float(d[i])
        out["largest_gap_at_s"] = float(t[i])
    return out


def describe(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A JSON-able description of an MCAP file (any MCAP; fswlog channels in detail)."""
    p = os.fspath(path)
    c = mcap.read(p)
    channels = []
    for ch in sorted(c.channels.values(), key=lambda x: x.id):
        entry: dict[str, Any] = {"topic": ch.topic, "schema": ch.schema_name,
                                 "encoding": ch.message_encoding}
        cols = c.columns.get(ch.topic)
        if cols is not None:
            t = cols.get("time_s")
            if t is None:
                t = cols["log_time_ns"].astype(np.float64) / 1e9
            entry.update(_timing(t))
            entry["fields"] = [k for k in cols if k not in ("log_time_ns",)]
        elif ch.topic in c.unknown:
            entry["samples"] = c.unknown[ch.topic]
            entry["decoded"] = False
        role = ch.metadata.get("fswlog.role")
        if role:
            entry["role"] = role
        if "columns" in ch.metadata:
            entry["columns"] = json.loads(ch.metadata["columns"])
        channels.append(entry)
    return {
        "file": p,
        "size_bytes": c.size_bytes,
        "chunks": c.chunks,
        "truncated_at_byte": c.truncated_at,
        "channels": channels,
        "metadata": c.metadata,
        "attachments": [{"name": n, "media_type": m, "size_bytes": s}
                        for n, m, s in c.attachments],
    }


def format_text(d: dict[str, Any]) -> str:
    lines = [f"{d['file']}: {d['size_bytes']} bytes, {d['chunks']} chunks"]
    if d.get("truncated_at_byte") is not None:
        lines.append(f"  TRUNCATED at byte {d['truncated_at_byte']}")
    lines.append("channels:")
    for ch in d["channels"]:
        s = f"  {ch['topic']} [{ch['schema'] or '?'}] {ch.get('samples', 0)} samples"
        if ch.get("rate_hz"):
            s += f", {ch['rate_hz']:.6g} Hz"
        if "duration_s" in ch:
            s += f", {ch['start_s']:.6g}–{ch['end_s']:.6g} s ({ch['duration_s']:.6g} s)"
        if ch.get("gaps"):
            s += (f", {ch['gaps']} gaps (largest {ch['largest_gap_s']:.6g} s at "
                  f"{ch['largest_gap_at_s']:.6g} s)")
        if ch.get("decoded") is False:
            s += ", not decoded (not an fswlog schema)"
        lines.append(s)
        if ch.get("fields"):
            lines.append("      fields: " + ", ".join(ch["fields"]))
        if ch.get("columns"):
            lines.append("      columns: " + ", ".join(ch["columns"]))
    lines.append("metadata:")
    for name, rec in d["metadata"].items():
        lines.append(f"  [{name}]")
        for k, v in rec.items():
            v1 = v if len(v) < 100 and "\n" not in v else v.replace("\n", " | ")[:100] + " …"
            lines.append(f"    {k} = {v1}")
    if d["attachments"]:
        lines.append("attachments:")
        for a in d["attachments"]:
            lines.append(f"  {a['name']} ({a['media_type']}, {a['size_bytes']} bytes)")
    return "\n".join(lines)
