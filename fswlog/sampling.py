"""Checks and smoothing of sampled signals, shared by :mod:`fswlog.stats` and
:mod:`fswlog.phases`.

Every function takes plain arrays: times [s] that :func:`check_time` accepts (1-D,
finite, non-decreasing) and values of the same length. Index ranges follow
:mod:`fswlog.arrays` (half-open). Nothing here is a statistic that a report prints.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike

from .errors import InputError, ParameterError

#: A ``(start_s, end_s)`` window; a None end is the first / last sample. [s]
Window = tuple[float | None, float | None]


def check_time(time_s: ArrayLike, *, min_len: int = 1) -> np.ndarray:
    """Return *time_s* as a float array; raise InputError unless 1-D, finite, sorted."""
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1:
        raise InputError(f"time_s must be one-dimensional, got shape {t.shape}")
    if t.size < min_len:
        raise InputError(f"time_s has {t.size} samples, at least {min_len} needed")
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(f"time_s is not finite at sample {k}")
    if t.size > 1 and np.any(np.diff(t) < 0):
        k = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
        raise InputError(f"time_s decreases at sample {k}")
    return t


def as_float(x: ArrayLike, n: int, name: str, *, scalar_ok: bool = False) -> np.ndarray:
    """Return *x* as a float array of length *n* (a scalar is broadcast if allowed)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 and scalar_ok:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{name} has shape {a.shape}, expected ({n},) like time_s")
    return a


def as_mask(x: ArrayLike, n: int, name: str) -> np.ndarray:
    """Return a flag signal as bool: true where finite and non-zero (NaN counts as 0)."""
    a = np.asarray(x)
    if a.shape != (n,):
        raise InputError(f"{name} has shape {a.shape}, expected ({n},) like time_s")
    if a.dtype == bool:
        return a
    a = a.astype(float)
    return np.isfinite(a) & (a != 0)


def window_mask(t: np.ndarray, window: Window | None) -> tuple[np.ndarray, float, float]:
    """Mask of ``start_s <= t <= end_s`` (both ends included) and the bounds used.

    ``None`` (or a ``None`` end) means the first or last sample time of the log.
    """
    if window is None:
        return np.ones(t.size, dtype=bool), float(t[0]), float(t[-1])
    try:
        start, end = window
    except (TypeError, ValueError) as err:
        raise ParameterError(f"window must be (start_s, end_s), got {window!r}") from err
    start = float(t[0]) if start is None else float(start)
    end = float(t[-1]) if end is None else float(end)
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ParameterError(f"window must be finite, got ({start}, {end})")
    if end < start:
        raise ParameterError(f"window end {end:g} s is before its start {start:g} s")
    return (t >= start) & (t <= end), start, end


def median_period(t: np.ndarray) -> float:
    """Median sample period [s] (NaN for fewer than two samples)."""
    if t.size < 2:
        return math.nan
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else math.nan


def fill_nan(v: np.ndarray) -> np.ndarray:
    """Bridge NaNs by linear interpolation over the index; hold the end values."""
    ok = np.isfinite(v)
    if ok.all() or not ok.any():
        return v.copy()
    idx = np.arange(v.size)
    return np.interp(idx, idx[ok], v[ok])


def hold_fill(v: np.ndarray) -> np.ndarray:
    """Zero-order hold over NaNs (a leading NaN run takes the first finite value)."""
    ok = np.isfinite(v)
    if ok.all() or not ok.any():
        return v.copy()
    idx = np.where(ok, np.arange(v.size), 0)
    np.maximum.accumulate(idx, out=idx)
    out = v[idx]
    out[: int(np.argmax(ok))] = v[int(np.argmax(ok))]
    return out


