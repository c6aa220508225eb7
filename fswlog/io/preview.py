"""``fswlog inspect``: what fswlog detects in a raw log, before it is ingested.

:func:`inspect_raw` reads the file as :func:`~fswlog.io.read_table` would (with no signal
required but ``time_s``) and reports the encoding, delimiter, decimal mark, header line,
time format, each column with its unit and the canonical signal it maps to (or "extra"),
rates, the row count and which signals a twin replay needs but the file lacks — so a user
can write the mapping file (``docs/mapping.md``) in one go.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field

import numpy as np

from ..signals import LOG_BY_NAME, TWIN_REQUIRED
from ..units import parse_header
from . import read_table
from .mapping import Mapping, find_mapping, load_mapping


@dataclass(frozen=True, slots=True)
class ColumnPreview:
    """One source column.

    Attributes
    ----------
    header
        The source header.
    signal
        The canonical signal it feeds, or ``"extra"``.
    unit
        The unit as found (header, format metadata or MAP file); for an extra the one
        written in its header, if any.
    samples
        Rows with a value.
    rate_hz
        Median sample rate of those rows [Hz]; None for fewer than two.
    """

    header: str
    signal: str
    unit: str
    samples: int
    rate_hz: float | None


@dataclass(frozen=True, slots=True)
class Preview:
    """What :func:`inspect_raw` found in one raw log."""

    path: str
    format: str
    rows: int
    duration_s: float
    time_format: str  #: ``"seconds"`` or the date-time format detected
    start_time: str | None
    columns: list[ColumnPreview]
    missing: list[str]  #: signals a twin replay needs that no column gives
    mapping_file: str | None
    detected: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict."""
        return asdict(self)

    def table_lines(self) -> list[str]:
        """The preview as aligned text lines."""
        d = self.detected
        out = [f"{self.path}: {self.format}, {self.rows} rows over {self.duration_s:.6g} s"]
        if self.mapping_file:
            out.append(f"  mapping: {self.mapping_file}")
        for key in ("encoding", "delimiter", "decimal", "header_line"):
            if key in d:
                out.append(f"  {key.replace('_', ' ')}: {d[key]!r}" if key == "delimiter"
                           else f"  {key.replace('_', ' ')}: {d[key]}")
        out.append(f"  time format: {self.time_format}"
                   + (f" (start {self.start_time})" if self.start_time else ""))
        for k, v in self.metadata.items():
            out.append(f"  metadata: {k} = {v}")
        w = max([len(c.header) for c in self.columns] + [6])
        out.append(f"  {'column':<{w}}  {'signal':<22} {'unit':<8} {'samples':>8} {'rate':>10}")
        for c in self.columns:
            rate = f"{c.rate_hz:.6g} Hz" if c.rate_hz is not None else "-"
            out.append(f"  {c.header:<{w}}  {c.signal:<22} {c.unit:<8} {c.samples:>8} "
                       f"{rate:>10}")
        out.append("  missing: " + (", ".join(self.missing) if self.missing else "nothing "
                                    "(a twin replay has its inputs)"))
        out += [f"  note: {n}" for n in self.notes]
        return out


def _rate(t: np.ndarray) -> float | None:
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    return 1.0 / step if step > 0 else None


def inspect_raw(path: str | os.PathLike[str], *,
                mapping: Mapping | str | os.PathLike[str] | None = None,
                encoding: str | None = None) -> Preview:
    """Preview raw log *path* (the MAP file is *mapping*, else
    :func:`~fswlog.io.mapping.find_mapping`).

    With no column mapped to ``time_s``, the first column is taken as the clock (and a
    note says so).

    Raises
    ------
    InputError
        If the file cannot be read (a bad cell, a clock that is not increasing, ...).
    """
    p = os.fspath(path)
    map_file: str | None = None
    if mapping is None:
        map_file = find_mapping(p)
        mapping = load_mapping(map_file) if map_file else None
    elif not isinstance(mapping, Mapping):
        map_file = os.fspath(mapping)
        mapping = load_mapping(map_file)
    else:
        map_file = mapping.path
    t = read_table(p, mapping=mapping, encoding=encoding, required=("time_s",),
                   guess_time=True)
    time = t.columns["time_s"]
    cols: list[ColumnPreview] = []
    for name, header in t.sources.items():
        present = t.present[name]
        unit = t.units.get(name, LOG_BY_NAME[name].unit)
        cols.append(ColumnPreview(header, name, unit, int(present.sum()), _rate(time[present])))
    for header, values in t.extra.items():
        if values.dtype == object:
            present = np.asarray([bool(str(v).strip()) for v in values], dtype=bool)
        else:
            present = ~np.isnan(values)
        cols.append(ColumnPreview(header, "extra", parse_header(header)[1] or "",
                                  int(present.sum()), _rate(time[present])))
    missing = [s for s in TWIN_REQUIRED if s not in t.columns]
    notes = list(t.notes)
    header = t.sources["time_s"]
    named = {"time_s", *(mapping.sources("time_s") if mapping is not None else ())}
    if not {header, parse_header(header)[0]} & named:
        notes.insert(0, f"time_s: no column is mapped to it; guessed the first column "
                        f"{header!r} (set [columns] time_s)")
    fmt = t.clock.format if t.clock is not None else "seconds"
    return Preview(path=p, format=t.source_format, rows=t.n_rows,
                   duration_s=float(time[-1] - time[0]) if t.n_rows else 0.0,
                   time_format=fmt, start_time=t.start_time, columns=cols, missing=missing,
                   mapping_file=map_file, detected=dict(t.detected), metadata=dict(t.metadata),
                   notes=notes)


__all__ = ["inspect_raw", "Preview", "ColumnPreview"]
