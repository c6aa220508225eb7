"""Per-file work on an existing Dask distributed cluster (``--scheduler ADDRESS``).

:class:`DaskWorkers` is the :class:`fswlog.parallel.Workers` backend that submits every
item to the scheduler at *address* and yields the results as they finish;
:func:`fswlog.parallel.map_files` puts them back in input order, so the outputs are the
same bytes as a serial run. The workers need fswlog installed and the paths of the inputs
and outputs (shared storage); nothing is sent from the client's working directory. A
relative path is resolved against the client's working directory where that folder exists
on the worker too.

A worker that dies mid-item (killed, out of memory, machine lost) loses no output: every
output is written to a temporary file and renamed at the end, and the scheduler runs the
item again on another worker (up to ``distributed.scheduler.allowed-failures`` times, 3
by default); after that the item is reported as a :class:`WorkerLost` error.

Needs the ``dask`` extra (``pip install 'fswlog[dask]'``): :mod:`distributed` is imported
when a cluster is first used.
"""

from __future__ import annotations

import os
import queue
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from types import TracebackType
from typing import Any, TypeVar

from .errors import FswlogError, ParameterError
from .mcap import pipeline

T = TypeVar("T")
R = TypeVar("R")

#: Environment variable with the default scheduler address of ``--scheduler``.
SCHEDULER_ENV = "FSWLOG_SCHEDULER"
#: Seconds to wait for the scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 10.0
#: Seconds the cluster may have no worker while items are unfinished before they are
#: reported (a nanny that cannot restart its worker leaves the items waiting forever).
NO_WORKER_TIMEOUT_S = 60.0
#: Seconds between two looks at the unfinished items (and at the workers).
POLL_S = 1.0
#: Seconds to wait for the client to close.
CLOSE_TIMEOUT_S = 30.0

_cwd_lock = threading.Lock()


class WorkerLost(FswlogError):
    """An item whose worker died on every attempt (no output of it was written)."""


def run_in(cwd: str, fn: Callable[[T], R], item: T) -> R:
    """``fn(item)`` with relative paths resolved against *cwd* (the client's working
    directory) if that folder exists here; otherwise where the worker runs. One item at
    a time per worker process changes its working directory (the lock). The mcap layer's
    threads are off on a worker (one single-threaded worker process per core)."""
    pipeline.set_threads(1)
    if not os.path.isdir(cwd) or os.path.realpath(cwd) == os.path.realpath(os.getcwd()):
        return fn(item)
    with _cwd_lock:
        before = os.getcwd()
        os.chdir(cwd)
        try:
            return fn(item)
        finally:
            os.chdir(before)


def _more(lost: list[int]) -> str:
    return f" (and {len(lost) - 1} more item(s))" if len(lost) > 1 else ""


def _describe(item: object) -> str:
    text = os.fspath(item) if isinstance(item, (str, os.PathLike)) else str(item)
    return text if len(text) <= 200 else text[:197] + "..."


class DaskWorkers:
    """The workers of the Dask cluster whose scheduler listens at *address*
    (``tcp://host:8786``; a bare ``host:port`` works too).

    Raises
    ------
    ParameterError
        The ``dask`` extra is not installed, or the scheduler does not answer within
        :data:`CONNECT_TIMEOUT_S`.
    """

    def __init__(self, address: str, *, timeout_s: float = CONNECT_TIMEOUT_S,
                 no_worker_timeout_s: float = NO_WORKER_TIMEOUT_S) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError("--scheduler needs Dask distributed: pip install "
                                 "'fswlog[dask]'") from None
        self.address = address
        self.no_worker_timeout_s = no_worker_timeout_s
        try:
            self.client: Any = Client(address, timeout=f"{timeout_s}s",
                                      set_as_default=False)
        except (OSError, TimeoutError) as err:
            raise ParameterError(f"cannot reach the Dask scheduler at {address}: "
                                 f"{err}") from None

    def n_workers(self) -> int:
        """Worker processes currently connected to the scheduler."""
        return len(self.client.scheduler_info().get("workers", {}))

    def completed(self, fn: Callable[[T], R],
                  items: Sequence[T]) -> Iterator[tuple[int, R]]:
        """Submit every item and yield ``(index, result)`` as they finish.

        Every wait is bounded: the unfinished items are looked at every :data:`POLL_S`;
        if the cluster has had no worker for :attr:`no_worker_timeout_s` while items
        are unfinished, they are reported (:class:`WorkerLost`) instead of waited for."""
        from distributed.scheduler import KilledWorker

        if not items:
            return
        cwd = os.getcwd()
        batch = uuid.uuid4().hex[:12]
        futures = [self.client.submit(run_in, cwd, fn, item, pure=False,
                                      key=f"fswlog-{batch}-{i}")
                   for i, item in enumerate(items)]
        index = {f.key: i for i, f in enumerate(futures)}
        lost: list[int] = []
        pending = set(futures)
        finished: queue.Queue[Any] = queue.Queue()
        for fut in futures:  # called in the client's thread as each one finishes
            fut.add_done_callback(finished.put)
        no_worker_since: float | None = None
        try:
            while pending:
                try:
                    fut = finished.get(timeout=POLL_S)
                except queue.Empty:
                    fut = None
                if fut is not None:
                    no_worker_since = None
                    if fut not in pending:
                        continue
                    pending.discard(fut)
                    i = index[fut.key]
                    try:
                        yield i, fut.result()
                    except KilledWorker:
                        lost.append(i)
                    continue
                if self.n_workers() > 0:
                    no_worker_since = None
                elif no_worker_since is None:
                    no_worker_since = time.monotonic()
                elif time.monotonic() - no_worker_since > self.no_worker_timeout_s:
                    lost += [index[f.key] for f in pending]
                    raise WorkerLost(
                        f"no Dask worker left for {self.no_worker_timeout_s:.0f} s: the "
                        "workers died on every attempt at this item or were lost"
                        + _more(lost) + "; nothing of it was written",
                        path=_describe(items[min(lost)]))
        finally:
            self.client.cancel(futures)
        if lost:
            raise WorkerLost("a Dask worker died on every attempt at this item"
                             + _more(lost) + "; nothing of it was written",
                             path=_describe(items[min(lost)]))

    def close(self) -> None:
        self.client.close(timeout=CLOSE_TIMEOUT_S)

    def __enter__(self) -> DaskWorkers:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


__all__ = ["SCHEDULER_ENV", "CONNECT_TIMEOUT_S", "NO_WORKER_TIMEOUT_S", "WorkerLost", "DaskWorkers",
           "run_in"]
