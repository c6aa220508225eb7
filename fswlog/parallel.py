"""Run per-file work on all cores: a process pool sized to the machine, results in input
order (so a parallel run gives the same output as a serial one).

:func:`map_files` is the one fan-out of fswlog (report, campaign); its progress callback
has the one signature :data:`Progress` that the command line's progress bar takes.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: ``progress(done, total, name)``: called as each item finishes (in completion order);
#: *done* counts the finished items, *name* names the one that just finished.
Progress = Callable[[int, int, str], None]


def resolve_jobs(jobs: int | None, n_items: int) -> int:
    """Worker count: *jobs* (0 or None: one per core), never more than the items."""
    if jobs is None or jobs <= 0:
        jobs = os.cpu_count() or 1
    return max(1, min(int(jobs), n_items))


def _completed(fn: Callable[[T], R], items: Sequence[T],
               workers: int) -> Iterator[tuple[int, R]]:
    """``(index, fn(item))`` in completion order, on *workers* processes (1: in this
    process, in input order)."""
    if workers <= 1:
        for i, item in enumerate(items):
            yield i, fn(item)
        return
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futures = {ex.submit(fn, item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def _path_name(item: object) -> str:
    return os.fspath(item) if isinstance(item, (str, os.PathLike)) else str(item)


def map_files(fn: Callable[[T], R], items: Sequence[T], jobs: int | None = None,
              progress: Progress | None = None, *,
              name: Callable[[T, R], str] | None = None,
              on_result: Callable[[T, R], None] | None = None) -> list[R]:
    """``[fn(x) for x in items]``, on a process pool when more than one worker is asked
    for (*jobs*; 0 or None = one per core).

    *fn* must be a module-level function (or a ``functools.partial`` of one) with
    picklable arguments and results. As each item finishes, ``progress(done, total,
    name)`` is called (see :data:`Progress`), then ``on_result(item, result)``. *name*
    gives the progress text of a finished item from the item and its result (default:
    the item as a path). With one worker the items run in input order, so *done* is
    then the item's position.
    """
    results: dict[int, R] = {}
    label = name or (lambda item, _r: _path_name(item))
    for done, (i, r) in enumerate(_completed(fn, items, resolve_jobs(jobs, len(items))), 1):
        results[i] = r
        if progress is not None:
            progress(done, len(items), label(items[i], r))
        if on_result is not None:
            on_result(items[i], r)
    return [results[i] for i in range(len(items))]


def map_ordered(fn: Callable[[T], R], items: Sequence[T], *, jobs: int | None = None,
                on_done: Callable[[int, R], object] | None = None) -> list[R]:
    """The older form of :func:`map_files` (``on_done(index, result)`` as each item
    finishes), kept for :mod:`fswlog.replay` and :mod:`fswlog.view` until they move to
    :func:`map_files`."""
    results: dict[int, R] = {}
    for i, r in _completed(fn, items, resolve_jobs(jobs, len(items))):
        results[i] = r
        if on_done is not None:
            on_done(i, r)
    return [results[i] for i in range(len(items))]


__all__ = ["Progress", "resolve_jobs", "map_files", "map_ordered"]
