"""Small array helpers with one convention each, shared by the readers, the statistics
and the phase detection.

Index ranges are half-open everywhere: ``(start, stop)`` with *stop* exclusive, as in
Python slicing (``x[start:stop]`` is the run).
"""

from __future__ import annotations

import numpy as np


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in the 1-D boolean *mask* as ``(start, stop)`` index pairs,
    *stop* exclusive, in order."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0 or not m.any():
        return []
    d = np.diff(np.concatenate(([0], m.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """The longest run of True as ``(start, stop)`` (the first of equal ones), or None."""
    found = runs(mask)
    if not found:
        return None
    return max(found, key=lambda r: r[1] - r[0])


def run_containing(mask: np.ndarray, i: int) -> tuple[int, int] | None:
    """The run of True that contains index *i* as ``(start, stop)``, or None."""
    for a, b in runs(mask):
        if a <= i < b:
            return a, b
    return None

