"""The threads of the mcap layer: how many there are (one switch for writer and reader),
a read-ahead of records, and a running CRC computed off the calling thread.

zstd, lz4, ``zlib.crc32`` and file reads release the GIL on large buffers, so a one-file
command uses both cores when chunks are compressed / decompressed and CRC-checked on
worker threads while the calling thread builds or decodes the next ones. Every result
is applied in file order, so the bytes written and the values read never depend on
thread timing; only the look-ahead (a few chunks) is held in memory.

In a campaign each file already has a worker process: there the threads only compete
with the other workers, so the pool's initializer calls ``set_threads(1)`` (or the
environment sets ``FSWLOG_MCAP_THREADS=1``).
"""

from __future__ import annotations

import os
import queue
import threading
import zlib
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Generic, TypeVar

#: Environment variable read when :func:`set_threads` was not called: the number of
#: mcap threads (``1``: none besides the calling thread; ``0`` or unset: one per core).
THREADS_ENV = "FSWLOG_MCAP_THREADS"

#: Files smaller than this are read without threads [bytes] (starting them costs more
#: than a few chunks take).
THREADED_MIN_FILE_BYTES = 4 << 20

#: Batches the read-ahead holds at most, and the bytes [bytes] and items that make a
#: batch (small records travel together, so a file of tiny records does not pay a
#: queue hand-over per record).
READ_AHEAD_BATCHES = 4
BATCH_BYTES = 1 << 20
BATCH_ITEMS = 4096

_threads: int | None = None


def set_threads(n: int | None) -> None:
    """Use *n* mcap threads from now on in this process: ``1`` turns the pipeline off
    (everything on the calling thread), ``0`` or None means one per core (the default,
    unless :data:`THREADS_ENV` says otherwise)."""
    global _threads
    if n is not None and int(n) < 0:
        raise ValueError(f"mcap threads must be >= 0, got {n}")
    _threads = None if n is None else int(n)


def threads() -> int:
    """The number of mcap worker threads (≥ 1; 1: the pipeline is off)."""
    n = _threads
    if n is None:
        raw = os.environ.get(THREADS_ENV, "").strip()
        try:
            n = int(raw) if raw else 0
        except ValueError:
            n = 0
    if n <= 0:
        n = os.cpu_count() or 1
    return max(1, n)


T = TypeVar("T")


class ReadAhead(Generic[T]):
    """Iterate *source* on a background thread, at most *depth* batches ahead of the
    consumer (file reads release the GIL: the next records are read while the current
    one is handled). A batch closes at :data:`BATCH_BYTES` of ``weight(item)`` or
    :data:`BATCH_ITEMS` items. Items come in the source's order; an exception of the
    source is raised where its item would have come. :meth:`close` (also on leaving a
    ``with``) stops the thread early; after it the source is not touched again."""

    _END = object()

    def __init__(self, source: Iterable[T], weight: Callable[[T], int] = lambda _i: 1,
                 depth: int = READ_AHEAD_BATCHES) -> None:
        self._source = source
        self._weight = weight
        self._q: queue.Queue[object] = queue.Queue(maxsize=max(1, depth))
        self._stop = threading.Event()
        self._done = False
        self._thread = threading.Thread(target=self._run, name="fswlog-mcap-readahead",
                                        daemon=True)
        self._thread.start()

    def _put(self, item: object) -> bool:
        while not self._stop.is_set():
            try:
                self._q.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        batch: list[T] = []
        size = 0
        try:
            for item in self._source:
                batch.append(item)
                size += self._weight(item)
                if size >= BATCH_BYTES or len(batch) >= BATCH_ITEMS:
                    if not self._put(batch):
                        return
                    batch, size = [], 0
        except BaseException as err:  # noqa: BLE001 - handed to the consumer
            if batch:
                self._put(batch)
            self._put(_Raised(err))
            return
        if batch:
            self._put(batch)
        self._put(self._END)

    def __iter__(self) -> Iterator[T]:
        while not self._done:
            got = self._q.get()
            if got is self._END:
                self._done = True
                self._thread.join()
                return
            if isinstance(got, _Raised):
                self._done = True
                self._thread.join()
                raise got.error
            yield from got  # type: ignore[misc]

    def close(self) -> None:
        """Stop reading ahead and wait for the thread (the source is left where the
        thread stopped)."""
        self._stop.set()
        self._done = True
        self._thread.join()

    def __enter__(self) -> ReadAhead[T]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Raised:
    __slots__ = ("error",)

    def __init__(self, error: BaseException) -> None:
        self.error = error


class RunningCrc:
    """A CRC-32 over a sequence of buffers, computed in order on one worker thread
    (:meth:`update` returns at once; :meth:`value` waits for the buffers so far). With
    *threaded* False it is computed on the calling thread: the same value either way.
    At most *depth* buffers wait (then :meth:`update` waits for the oldest)."""

    def __init__(self, crc: int = 0, *, threaded: bool = True, depth: int = 8) -> None:
        self._crc = crc
        self._pool = (ThreadPoolExecutor(1, thread_name_prefix="fswlog-mcap-crc")
                      if threaded else None)
        self._pending: list[Future[None]] = []
        self._depth = max(1, depth)
        self._batch: list[bytes | memoryview] = []  # small parts, handed over together
        self._batch_bytes = 0

    def _add(self, parts: tuple[bytes | memoryview, ...]) -> None:
        crc = self._crc
        for p in parts:
            crc = zlib.crc32(p, crc)
        self._crc = crc

    def update(self, *parts: bytes | memoryview) -> None:
        """Add *parts* (in order) to the CRC. The buffers must not change afterwards."""
        if self._pool is None:
            self._add(parts)
            return
        self._batch.extend(parts)
        self._batch_bytes += sum(len(p) for p in parts)
        if self._batch_bytes < BATCH_BYTES // 4:
            return
        self._pending.append(self._pool.submit(self._add, tuple(self._batch)))
        self._batch, self._batch_bytes = [], 0
        if len(self._pending) > self._depth:
            keep = len(self._pending) - self._depth
            for fut in self._pending[:keep]:
                fut.result()
            del self._pending[:keep]

    def value(self) -> int:
        """The CRC of every buffer added so far."""
        for fut in self._pending:
            fut.result()
        self._pending.clear()
        if self._batch:
            self._add(tuple(self._batch))
            self._batch, self._batch_bytes = [], 0
        return self._crc

    def close(self) -> None:
        """Wait for the thread and end it (the value stays readable)."""
        self.value()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


__all__ = ["BATCH_BYTES", "BATCH_ITEMS", "READ_AHEAD_BATCHES", "THREADED_MIN_FILE_BYTES",
           "THREADS_ENV", "ReadAhead", "RunningCrc", "set_threads", "threads"]