def binned_median(
    t: np.ndarray, x: np.ndarray, resolution_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Median of the finite samples of *x* in time bins of width *resolution_s*.

    Bin ``j`` holds ``t0 + j·res <= t < t0 + (j+1)·res``. Returns the left bin edges [s]
    and the bin medians (NaN for an empty bin).
    """
    t0 = float(t[0])
    nb = int(math.floor((float(t[-1]) - t0) / resolution_s + 1e-9)) + 1
    b = np.floor((t - t0) / resolution_s + 1e-9).astype(np.int64)
    np.clip(b, 0, nb - 1, out=b)
    ok = np.isfinite(x)
    out = np.full(nb, np.nan)
    counts = np.bincount(b, minlength=nb)
    k = int(counts[0]) if nb else 0
    if k and ok.all() and nb > 1 and np.all(counts[:-1] == k):
        # uniform sampling, no gaps: equal bins, a partition-based median per row
        # (the same value as the sort below: the mean of the two middle samples)
        m = k * (nb - 1)
        out[:-1] = np.median(x[:m].reshape(nb - 1, k), axis=1)
        out[-1] = np.median(x[m:])
        return t0 + resolution_s * np.arange(nb), out
    rows, med = sorted_bin_medians(b[ok], x[ok], nb)
    out[rows] = med
    return t0 + resolution_s * np.arange(nb), out


def sorted_bin_medians(b: np.ndarray, v: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """The bins ``0 ≤ b < nb`` that hold a sample of the finite values *v*, and each one's
    median (the mean of the two middle samples for an even count), by one sort of
    (bin, value). Returns (bin indices, medians)."""
    if not v.size:
        return np.empty(0, dtype=np.int64), np.empty(0)
    order = np.lexsort((v, b))
    vs = v[order]
    counts = np.bincount(b, minlength=nb)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    have = counts > 0
    lo = starts[have] + (counts[have] - 1) // 2
    hi = starts[have] + counts[have] // 2
    return np.flatnonzero(have), 0.5 * (vs[lo] + vs[hi])


def moving_median(v: np.ndarray, width: int, *, chunk: int = 8192) -> np.ndarray:
    """Centred moving median over *width* samples (made odd); edges padded by reflection
    (so a spike in the first or last sample is not repeated into the padding)."""
    width = max(1, int(width))
    if width % 2 == 0:
        width += 1
    if width == 1 or v.size == 0:
        return v.copy()
    h = width // 2
    p = np.pad(v, h, mode="reflect" if v.size > 1 else "edge")
    out = np.empty_like(v)
    view = sliding_window_view(p, width)
    for s in range(0, v.size, chunk):
        out[s:s + chunk] = np.median(view[s:s + chunk], axis=1)
    return out


def smooth_on_grid(
    t: np.ndarray, x: np.ndarray, resolution_s: float, smooth_s: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Binned median, NaN bins bridged, then a centred moving median of *smooth_s*.

    The bin width is ``max(resolution_s, median sample period)``. Returns the left bin
    edges [s], the smoothed values and the bin width [s].
    """
    dt = median_period(t)
    res = max(resolution_s, dt) if math.isfinite(dt) else resolution_s
    edges, g = binned_median(t, x, res)
    g = fill_nan(g)
    return edges, moving_median(g, int(round(smooth_s / res))), res


def hysteresis(x: np.ndarray, high: float, low: float) -> np.ndarray:
    """Two-threshold switch: on where ``x >= high``, off where ``x < low``, else hold.

    The switch starts off; NaN holds the state.
    """
    ev = np.where(x >= high, 1, np.where(x < low, 0, -1))
    idx = np.where(ev >= 0, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    state = ev[idx]
    return state == 1


class StepHistogram:
    """The time steps of a log as distinct values and counts: their median (as
    ``np.median(np.diff(t))``) in memory that grows with the distinct steps only."""

    def __init__(self) -> None:
        self.parts: list[tuple[np.ndarray, np.ndarray]] = []
        self.n = 0

    def add(self, d: np.ndarray) -> None:
        if not d.size:
            return
        v, c = np.unique(d, return_counts=True)
        self.parts.append((v, c))
        self.n += int(d.size)
        if len(self.parts) > 64:
            self.parts = [self._merged()]

    def _merged(self) -> tuple[np.ndarray, np.ndarray]:
        v = np.concatenate([p[0] for p in self.parts])
        c = np.concatenate([p[1] for p in self.parts])
        u, inv = np.unique(v, return_inverse=True)
        return u, np.bincount(inv, weights=c, minlength=u.size).astype(np.int64)

    def median(self) -> float:
        """The median step [s] (NaN without a step)."""
        if not self.n:
            return math.nan
        v, c = self._merged()
        cum = np.cumsum(c)
        lo = v[int(np.searchsorted(cum, (self.n - 1) // 2, side="right"))]
        hi = v[int(np.searchsorted(cum, self.n // 2, side="right"))]
        return float(np.median(np.array([lo, hi])))


__all__ = [
    "StepHistogram",
    "Window",
    "check_time",
    "as_float",
    "as_mask",
    "window_mask",
    "median_period",
    "fill_nan",
    "hold_fill",
    "binned_median",
    "sorted_bin_medians",
    "moving_median",
    "smooth_on_grid",
    "hysteresis",
]
