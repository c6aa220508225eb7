"""Outputs written atomically: a temporary file beside the target, renamed over it on
success and removed on any error, so a failed command leaves nothing behind. Every
writer (MCAP, CSV, Parquet, PNG, .rrd) goes through :func:`atomic_path`."""

from __future__ import annotations

import contextlib
import os
import uuid
from types import TracebackType
from typing import IO

from .errors import FswlogError, OutputExistsError


def check_output(path: str | os.PathLike[str], *, force: bool = False) -> str:
    """The output path, if it may be written: not a directory, not an existing file
    (unless *force*), in a folder that exists. Otherwise OutputExistsError."""
    p = os.fspath(path)
    if os.path.isdir(p):
        raise OutputExistsError("is a directory", path=p)
    if os.path.exists(p) and not force:
        raise OutputExistsError("exists; use --force to overwrite it", path=p)
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d):
        raise OutputExistsError(f"output folder {d} does not exist", path=p)
    return p


class AtomicPath:
    """A temporary path beside *path* to write to (the context's value); on success it
    is renamed over *path*, on any error or after :meth:`discard` it is removed
    (nothing is left behind). Refuses an existing *path* unless *force*
    (:func:`check_output`). An OSError while writing (disk full, read-only folder)
    becomes one :class:`~fswlog.errors.FswlogError` naming *path*. The temporary file
    gets the usual permissions of the umask."""

    def __init__(self, path: str | os.PathLike[str], *, force: bool = False,
                 what: str = "") -> None:
        self._target = path
        self._force = force
        self._what = what
        self._discarded = False
        self.path = ""
        self.tmp = ""

    def __enter__(self) -> str:
        self.path = check_output(self._target, force=self._force)
        self.tmp = os.path.join(os.path.dirname(os.path.abspath(self.path)),
                                f".fswlog-{uuid.uuid4().hex}.part")
        return self.tmp

    def discard(self) -> None:
        """Write nothing: the temporary file is removed at the end of the context."""
        self._discarded = True

    def __exit__(self, typ: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if typ is None and not self._discarded:
            if not os.path.exists(self.tmp):
                raise FswlogError(f"nothing was written{self._what}", path=self.path)
            try:
                os.replace(self.tmp, self.path)
                return
            except OSError as err:
                typ, exc = type(err), err
        with contextlib.suppress(OSError):
            os.unlink(self.tmp)
        if isinstance(exc, OSError):
            raise FswlogError(f"cannot write{self._what}: {exc.strerror or exc}",
                              path=self.path) from exc


class AtomicOutput:
    """:class:`AtomicPath` with the temporary file opened for writing (binary) as the
    context's value."""

    def __init__(self, path: str | os.PathLike[str], *, force: bool = False) -> None:
        self._path = AtomicPath(path, force=force)
        self._file: IO[bytes] | None = None

    def __enter__(self) -> IO[bytes]:
        tmp = self._path.__enter__()
        try:
            self._file = open(tmp, "xb")
        except BaseException as err:
            self._path.__exit__(type(err), err, err.__traceback__)
            raise
        return self._file

    def discard(self) -> None:
        """Write nothing: the temporary file is removed at the end of the context."""
        self._path.discard()

    def __exit__(self, typ: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        assert self._file is not None
        try:
            self._file.close()
        except OSError as err:
            if typ is None:
                typ, exc, tb = type(err), err, err.__traceback__
        self._path.__exit__(typ, exc, tb)


def atomic_path(path: str | os.PathLike[str], *, force: bool = False,
                what: str = "") -> AtomicPath:
    """A context giving a temporary path that becomes *path* on success
    (:class:`AtomicPath`)."""
    return AtomicPath(path, force=force, what=what)


def atomic_output(path: str | os.PathLike[str], *, force: bool = False) -> AtomicOutput:
    """A context giving a temporary file open for writing that becomes *path* on
    success, and is deleted on any error (:class:`AtomicOutput`). Refuses an existing
    *path* unless *force*."""
    return AtomicOutput(path, force=force)


__all__ = ["check_output", "atomic_path", "atomic_output", "AtomicPath", "AtomicOutput"]
