"""Prepared logs into one Rerun recording stream, with the default blueprint, no sink yet.

Every series goes to Rerun with ``send_columns`` (one call per entity and slice of
:data:`SEND_ROWS` samples, never a per-sample ``log``) on two timelines, ``weld_time`` (a
duration, ``round(time_s · 1e9)`` nanoseconds) and ``sample`` (the base-clock row); its
style, the experiment's ``info`` and ``parameters`` documents are static; ``events`` is a
text log on both timelines.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
import pyarrow as pa

from ..dataset import WeldLog
from ..errors import InputError
from ..progress import Task
from ..progress import task as progress_task
from .compare import CompareSpec
from .detail import DEFAULT_DETAIL, Detail
from .layout import blueprint
from .paths import APPLICATION_ID, SAMPLE_TIMELINE, TIME_TIMELINE
from .preparation import prepare
from .records import PreparedLog, Series

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr


def unique_root(p: PreparedLog, used: set[str]) -> PreparedLog:
    """*p* with ``_2``, ``_3`` ... appended to its root if that is in *used*; the root
    taken is added to *used*."""
    root, k = p.root, 2
    while root in used:
        root, k = f"{p.root}_{k}", k + 1
    used.add(root)
    return p if root == p.root else dataclasses.replace(p, root=root)


def _unique_roots(prepared: Sequence[PreparedLog]) -> list[PreparedLog]:
    """*prepared* with ``_2``, ``_3`` ... appended to a root already used."""
    used: set[str] = set()
    return [unique_root(p, used) for p in prepared]


def recording_name(prepared: Sequence[PreparedLog]) -> str:
    """The recording's name: ``fswlog view:`` and the experiments' titles."""
    return "fswlog view: " + ", ".join(p.title for p in prepared)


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


class _Clocks:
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


def _send_series(rec: rr.RecordingStream, root: str, s: Series,
                 clocks: _Clocks | None = None) -> None:
    """Send *s* under */root* with ``send_columns``, in slices of :data:`SEND_ROWS`
    samples (samples before the log's first row go on ``weld_time`` only), and its
    style."""
    import rerun as rr

    path = f"/{root}/{s.leaf}"
    if not len(s.values):
        return
    clocks = clocks or _Clocks()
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
    style: rr.SeriesPoints | rr.SeriesLines
    if s.kind == "points":
        style = rr.SeriesPoints(names=[s.name], colors=[s.colour], markers=["circle"],
                                marker_sizes=[2.5], visible_series=[s.visible])
    else:
        style = rr.SeriesLines(
            names=[s.name], colors=[s.colour], widths=[1.5], visible_series=[s.visible],
            interpolation_mode="StepAfter" if s.step else "Linear")
    rec.log(path, style, static=True)


def log_prepared(rec: rr.RecordingStream, p: PreparedLog, bar: Task | None = None) -> None:
    """Send one prepared weld to *rec*: series, styles, events, documents; *bar* counts
    the samples sent."""
    import rerun as rr

    clocks = _Clocks()
    for s in p.series:
        _send_series(rec, p.root, s, clocks)
        if bar is not None:
            bar.update(len(s.values))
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


def record(logs: Iterable[WeldLog | PreparedLog], *, compare: CompareSpec = None,
           overrides: Sequence[str] = (), mode: str | None = None, engine: str = "compiled",
           recording_id: str | None = None,
           send_blueprint: bool = True,
           detail: Detail = DEFAULT_DETAIL) -> tuple[rr.RecordingStream, list[PreparedLog]]:
    """:func:`build_recording`, also returning the prepared logs with the roots they
    were logged under.

    Raises
    ------
    InputError
        No log given, or as :func:`fswlog.view.preparation.prepare`.
    """
    import rerun as rr

    prepared = [x if isinstance(x, PreparedLog) else
                prepare(x, overrides=overrides, compare=compare, mode=mode, engine=engine,
                        detail=detail)
                for x in logs]
    if not prepared:
        raise InputError("no weld log to show")
    prepared = _unique_roots(prepared)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)
    rec.send_recording_name(recording_name(prepared))
    total = sum(len(s.values) for p in prepared for s in p.series)
    with progress_task("sending to Rerun", total, unit="sample") as bar:
        for p in prepared:
            log_prepared(rec, p, bar)
    if send_blueprint:
        rec.send_blueprint(blueprint(prepared), make_active=True, make_default=True)
    return rec, prepared


def build_recording(logs: Iterable[WeldLog | PreparedLog], *, compare: CompareSpec = None,
                    overrides: Sequence[str] = (), mode: str | None = None,
                    engine: str = "compiled", recording_id: str | None = None,
                    send_blueprint: bool = True,
                    detail: Detail = DEFAULT_DETAIL) -> rr.RecordingStream:
    """One Rerun recording of *logs*, with the default blueprint, and no sink yet.

    A :class:`WeldLog` is prepared here (:func:`~fswlog.view.preparation.prepare` with
    *compare*, *overrides*, *mode*, *detail*); a :class:`PreparedLog` is logged as it is. The
    stream buffers everything in memory until a sink is attached
    (:func:`~fswlog.view.sinks.write_rrd`, ``rec.spawn()``, ``rec.serve_grpc()``), which
    receives the buffer; nothing is shown or written before. Experiments with the same
    root get ``_2``, ``_3`` ... appended.
    """
    rec, _prepared = record(logs, compare=compare, overrides=overrides, mode=mode,
                            engine=engine, recording_id=recording_id,
                            send_blueprint=send_blueprint, detail=detail)
    return rec
