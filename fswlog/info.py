"""``info``: what an MCAP weld log holds — channels, sample counts, rates, duration,
gaps, metadata."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import mcap


@dataclass(frozen=True, slots=True)
class Timing:
    """The clock of one channel's samples (times in [s])."""

    samples: int
    start_s: float | None = None
    end_s: float | None = None
    duration_s: float | None = None
    median_period_s: float | None = None  # from here on: two samples or more
    rate_hz: float | None = None  # None for a zero median step
    gaps: int | None = None  # steps longer than 1.5 median periods
    largest_gap_s: float | None = None
    largest_gap_at_s: float | None = None

    @classmethod
    def of(cls, t: np.ndarray) -> Timing:
        n = int(len(t))
        if n == 0:
            return cls(0)
        start, end = float(t[0]), float(t[-1])
        if n < 2:
            return cls(n, start, end, float(t[-1] - t[0]))
        d = np.diff(t)
        med = float(np.median(d))
        i = int(np.argmax(d))
        return cls(n, start, end, float(t[-1] - t[0]), med, (1.0 / med) if med > 0 else None,
                   int(np.count_nonzero(d > 1.5 * med)), float(d[i]), float(t[i]))

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"samples": self.samples}
        if self.start_s is None:
            return out
        out.update(start_s=self.start_s, end_s=self.end_s, duration_s=self.duration_s)
        if self.median_period_s is not None:
            out.update(median_period_s=self.median_period_s, rate_hz=self.rate_hz,
                       gaps=self.gaps, largest_gap_s=self.largest_gap_s,
                       largest_gap_at_s=self.largest_gap_at_s)
        return out


@dataclass(frozen=True, slots=True)
class ChannelSummary:
    """One channel: its schema and, when fswlog decodes it, its timing and fields."""

    topic: str
    schema: str
    encoding: str
    timing: Timing | None = None  # decoded channels
    fields: tuple[str, ...] = ()
    undecoded_samples: int | None = None  # another tool's channel: its message count
    role: str | None = None  # fswlog.role of the channel metadata
    columns: list[str] | None = None  # names of an ExtraSample channel's values

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"topic": self.topic, "schema": self.schema,
                               "encoding": self.encoding}
        if self.timing is not None:
            out.update(self.timing.as_dict())
            out["fields"] = list(self.fields)
        elif self.undecoded_samples is not None:
            out["samples"] = self.undecoded_samples
            out["decoded"] = False
        if self.role:
            out["role"] = self.role
        if self.columns is not None:
            out["columns"] = self.columns
        return out


@dataclass(frozen=True, slots=True)
class FileInfo:
    """What an MCAP file holds (:func:`file_info`)."""

    file: str
    size_bytes: int
    chunks: int
    truncated_at_byte: int | None
    channels: tuple[ChannelSummary, ...]
    metadata: dict[str, dict[str, str]]
    attachments: tuple[tuple[str, str, int], ...]  # name, media type, size [bytes]

    def as_dict(self) -> dict[str, Any]:
        """The JSON form (``fswlog info --format json``)."""
        return {
            "file": self.file,
            "size_bytes": self.size_bytes,
            "chunks": self.chunks,
            "truncated_at_byte": self.truncated_at_byte,
            "channels": [c.as_dict() for c in self.channels],
            "metadata": self.metadata,
            "attachments": [{"name": n, "media_type": m, "size_bytes": s}
                            for n, m, s in self.attachments],
        }


def file_info(path: str | os.PathLike[str]) -> FileInfo:
    """What an MCAP file holds (any MCAP; fswlog channels in detail)."""
    p = os.fspath(path)
    c = mcap.read(p)
    channels = []
    for ch in sorted(c.channels.values(), key=lambda x: x.id):
        cols = c.columns.get(ch.topic)
        timing: Timing | None = None
        fields: tuple[str, ...] = ()
        undecoded: int | None = None
        if cols is not None:
            t = cols.get("time_s")
            if t is None:
                t = cols["log_time_ns"].astype(np.float64) / 1e9
            timing = Timing.of(t)
            fields = tuple(k for k in cols if k not in ("log_time_ns",))
        elif ch.topic in c.unknown:
            undecoded = c.unknown[ch.topic]
        columns = _column_names(ch.metadata)
        channels.append(ChannelSummary(ch.topic, ch.schema_name, ch.message_encoding, timing,
                                       fields, undecoded, ch.metadata.get("fswlog.role"),
                                       columns))
    return FileInfo(p, c.size_bytes, c.chunks, c.truncated_at, tuple(channels), c.metadata,
                    tuple(c.attachments))


def _column_names(meta: dict[str, str]) -> list[str] | None:
    """The ``columns`` list of a channel's metadata; None when missing or not a JSON list
    of names (another tool's metadata, or damage)."""
    try:
        names = json.loads(meta["columns"]) if "columns" in meta else None
    except (ValueError, RecursionError):
        return None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        return None
    return names


def describe(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A JSON-able description of an MCAP file (:func:`file_info` as a dict)."""
    return file_info(path).as_dict()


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
