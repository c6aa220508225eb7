"""Where a recording goes: an ``.rrd`` file (:func:`save`, headless), a viewer started for
it (:func:`spawn`) or a gRPC server (:func:`serve`, optionally with the web viewer).

Each prepares the files first (on a process pool with *jobs*), then builds one recording
(:func:`fswlog.view.recording.record`) and attaches the sink, which receives the
buffered data.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING

from .. import params as params_mod
from ..errors import FswlogError, InputError
from ..io import load_mapping
from ..outputs import atomic_path, check_not_input, check_output
from ..parallel import map_ordered
from .compare import variants
from .detail import Detail
from .preparation import prepare_file
from .recording import record
from .records import PreparedLog

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr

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
        _close(rec, tmp, out)


def _close(rec: rr.RecordingStream, tmp: PathLike, out: PathLike) -> None:
    """Flush *rec* into its file sink *tmp* and close it (the footer is written)."""
    rec.flush()
    rec.disconnect()
    if not os.path.exists(tmp):
        raise FswlogError("Rerun wrote nothing: logging is disabled (environment "
                          "variable RERUN=off?)", path=os.fspath(out))


def _prepare_files(paths: Sequence[PathLike], *, meta: str | None, overrides: Sequence[str],
                   compare: str | Sequence[str] | None, mode: str | None, engine: str,
                   jobs: int | None, progress: Progress | None,
                   mapping: str | None = None,
                   detail: Detail = Detail()) -> list[PreparedLog]:
    """:func:`~fswlog.view.preparation.prepare_file` of each path, on *jobs* worker processes,
    in input order. Bad *compare*, *overrides* and *mapping* fail here, before any replay."""
    if not paths:
        raise InputError("no weld log to show")
    compared = variants(compare)
    if overrides:
        params_mod.with_overrides(params_mod.Experiment(), list(overrides))  # fail early
    if mapping:
        load_mapping(mapping)
    done = 0

    def finished(i: int, _result: PreparedLog) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, len(paths), str(paths[i]))

    return map_ordered(partial(prepare_file, meta=meta, overrides=overrides,
                               compare=compared, mode=mode, engine=engine, mapping=mapping,
                               detail=detail),
                       list(paths), jobs=jobs, on_done=finished)


def save(paths: Sequence[PathLike], out: PathLike, *, meta: str | None = None,
         overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
         mode: str | None = None, engine: str = "compiled", force: bool = False,
         recording_id: str | None = None, jobs: int | None = 1,
         progress: Progress | None = None, mapping: str | None = None,
         detail: Detail = Detail()) -> list[PreparedLog]:
    """Prepare *paths* (on *jobs* worker processes; 0 = one per core), build one
    recording and write it to *out* (``.rrd``), headless. Returns the prepared logs
    (with the roots they were logged under). A long log is recorded as *detail* says
    (:mod:`fswlog.view.detail`); ``PreparedLog.reduced`` says what was left out.

    Raises
    ------
    OutputExistsError
        *out* exists and not *force* (checked before the replays), or it is an input.
    ParameterError, InputError
        As :func:`~fswlog.view.preparation.prepare`.
    """
    check_not_input(out, [*paths, meta])
    check_output(out, force=force)  # before the replays, not after
    prepared = _prepare_files(paths, meta=meta, overrides=overrides, compare=compare,
                              mode=mode, engine=engine, jobs=jobs, progress=progress,
                              mapping=mapping, detail=detail)
    with atomic_path(out, force=force) as tmp:  # the data streams into the file
        rec, prepared = record(prepared, recording_id=recording_id,
                               sink=lambda r: r.save(tmp))
        _close(rec, tmp, out)
    return prepared


def spawn(paths: Sequence[PathLike], *, meta: str | None = None,
          overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
          mode: str | None = None, engine: str = "compiled",
          port: int = 9876, mapping: str | None = None,
          detail: Detail = Detail()) -> list[PreparedLog]:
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
          detail: Detail = Detail()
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
