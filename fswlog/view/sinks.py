"""Where a recording goes: an ``.rrd`` file (:func:`save`, headless), a viewer started for
it (:func:`spawn`) or a gRPC server (:func:`serve`, optionally with the web viewer).

:func:`save` prepares the files on *jobs* workers (:func:`fswlog.parallel.map_files`)
and logs each into an :class:`RrdStream` as soon as it and the files before it are
ready, so Rerun encodes and writes the file while the other files are still prepared.
:func:`spawn` and :func:`serve` build one recording
(:func:`fswlog.view.recording.record`) and attach the sink, which receives the buffered
data.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Callable, Sequence
from functools import partial
from types import TracebackType
from typing import TYPE_CHECKING

from .. import params as params_mod
from ..errors import FswlogError, InputError
from ..io import load_mapping
from ..outputs import atomic_path, check_not_input, check_output, check_writable
from ..parallel import Jobs, map_files
from ..progress import task as progress_task
from .compare import variants
from .detail import DEFAULT_DETAIL, Detail
from .layout import blueprint, experiment_layout
from .paths import APPLICATION_ID
from .preparation import prepare_file
from .recording import log_prepared, record, recording_name, unique_root
from .records import PreparedLog

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr
    import rerun.blueprint as rrb

#: ``progress(done, total, name)``, called as each file is prepared.
Progress = Callable[[int, int, str], None]

PathLike = str | os.PathLike[str]


def write_rrd(rec: rr.RecordingStream, out: PathLike, *, force: bool = False) -> None:
    """Write *rec* (and its buffered data) to *out* and close it, so the ``.rrd`` footer
    is written. Atomic: a temporary file next to *out* is renamed over it at the end.

    Raises
    ------
    OutputExistsError
        *out* exists and not *force*, or its folder does not exist.
    FswlogError
        The file cannot be written (disk full, read-only folder).
    """
    # rerun creates the temporary file itself; it is renamed over *out* at the end
    with atomic_path(out, force=force) as tmp:
        rec.save(tmp)
        rec.flush()
        rec.disconnect()
        if not os.path.exists(tmp):
            raise FswlogError("Rerun wrote nothing: logging is disabled (environment "
                              "variable RERUN=off?)", path=os.fspath(out))


class RrdStream:
    """An ``.rrd`` file written while its welds arrive: :meth:`add` logs a prepared weld
    (experiments of the same root get ``_2``, ``_3`` ...) into a stream whose file sink
    is attached before the first weld, so Rerun encodes and writes as the welds come;
    leaving the ``with`` block sends the recording's name and the blueprint and closes
    the file. The same recording as :func:`~fswlog.view.recording.record` of the welds.
    Atomic: a temporary file beside *out* is renamed over it at the end, and removed on
    an error; no weld added, no file.

    Raises
    ------
    OutputExistsError
        *out* exists and not *force* (checked at once).
    FswlogError
        The folder cannot be written or has less than *min_free_bytes* free (checked at
        once: the Rerun SDK blocks on a full disk), the file cannot be written, or Rerun
        wrote nothing (logging disabled).
    """

    def __init__(self, out: PathLike, *, force: bool = False,
                 recording_id: str | None = None, min_free_bytes: int = 0) -> None:
        self.out = check_output(out, force=force)
        check_writable(self.out, min_free_bytes=min_free_bytes)
        self._force, self._recording_id = force, recording_id
        self._files = contextlib.ExitStack()
        self._rec: rr.RecordingStream | None = None
        self._tmp = ""
        self._roots: set[str] = set()
        #: the welds added, with the roots they were logged under
        self.prepared: list[PreparedLog] = []
        self._layouts: list[rrb.Container] = []  # each weld's, made as it arrives

    def add(self, p: PreparedLog) -> PreparedLog:
        """Log *p*; returns it with the root it was logged under."""
        import rerun as rr

        if self._rec is None:
            self._tmp = self._files.enter_context(atomic_path(self.out, force=self._force))
            self._rec = rr.RecordingStream(APPLICATION_ID, recording_id=self._recording_id)
            self._rec.set_log_time_enabled(False)
            self._rec.save(self._tmp)
        p = unique_root(p, self._roots)
        with progress_task(f"sending /{p.root} to Rerun", sum(len(s.values) for s in p.series),
                           unit="sample") as bar:
            p = log_prepared(self._rec, p, bar)  # a planned long log: as it was sent
        self._layouts.append(experiment_layout(p))  # now, not all at the end
        self.prepared.append(p)
        return p

    def _close(self) -> None:
        if self._rec is None:
            return
        self._rec.send_recording_name(recording_name(self.prepared))
        self._rec.send_blueprint(blueprint(self.prepared, self._layouts),
                                 make_active=True, make_default=True)
        self._rec.flush()
        self._rec.disconnect()
        if not os.path.exists(self._tmp):
            raise FswlogError("Rerun wrote nothing: logging is disabled (environment "
                              "variable RERUN=off?)", path=self.out)

    def __enter__(self) -> RrdStream:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if exc_type is None:
                self._close()
            elif self._rec is not None:
                self._rec.disconnect()
        except BaseException as err:
            self._files.__exit__(type(err), err, err.__traceback__)
            raise
        self._files.__exit__(exc_type, exc, tb)


def _prepare_files(paths: Sequence[PathLike], *, meta: str | None, overrides: Sequence[str],
                   compare: str | Sequence[str] | None, mode: str | None, engine: str,
                   jobs: Jobs, progress: Progress | None,
                   on_result: Callable[[PathLike, PreparedLog], object] | None = None,
                   mapping: str | None = None,
                   detail: Detail = DEFAULT_DETAIL) -> list[PreparedLog]:
    """:func:`~fswlog.view.preparation.prepare_file` of each path, on *jobs*
    (:data:`fswlog.parallel.Jobs`), in input order; *on_result* as each file and the
    ones before it are ready. Bad *compare*, *overrides* and *mapping* fail here,
    before any replay."""
    if not paths:
        raise InputError("no weld log to show")
    compared = variants(compare)
    if overrides:
        params_mod.with_overrides(params_mod.Experiment(), list(overrides))  # fail early
    if mapping:
        load_mapping(mapping)
    return map_files(partial(prepare_file, meta=meta, overrides=overrides, compare=compared,
                             mode=mode, engine=engine, mapping=mapping, detail=detail),
                     list(paths), jobs, progress, on_result=on_result)


def save(paths: Sequence[PathLike], out: PathLike, *, meta: str | None = None,
         overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
         mode: str | None = None, engine: str = "compiled", force: bool = False,
         recording_id: str | None = None, jobs: Jobs = 1,
         progress: Progress | None = None,
         mapping: str | None = None, detail: Detail = DEFAULT_DETAIL) -> list[PreparedLog]:
    """Prepare *paths* (on *jobs*: a worker count, 0 = one per core, or a running
    :class:`fswlog.parallel.Workers`), log them into one recording as they are ready
    (:class:`RrdStream`) and write it to *out* (``.rrd``), headless. Returns the
    prepared logs (with the roots they were logged under). A long log is recorded as
    *detail* says (:mod:`fswlog.view.detail`); ``PreparedLog.reduced`` says what was
    left out.

    Raises
    ------
    OutputExistsError
        *out* exists and not *force* (checked before the replays), or it is an input.
    FswlogError
        *out*'s folder cannot be written or has less free space than the inputs' size
        (checked before the replays).
    ParameterError, InputError
        As :func:`~fswlog.view.preparation.prepare`.
    """
    check_not_input(out, [*paths, meta])
    inputs = sum(os.path.getsize(p) for p in paths if os.path.isfile(p))
    with RrdStream(out, force=force, recording_id=recording_id,
                   min_free_bytes=inputs) as rrd:
        _prepare_files(paths, meta=meta, overrides=overrides, compare=compare, mode=mode,
                       engine=engine, jobs=jobs, progress=progress, mapping=mapping,
                       detail=detail, on_result=lambda _path, p: rrd.add(p))
    return rrd.prepared


def spawn(paths: Sequence[PathLike], *, meta: str | None = None,
          overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
          mode: str | None = None, engine: str = "compiled",
          port: int = 9876, mapping: str | None = None,
          detail: Detail = DEFAULT_DETAIL) -> list[PreparedLog]:
    """Prepare *paths* and show them in a Rerun viewer started for them on *port* (needs
    a screen); the data is sent and the stream closed, the viewer keeps running."""
    prepared = _prepare_files(paths, meta=meta, overrides=overrides, compare=compare,
                              mode=mode, engine=engine, jobs=1, progress=None,
                              mapping=mapping, detail=detail)
    rec, prepared = record(prepared)
    rec.spawn(port=port, connect=True)
    rec.flush()
    rec.disconnect()
    return prepared


def _port_free(port: int) -> None:
    """Refuse a port something already listens on (Rerun only logs that failure)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError as err:
            raise FswlogError(f"cannot serve on port {port}: {err.strerror or err}; "
                              "choose another with --port / --web-port") from err


