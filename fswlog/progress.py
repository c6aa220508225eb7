"""Progress bars (tqdm) for long work, on a terminal only.

One module for every progress display of fswlog:

- :func:`task` — one long piece of work on one file (reading an MCAP file, parsing a
  CSV log, sending a recording), counted in its own unit (bytes, rows, series);
- :class:`FileBar` — the ``progress(done, total, name)`` callback of the multi-file
  commands (``--jobs``).

Bars are off until :func:`enable` switches them on (the command line does; a library
user may), and even then drawn only when stderr is a terminal and only in the main
process (a ``--jobs`` worker draws none: its parent's file bar is the one shown). When
they are off, :func:`task` costs one attribute check per update.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, TextIO

from .lazy import deferred

if TYPE_CHECKING:
    import tqdm as _tqdm
else:  # imported when the first bar is drawn (fswlog.lazy)
    _tqdm = deferred("tqdm")

_enabled = False

#: A :func:`task` bar appears only once its work has taken this long (short work shows
#: none). [s]
DELAY_S = 0.5


def enable(on: bool = True) -> None:
    """Switch the bars on (or off) for this process."""
    global _enabled
    _enabled = on


def shown(stream: TextIO | None = None) -> bool:
    """True when a bar is drawn: enabled, *stream* (stderr) a terminal, the main process."""
    s = sys.stderr if stream is None else stream
    return (_enabled and multiprocessing.parent_process() is None
            and bool(getattr(s, "isatty", lambda: False)()))


class Task:
    """A bar of one piece of work (:func:`task`); ``update(n)`` adds *n* units done."""

    __slots__ = ("_bar",)

    def __init__(self, bar: _tqdm.tqdm | None) -> None:
        self._bar = bar

    def update(self, n: float) -> None:
        if self._bar is not None and n:
            self._bar.update(n)


@contextmanager
def task(desc: str, total: float | None, unit: str = "B") -> Iterator[Task]:
    """A bar for one piece of work of *total* units (``B``: shown scaled, KB, MB, ...),
    drawn once the work has taken :data:`DELAY_S` and cleared at the end. A no-op
    :class:`Task` when bars are not :func:`shown`."""
    if not shown():
        yield Task(None)
        return
    bar = _tqdm.tqdm(total=total, desc=desc, unit=unit, unit_scale=unit == "B",
               unit_divisor=1024 if unit == "B" else 1000, leave=False, file=sys.stderr,
               dynamic_ncols=True, mininterval=0.2, delay=DELAY_S)
    try:
        yield Task(bar)
    finally:
        bar.close()


class FileBar:
    """``progress(done, total, name)`` for many files: a tqdm bar on a terminal, one line
    per file otherwise (``[2/5] name …``, for logs and CI); nothing for a single file."""

    def __init__(self, label: str = "", stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self._bar: _tqdm.tqdm | None = None

    def __call__(self, done: int, total: int, path: str) -> None:
        if total <= 1:
            return
        name = os.path.basename(str(path))
        if not self.stream.isatty():
            print(f"[{done}/{total}] {name} …", file=self.stream, flush=True)
            return
        if self._bar is None:
            self._bar = _tqdm.tqdm(total=total, desc=self.label or None, unit="file",
                             file=self.stream, dynamic_ncols=True)
        self._bar.set_postfix_str(name[:40], refresh=False)
        self._bar.update(done - self._bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


__all__ = ["enable", "shown", "task", "Task", "FileBar"]
