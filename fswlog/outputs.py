"""Outputs written atomically: a temporary file beside the target, renamed over it on
success and removed on any error, so a failed command leaves nothing behind. Every
writer (MCAP, CSV, Parquet, PNG, .rrd) goes through :func:`atomic_path`.

Without ``--force`` the output is created exclusively (a hard link that fails when the
name exists), so of two writers racing for one new name exactly one wins. No output
ever replaces one of the command's inputs (:func:`check_not_input`, by
``os.path.samefile``, so also through symbolic and hard links). Temporary files are
named ``.fswlog-<pid>-<hex>.part``; one left behind by a process that was killed
(SIGKILL, power loss) is removed by the next write into the same folder once it is
older than the running process and its process is gone.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import time
import uuid
from collections.abc import Iterable
from types import TracebackType
from typing import IO

from .errors import FswlogError, InputError, OutputExistsError

_STARTED = time.time()  # this process's start, as far as stale temporary files go
_PART = re.compile(r"^\.fswlog-(?:(\d+)-)?[0-9a-f]{32}\.part$")

PathArg = str | os.PathLike[str]


def check_not_input(output: PathArg | None, inputs: Iterable[PathArg | None]) -> None:
    """Refuse an output path that names one of the inputs (also through a symbolic or
    hard link), so not even ``--force`` can overwrite a command's input.

    Raises
    ------
    InputError
        If *output* is one of *inputs*.
    """
    if not output:
        return
    out = os.fspath(output)
    for src in inputs:
        if src is None:
            continue
        src = os.fspath(src)
        try:
            same = os.path.samefile(src, out)
        except OSError:  # one of them does not exist
            same = os.path.abspath(src) == os.path.abspath(out)
        if same:
            raise InputError(f"output would overwrite the input {src}", path=out)


def check_unique_outputs(planned: Iterable[tuple[PathArg, PathArg]]) -> None:
    """Refuse a run whose ``(input, output)`` pairs give two inputs the same output
    (``a.csv`` and ``a.csv.gz`` both → ``a.replay.mcap``), before any work.

    Raises
    ------
    InputError
        Naming the output and both inputs.
    """
    seen: dict[str, str] = {}
    for src, out in planned:
        key = os.path.normcase(os.path.abspath(os.fspath(out)))
        first = seen.setdefault(key, os.fspath(src))
        if first != os.fspath(src):
            raise InputError(f"{first} and {os.fspath(src)} would both write this output "
                             "(the same file stem); rename one of them", path=os.fspath(out))


def check_output(path: PathArg, *, force: bool = False,
                 inputs: Iterable[PathArg | None] = ()) -> str:
    """The output path, if it may be written: none of *inputs*, not a directory, not an
    existing file or link, dangling or not (unless *force*), in a folder that exists.
    Otherwise InputError or OutputExistsError."""
    p = os.fspath(path)
    check_not_input(p, inputs)
    if os.path.isdir(p):
        raise OutputExistsError("is a directory", path=p)
    if os.path.lexists(p) and not force:
        raise OutputExistsError("exists; use --force to overwrite it", path=p)
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d):
        raise OutputExistsError(f"output folder {d} does not exist", path=p)
    return p


def check_writable(path: PathArg, *, min_free_bytes: int = 0) -> None:
    """Refuse an output whose folder cannot be written (a temporary file is created there
    and removed at once) or has less than *min_free_bytes* free: for writers that cannot
    stop cleanly once writing (the Rerun SDK blocks on a full disk).

    Raises
    ------
    FswlogError
        Naming *path* and the folder.
    """
    p = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(p))
    probe = os.path.join(folder, f".fswlog-{os.getpid()}-{uuid.uuid4().hex}.part")
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        os.remove(probe)
    except OSError as err:
        raise FswlogError(f"cannot write in {folder}: {err.strerror or err}", path=p) from None
    free = shutil.disk_usage(folder).free
    if free < min_free_bytes:
        raise FswlogError(f"{free} bytes free in {folder}, less than the {min_free_bytes} "
                          "bytes of the inputs: free some space", path=p)


class AtomicPath:
    """A temporary path beside *path* to write to (the context's value); on success it
    is renamed over *path*, on any error or after :meth:`discard` it is removed
    (nothing is left behind). Refuses an existing *path* unless *force*
    (:func:`check_output`). An OSError while writing (disk full, read-only folder)
    becomes one :class:`~fswlog.errors.FswlogError` naming *path*. The temporary file
    gets the usual permissions of the umask."""

    def __init__(self, path: str | os.PathLike[str], *, force: bool = False,
                 what: str = "", inputs: Iterable[PathArg | None] = ()) -> None:
        self._target = path
        self._force = force
        self._inputs = list(inputs)
        self._what = what
        self._discarded = False
        self.path = ""
        self.tmp = ""

    def __enter__(self) -> str:
        self.path = check_output(self._target, force=self._force, inputs=self._inputs)
        folder = os.path.dirname(os.path.abspath(self.path))
        remove_stale_parts(folder)
        self.tmp = os.path.join(folder, f".fswlog-{os.getpid()}-{uuid.uuid4().hex}.part")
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
                self._publish()
                return
            except FileExistsError:
                typ, exc = OutputExistsError, OutputExistsError(
                    "exists (another process created it meanwhile); use --force to "
                    "overwrite it", path=self.path)
            except OSError as err:
                typ, exc = type(err), err
        with contextlib.suppress(OSError):
            os.unlink(self.tmp)
        if isinstance(exc, OutputExistsError):
            raise exc
        if isinstance(exc, OSError):
            raise FswlogError(f"cannot write{self._what}: {exc.strerror or exc}",
                              path=self.path) from exc

    def _publish(self) -> None:
        """Rename the temporary file into place; without *force* exclusively (a hard
        link fails if the name exists; FileExistsError), falling back to a checked
        rename on file systems without hard links."""
        if self._force:
            check_not_input(self.path, self._inputs)  # a link made meanwhile
            os.replace(self.tmp, self.path)
            return
        try:
            os.link(self.tmp, self.path)
        except FileExistsError:
            raise
        except OSError:
            if os.path.lexists(self.path):
                raise FileExistsError(self.path) from None
            os.replace(self.tmp, self.path)
            return
        os.unlink(self.tmp)


class AtomicOutput:
    """:class:`AtomicPath` with the temporary file opened for writing (binary) as the
    context's value."""

    def __init__(self, path: str | os.PathLike[str], *, force: bool = False,
                 inputs: Iterable[PathArg | None] = ()) -> None:
        self._path = AtomicPath(path, force=force, inputs=inputs)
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
                what: str = "", inputs: Iterable[PathArg | None] = ()) -> AtomicPath:
    """A context giving a temporary path that becomes *path* on success
    (:class:`AtomicPath`); *path* may not be one of *inputs*."""
    return AtomicPath(path, force=force, what=what, inputs=inputs)


