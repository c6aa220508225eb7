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


class _Clock:
    """The :class:`Timing` of one channel, gathered block by block: the first and last
    time, the count, every step's value with its count (for the exact median), the
    largest step and where it starts. ``ok`` turns false on what only the whole column
    answers exactly (blocks out of log-time order, a NaN time, time_s in some blocks
    only)."""

    #: Pending steps merged into the value counts once they exceed this many.
    MERGE = 1 << 20

    def __init__(self, by_time_s: bool) -> None:
        self.by_time_s = by_time_s
        self.ok = True
        self.n = 0
        self.first = self.last = 0.0
        self.last_log_ns: int | None = None
        self.values = np.empty(0)
        self.counts = np.empty(0, dtype=np.int64)
        self.pending: list[np.ndarray] = []
        self.npending = 0
        self.max_step = -np.inf
        self.max_at = 0.0

    def add(self, t: np.ndarray, log_ns: np.ndarray) -> None:
        if not len(t):
            return
        if (np.isnan(t).any() or np.any(log_ns[1:] < log_ns[:-1])
                or (self.last_log_ns is not None and int(log_ns[0]) < self.last_log_ns)):
            self.ok = False
            return
        self.last_log_ns = int(log_ns[-1])
        if self.n == 0:
            self.first = float(t[0])
            d = np.diff(t)
            starts = t[:-1]
        else:
            d = np.diff(t, prepend=self.last)
            starts = np.concatenate(([self.last], t[:-1]))
        self.n += len(t)
        self.last = float(t[-1])
        if len(d):
            i = int(np.argmax(d))
            if d[i] > self.max_step:  # the first largest step is kept
                self.max_step, self.max_at = float(d[i]), float(starts[i])
            self.pending.append(d)
            self.npending += len(d)
            if self.npending > max(self.MERGE, len(self.values)):
                self.merge()

    def merge(self) -> None:
        if not self.pending:
            return
        vals, counts = np.unique(np.concatenate(self.pending), return_counts=True)
        both = np.concatenate((self.values, vals))
        self.values, inverse = np.unique(both, return_inverse=True)
        self.counts = np.bincount(inverse, weights=np.concatenate((self.counts, counts)),
                                  minlength=len(self.values)).astype(np.int64)
        self.pending, self.npending = [], 0

    def _order_stat(self, k: int) -> float:
        """The k-th smallest step (0-based)."""
        return float(self.values[int(np.searchsorted(np.cumsum(self.counts), k, "right"))])

    def timing(self) -> Timing:
        """:meth:`Timing.of` of the whole column, exactly."""
        n = self.n
        if n == 0:
            return Timing(0)
        if n < 2:
            return Timing(n, self.first, self.last, self.last - self.first)
        self.merge()
        m = n - 1  # steps
        lo, hi = self._order_stat((m - 1) // 2), self._order_stat(m // 2)
        med = float(np.mean(np.array([lo, hi]))) if m % 2 == 0 else hi
        gaps = int(self.counts[self.values > 1.5 * med].sum())
        return Timing(n, self.first, self.last, self.last - self.first, med,
                      (1.0 / med) if med > 0 else None, gaps, self.max_step, self.max_at)


class _InfoHooks(mcap.ScanHooks):
    """Per channel: its clock and field names, without keeping the columns."""

    def __init__(self) -> None:
        self.clocks: dict[str, _Clock] = {}
        self.fields: dict[str, list[str]] = {}
        self.exact = True

    def block(self, topic: str, columns: dict[str, np.ndarray]) -> None:
        names = self.fields.setdefault(topic, [])
        names += [k for k in columns if k not in names and k != "log_time_ns"]
        has_time = "time_s" in columns
        clock = self.clocks.setdefault(topic, _Clock(has_time))
        if clock.by_time_s != has_time:
            clock.ok = False
        log_ns = columns["log_time_ns"]
        t = columns["time_s"] if has_time else log_ns.astype(np.float64) / 1e9
        clock.add(np.asarray(t, dtype=np.float64), log_ns)
        if not clock.ok:
            self.exact = False
            self.stop()

    def text(self, topic: str, log_time_ns: int, values: list[str]) -> None:
        clock = self.clocks.setdefault(topic, _Clock(False))
        self.fields.setdefault(topic, [])
        clock.add(np.array([log_time_ns / 1e9]), np.array([log_time_ns], dtype=np.uint64))
        if not clock.ok:
            self.exact = False
            self.stop()


def _timings(p: str) -> tuple[mcap.McapContents, dict[str, tuple[Timing, tuple[str, ...]]]]:
    """The file's contents (without columns) and, per decoded channel, its timing and
    fields: streamed block by block (constant memory); a file whose blocks need the
    whole column (out of order, NaN times) is read whole instead."""
    hooks = _InfoHooks()
    c = mcap.scan(p, hooks)
    if c is not None and hooks.exact:
        return c, {topic: (clock.timing(), tuple(hooks.fields[topic]))
                   for topic, clock in hooks.clocks.items() if clock.n}
    c = mcap.read(p)
    out = {}
    for topic, cols in c.columns.items():
        t = cols.get("time_s")
        if t is None:
            t = cols["log_time_ns"].astype(np.float64) / 1e9
        out[topic] = (Timing.of(t), tuple(k for k in cols if k not in ("log_time_ns",)))
    return c, out


def file_info(path: str | os.PathLike[str]) -> FileInfo:
    """What an MCAP file holds (any MCAP; fswlog channels in detail)."""
    p = os.fspath(path)
    c, timings = _timings(p)
    channels = []
    for ch in sorted(c.channels.values(), key=lambda x: x.id):
        timing: Timing | None = None
        fields: tuple[str, ...] = ()
        undecoded: int | None = None
        if ch.topic in timings:
            timing, fields = timings[ch.topic]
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
