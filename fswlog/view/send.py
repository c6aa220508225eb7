"""Sending series to a Rerun stream: ``send_columns`` on the ``weld_time`` and ``sample``
timelines in slices of :data:`SEND_ROWS` samples, over Arrow columns made once per clock
(:class:`Clocks`), and each series' static style. Used by
:mod:`~fswlog.view.recording` (a prepared log) and :mod:`~fswlog.view.streamed` (a long
log sent block by block)."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np
import pyarrow as pa

from .paths import SAMPLE_TIMELINE, TIME_TIMELINE
from .records import PreparedLog, Series

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr


#: Samples per ``send_columns`` call: a long series goes in slices, so the Arrow copies
#: Rerun makes of one call stay small.
SEND_ROWS = 1 << 18


def _nanoseconds(time_s: np.ndarray) -> np.ndarray:
    """``round(time_s · 1e9)`` as ``timedelta64[ns]``: the ``weld_time`` column."""
    return np.round(time_s * 1e9).astype(np.int64).astype("timedelta64[ns]")


class _Index:
    """One ``send_columns`` index (the ``TimeColumnLike`` protocol of Rerun) over an Arrow
    array made once: the slices of a series share it (zero-copy)."""

    def __init__(self, timeline: str, times: pa.Array) -> None:
        self.timeline, self.times = timeline, times

    def timeline_name(self) -> str:
        return self.timeline

    def as_arrow_array(self) -> pa.Array:
        return self.times


class _Scalars:
    """``rr.Scalars.columns(scalars=values)`` (one scalar per row, the same Arrow
    ``list<double>`` column) without its per-call partition arrays: the offsets are one
    shared ``0, 1, 2 …`` array and the values are not copied."""

    def __init__(self, offsets: pa.Array, values: np.ndarray) -> None:
        import rerun as rr

        self.descriptor = rr.Scalars.descriptor_scalars()
        self.column = pa.ListArray.from_arrays(offsets.slice(0, len(values) + 1),
                                               pa.array(values, pa.float64()))

    def component_descriptor(self) -> object:
        return self.descriptor

    def as_arrow_array(self) -> pa.Array:
        return self.column


def _scalars(offsets: pa.Array, values: np.ndarray) -> list[rr.ComponentColumn]:
    """The ``columns`` argument of ``send_columns`` for *values* (duck-typed: Rerun calls
    only ``component_descriptor`` and ``as_arrow_array``)."""
    return cast("list[rr.ComponentColumn]", [_Scalars(offsets, values)])


class Clocks:
    """The Arrow columns of each time and row array (``weld_time`` nanoseconds, ``sample``
    rows), made once: the series of one clock share their arrays
    (:mod:`~fswlog.view.preparation`), so every one of them reuses the columns."""

    def __init__(self) -> None:
        self._made: dict[tuple[str, int], tuple[np.ndarray, pa.Array]] = {}
        self.offsets = pa.array(np.arange(SEND_ROWS + 1, dtype=np.int32))

    def _column(self, kind: str, a: np.ndarray) -> pa.Array:
        hit = self._made.get((kind, id(a)))
        if hit is None or hit[0] is not a:  # (the array kept: its id stays unique)
            col = (pa.array(_nanoseconds(a), pa.duration("ns")) if kind == "ns"
                   else pa.array(a, pa.int64()))
            hit = (a, col)
            self._made[(kind, id(a))] = hit
        return hit[1]

    def ns(self, time_s: np.ndarray) -> pa.Array:
        return self._column("ns", time_s)

    def rows(self, rows: np.ndarray) -> pa.Array:
        return self._column("rows", rows)


def send_series(rec: rr.RecordingStream, root: str, s: Series,
                 clocks: Clocks | None = None) -> None:
    """Send *s* under */root* with ``send_columns``, in slices of :data:`SEND_ROWS`
    samples (samples before the log's first row go on ``weld_time`` only), and its
    style."""

    path = f"/{root}/{s.leaf}"
    if not len(s.values):
        return
    clocks = clocks or Clocks()
    inside = s.rows >= 0
    if not inside.all():  # samples before the log's first row have no row: weld_time only
        t, r, v = s.time_s[~inside], s.rows[~inside], s.values[~inside]
        rec.send_columns(path, indexes=[_Index(TIME_TIMELINE, clocks.ns(t))],
                         columns=_scalars(clocks.offsets, v))
        t, r, v = s.time_s[inside], s.rows[inside], s.values[inside]
    else:
        t, r, v = s.time_s, s.rows, s.values
    ns, rows = clocks.ns(t), clocks.rows(r)
    for lo in range(0, len(v), SEND_ROWS):
        n = min(SEND_ROWS, len(v) - lo)
        rec.send_columns(path, indexes=[_Index(TIME_TIMELINE, ns.slice(lo, n)),
                                        _Index(SAMPLE_TIMELINE, rows.slice(lo, n))],
                         columns=_scalars(clocks.offsets, v[lo:lo + n]))
    send_style(rec, path, s)


def send_style(rec: rr.RecordingStream, path: str, s: Series) -> None:
    """The static style of *s* (``SeriesPoints`` or ``SeriesLines``) at *path*."""
    import rerun as rr

    style: rr.SeriesPoints | rr.SeriesLines
    if s.kind == "points":
        style = rr.SeriesPoints(names=[s.name], colors=[s.colour], markers=["circle"],
                                marker_sizes=[2.5], visible_series=[s.visible])
    else:
        style = rr.SeriesLines(
            names=[s.name], colors=[s.colour], widths=[1.5], visible_series=[s.visible],
            interpolation_mode="StepAfter" if s.step else "Linear")
    rec.log(path, style, static=True)


def send_columns(rec: rr.RecordingStream, path: str, ns: pa.Array, rows: pa.Array,
                 values: np.ndarray, offsets: pa.Array) -> None:
    """One ``send_columns`` of *values* at *path* on ``weld_time`` (*ns*, Arrow
    durations) and ``sample`` (*rows*, Arrow int64), at most :data:`SEND_ROWS` samples;
    *offsets* is a shared ``0, 1, 2 …`` int32 Arrow array of at least ``len + 1``."""
    rec.send_columns(path, indexes=[_Index(TIME_TIMELINE, ns), _Index(SAMPLE_TIMELINE, rows)],
                     columns=_scalars(offsets, values))


def arrow_times(time_s: np.ndarray, rows: np.ndarray) -> tuple[pa.Array, pa.Array]:
    """The ``weld_time`` (``round(time_s · 1e9)`` ns) and ``sample`` Arrow columns."""
    return pa.array(_nanoseconds(time_s), pa.duration("ns")), pa.array(rows, pa.int64())


def send_documents(rec: rr.RecordingStream, p: PreparedLog) -> None:
    """The experiment's ``events`` (a text log on both timelines) and its static ``info``
    and ``parameters`` markdown documents."""
    import rerun as rr

    if p.events:
        ns = np.round(np.array([e.time_s for e in p.events]) * 1e9).astype(np.int64)
        rec.send_columns(f"/{p.root}/events", indexes=[
            rr.TimeColumn(TIME_TIMELINE, duration=ns.astype("timedelta64[ns]")),
            rr.TimeColumn(SAMPLE_TIMELINE, sequence=[e.row for e in p.events])],
            columns=rr.TextLog.columns(text=[e.text for e in p.events],
                                       level=[e.level for e in p.events]))
    rec.log(f"/{p.root}/info", rr.TextDocument(p.info_md, media_type=rr.MediaType.MARKDOWN),
            static=True)
    rec.log(f"/{p.root}/parameters",
            rr.TextDocument(p.parameters_md, media_type=rr.MediaType.MARKDOWN), static=True)
