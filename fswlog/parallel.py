"""Per-file work on all cores, or on a Dask cluster: one fan-out for every command.

:func:`map_files` is the one fan-out of fswlog (replay, report, campaign, sweep). It runs
``fn`` over the items on a :class:`Workers` backend and gives the results in input order,
so a parallel run writes the same bytes as a serial one. The backend is either

- a worker count (*jobs*): a process pool started for this one call, or
- a running :class:`Workers`, opened once with :func:`open_workers` and passed to many
  calls (a campaign's ingest, report and view stages share one pool; no second start).

:func:`open_workers` gives a :class:`SerialWorkers` (``jobs=1``), a :class:`LocalWorkers`
process pool, or with a scheduler address a :class:`fswlog.cluster.DaskWorkers` on an
existing Dask distributed cluster. A library caller needs nothing else::

    with open_workers(jobs=0, scheduler=None, warm=my_warm_up) as workers:
        a = map_files(step_a, files, workers, progress)
        b = map_files(step_b, a, workers, progress)

*fn* must be a module-level function (or a ``functools.partial`` of one) with picklable
arguments and results; each call should write its outputs atomically, so that a worker
lost mid-item leaves nothing half-written (the item is then run again or reported).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from types import TracebackType
from typing import Protocol, TypeVar

from .cluster import DaskWorkers
from .mcap import pipeline

T = TypeVar("T")
R = TypeVar("R")

#: ``progress(done, total, name)``: called as each item finishes (in completion order);
#: *done* counts the finished items, *name* names the one that just finished.
Progress = Callable[[int, int, str], None]


class Workers(Protocol):
    """Where :func:`map_files` runs its items. ``completed`` yields ``(index, result)``
    in completion order; ``close`` stops what the backend started."""

    def completed(self, fn: Callable[[T], R],
                  items: Sequence[T]) -> Iterator[tuple[int, R]]: ...

    def close(self) -> None: ...


#: What the ``jobs`` argument of the library's fan-out functions takes: a worker count
#: (0 or None: one per core; 1: serial, in this process) or a running :class:`Workers`.
Jobs = int | None | Workers


def resolve_jobs(jobs: int | None, n_items: int | None = None) -> int:
    """Worker count: *jobs* (0 or None: one per core), never more than *n_items*."""
    if jobs is None or jobs <= 0:
        jobs = os.cpu_count() or 1
    return max(1, int(jobs) if n_items is None else min(int(jobs), n_items))


class SerialWorkers:
    """Every item in this process, in input order."""

    def completed(self, fn: Callable[[T], R],
                  items: Sequence[T]) -> Iterator[tuple[int, R]]:
        for i, item in enumerate(items):
            yield i, fn(item)

    def close(self) -> None:
        pass

    def __enter__(self) -> SerialWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fork_context() -> mp.context.BaseContext | None:
    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None


def _worker_start(warm: Callable[[], None] | None) -> None:
    """A worker process's initializer: the mcap layer's threads off (each worker already
    has a core of its own; threads would only compete with the other workers), then
    *warm* if the workers were not forked from a warmed parent."""
    pipeline.set_threads(1)
    if warm is not None:
        warm()


class LocalWorkers:
    """A process pool of *n* workers on this machine, started on the first call with more
    than one item and reused by every later :func:`map_files` call until :meth:`close`
    (a lone item before that runs in this process).

    *warm* (a module-level function, no arguments) loads what every item needs (heavy
    imports, the compiled numba kernel from its cache). With the ``fork`` start method
    it runs once here, before the workers start, so they inherit it instead of each
    loading it again; otherwise it is each worker's initializer.
    """

    def __init__(self, n: int, *, warm: Callable[[], None] | None = None) -> None:
        self.n = max(1, int(n))
        self._warm = warm
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = _fork_context()
            if ctx is not None and self._warm is not None:
                self._warm()
            self._pool = ProcessPoolExecutor(
                max_workers=self.n, mp_context=ctx, initializer=_worker_start,
                initargs=(self._warm if ctx is None else None,))
        return self._pool

    def completed(self, fn: Callable[[T], R],
                  items: Sequence[T]) -> Iterator[tuple[int, R]]:
        if len(items) == 1 and self._pool is None:  # not worth starting the pool for
            yield 0, fn(items[0])
            return
        if not items:
            return
        ex = self._executor()
        futures: dict[Future[R], int] = {ex.submit(fn, item): i
                                         for i, item in enumerate(items)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> LocalWorkers:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def open_workers(jobs: int | None = 0, *, scheduler: str | None = None,
                 warm: Callable[[], None] | None = None,
                 ) -> SerialWorkers | LocalWorkers | DaskWorkers:
    """The backend for *jobs* workers (0 or None: one per core; 1: serial) or, with
    *scheduler* (a Dask scheduler address such as ``tcp://10.0.0.5:8786``), the workers
    of that cluster (*jobs* is then ignored). Use it as a context manager, or call
    ``close()``; *warm* is described at :class:`LocalWorkers` (Dask workers load what
    they need on their first item and keep it)."""
    if scheduler:
        return DaskWorkers(scheduler)
    n = resolve_jobs(jobs)
    return SerialWorkers() if n == 1 else LocalWorkers(n, warm=warm)


def _path_name(item: object) -> str:
    return os.fspath(item) if isinstance(item, (str, os.PathLike)) else str(item)


def map_files(fn: Callable[[T], R], items: Sequence[T], jobs: Jobs = None,
              progress: Progress | None = None, *,
              name: Callable[[T, R], str] | None = None,
              on_result: Callable[[T, R], object] | None = None) -> list[R]:
    """``[fn(x) for x in items]`` on *jobs* (see :data:`Jobs`; a count starts a pool for
    this call only, a :class:`Workers` is used and left open).

    As each item finishes, ``progress(done, total, name)`` is called (see
    :data:`Progress`); *name* gives the text of a finished item from the item and its
    result (default: the item as a path). ``on_result(item, result)`` is called in
    *input* order, as soon as an item and all before it have finished (streamed, so
    what it prints is the same with any number of workers).
    """
    items = list(items)
    label = name or (lambda item, _r: _path_name(item))
    results: dict[int, R] = {}
    streamed = 0

    def finished(done: int, i: int, r: R) -> None:
        nonlocal streamed
        results[i] = r
        if progress is not None:
            progress(done, len(items), label(items[i], r))
        while on_result is not None and streamed in results:
            on_result(items[streamed], results[streamed])
            streamed += 1

    return _run(fn, items, jobs, finished)


def _run(fn: Callable[[T], R], items: list[T], jobs: Jobs,
         finished: Callable[[int, int, R], object]) -> list[R]:
    """Run *items* on *jobs*; ``finished(done, index, result)`` in completion order."""
    if isinstance(jobs, int) or jobs is None:
        n = resolve_jobs(jobs, len(items))
        with SerialWorkers() if n == 1 else LocalWorkers(n) as own:
            return _run(fn, items, own, finished)
    results: dict[int, R] = {}
    for done, (i, r) in enumerate(jobs.completed(fn, items), 1):
        results[i] = r
        finished(done, i, r)
    return [results[i] for i in range(len(items))]


__all__ = ["Progress", "Workers", "Jobs", "SerialWorkers", "LocalWorkers", "DaskWorkers",
           "resolve_jobs", "open_workers", "map_files"]