def atomic_output(path: str | os.PathLike[str], *, force: bool = False,
                  inputs: Iterable[PathArg | None] = ()) -> AtomicOutput:
    """A context giving a temporary file open for writing that becomes *path* on
    success, and is deleted on any error (:class:`AtomicOutput`). Refuses an existing
    *path* unless *force*, and any of *inputs* always."""
    return AtomicOutput(path, force=force, inputs=inputs)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale_parts(folder: str) -> list[str]:
    """Remove the temporary files fswlog left in *folder* when it was killed: named
    ``.fswlog-<pid>-<hex>.part`` (or ``.fswlog-<hex>.part``, fswlog 0.1), last written
    before this process started, by a process that no longer runs. Returns their paths."""
    removed: list[str] = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _PART.match(name)
        if m is None or (m.group(1) is not None and int(m.group(1)) == os.getpid()):
            continue
        p = os.path.join(folder, name)
        try:
            if os.lstat(p).st_mtime >= _STARTED or (m.group(1) and _alive(int(m.group(1)))):
                continue
            os.unlink(p)
            removed.append(p)
        except OSError:
            continue
    return removed


__all__ = ["check_not_input", "check_output", "check_unique_outputs", "atomic_path",
           "atomic_output", "AtomicPath", "check_writable",
           "AtomicOutput", "remove_stale_parts"]
