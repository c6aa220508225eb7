"""Run per-file work on all cores: a process pool sized to the machine, results in input
order (so a parallel run gives the same output as a serial one)."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def resolve_jobs(jobs: int | None, n_items: int) -> int:
    """Worker count: *jobs* (0 or None: one per core), never more than the items."""
    if jobs is None or jobs <= 0:
        jobs = os.cpu_count() or 1
    return max(1, min(int(jobs), n_items))


def map_ordered(fn: Callable[[T], R], items: Sequence[T], *, jobs: int | None = None,
                on_done: Callable[[int, R], Any] | None = None) -> list[R]:
    """``[fn(x) for x in items]``, on a process pool when more than one worker is asked
    for. *fn* must be a module-level function with picklable arguments and results.
    *on_done(i, result)* is called as each item finishes (in completion order)."""
    n = len(items)
    workers = resolve_jobs(jobs, n)
    if workers <= 1:
        out = []
        for i, item in enumerate(items):
            r = fn(item)
            if on_done is not None:
                on_done(i, r)
            out.append(r)
        return out
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    results: list[Any] = [None] * n
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futures = {ex.submit(fn, item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_done is not None:
                on_done(i, results[i])
    return results