def serve(paths: Sequence[PathLike], *, meta: str | None = None,
          overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
          mode: str | None = None, engine: str = "compiled", grpc_port: int | None = None,
          web: bool = False, web_port: int | None = None,
          open_browser: bool = False, mapping: str | None = None,
          detail: Detail = DEFAULT_DETAIL
          ) -> tuple[rr.RecordingStream, str, list[PreparedLog]]:
    """Prepare *paths* and serve the recording over gRPC (``rec.serve_grpc``, port
    *grpc_port*, default 9876); with *web* also host the web viewer
    (``rr.serve_web_viewer``, port *web_port*, default 9090) connected to it.

    Returns the stream, the server's URI (``rerun <URI>`` connects a viewer) and the
    prepared logs. The server lives as long as the stream: keep it, then
    ``rec.disconnect()``.

    Raises
    ------
    FswlogError
        A port is in use.
    """
    import rerun as rr

    _port_free(grpc_port or 9876)
    if web:
        _port_free(web_port or 9090)
    prepared = _prepare_files(paths, meta=meta, overrides=overrides, compare=compare,
                              mode=mode, engine=engine, jobs=1, progress=None,
                              mapping=mapping, detail=detail)
    rec, prepared = record(prepared)
    uri = rec.serve_grpc(grpc_port=grpc_port)
    if web:
        rr.serve_web_viewer(web_port=web_port, open_browser=open_browser, connect_to=uri)
    return rec, uri, prepared
