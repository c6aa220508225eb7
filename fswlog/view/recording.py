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
from typing import TYPE_CHECKING

from ..dataset import WeldLog
from ..errors import InputError
from ..progress import Task
from ..progress import task as progress_task
from .compare import CompareSpec
from .detail import DEFAULT_DETAIL, Detail
from .layout import blueprint
from .paths import APPLICATION_ID
from .preparation import prepare
from .records import PreparedLog
from .send import SEND_ROWS as SEND_ROWS
from .send import Clocks, send_documents
from .send import send_series as _send_series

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


def log_prepared(rec: rr.RecordingStream, p: PreparedLog,
                 bar: Task | None = None) -> PreparedLog:
    """Send one prepared weld to *rec*: series, styles, events, documents; *bar* counts
    the samples sent. Returns *p* as it was sent: a long MCAP log planned for streaming
    (``p.plan``, :mod:`fswlog.view.streamed`) is read and sent here, block by block."""

    if p.plan is not None:
        return p.plan.send(rec, p, bar)
    clocks = Clocks()
    for s in p.series:
        _send_series(rec, p.root, s, clocks)
        if bar is not None:
            bar.update(len(s.values))
    send_documents(rec, p)
    return p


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
        prepared = [log_prepared(rec, p, bar) for p in prepared]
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
