"""How much of a long weld goes into a recording: the main signals at full rate, the rest
reduced, everything on request.

In **every** weld a step series (set points, flags: drawn as a staircase) keeps the
samples where its value changes, its first and its last one: drawn as a staircase, that is
the same line, and the ``sample`` timeline finds the same value in force at every row.

A **short** weld (at most :data:`SHORT_ROWS` base-clock rows: 10 minutes at 1 kHz) keeps
every sample of every other entity. In a longer one, by default,

- the main signals (:data:`MAIN_LEAVES`: T, T̂, T̂ − T, n, M_s, M̂_s, F_z, and their
  ``--compare`` variants) keep every sample;
- every other series becomes a min/max envelope: per bin of rows, the sample with the
  smallest and the one with the largest value (at their own times and rows), about
  :data:`ENVELOPE_BINS` bins per series.

:class:`Detail` asks for more: named signals at full rate (``--signals``), every sample
inside a time window (``--window A:B``), or everything (``--all``). :func:`reduce` applies
it to a prepared log's series and says what was left out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..signals import LOG_SIGNALS, REPLAY_SIGNALS
from .paths import TEMPERATURE_ERROR, entity_leaf
from .records import Series

#: A log of at most this many base-clock rows is short: every sample is recorded.
SHORT_ROWS = 600_000

#: Entity leaves recorded at full rate in a long log (the main views' measured and
#: replayed signals).
MAIN_LEAVES: frozenset[str] = frozenset({
    "temperature/measured", "temperature/twin", "temperature/error", "speed/actual",
    "torque/measured", "torque/model", "force/actual",
})

#: Bins of a min/max envelope (two samples each).
ENVELOPE_BINS = 4000

#: Canonical name → entity leaf of every signal a recording can hold.
LEAF_OF: dict[str, str] = {s.name: entity_leaf(s)
                           for s in (*LOG_SIGNALS[1:], *REPLAY_SIGNALS[1:], TEMPERATURE_ERROR)}


@dataclass(frozen=True, slots=True)
class Detail:
    """What to record at full rate beyond the defaults.

    Attributes
    ----------
    signals
        Entity leaves (``controller/sigma_hat``) recorded at full rate.
    window
        (start, end): every sample of every series in this time range is kept. [s]
    everything
        Record every sample of every series (``--all``).
    """

    signals: frozenset[str] = frozenset()
    window: tuple[float, float] | None = None
    everything: bool = False


#: The default: every sample of a short weld, the reduced set of a long one.
DEFAULT_DETAIL = Detail()


def parse_signals(names: Sequence[str]) -> frozenset[str]:
    """``--signals`` values (canonical names or entity leaves, comma-separated) as entity
    leaves.

    Raises
    ------
    ParameterError
        A name that is neither.
    """
    leaves = set(LEAF_OF.values())
    out: set[str] = set()
    for text in names:
        for name in filter(None, (x.strip() for x in text.split(","))):
            leaf = LEAF_OF.get(name, name)
            if leaf not in leaves:
                raise ParameterError(f"--signals {name!r}: not a signal; use a canonical name "
                                     "(l1_sigma_hat_rpm) or an entity (controller/sigma_hat)")
            out.add(leaf)
    return frozenset(out)


def parse_window(text: str) -> tuple[float, float]:
    """``--window A:B`` (seconds of ``weld_time``) as (A, B). [s]

    Raises
    ------
    ParameterError
        Not two numbers with A < B.
    """
    a, sep, b = text.partition(":")
    try:
        if not sep:
            raise ValueError
        lo, hi = float(a), float(b)
    except ValueError:
        raise ParameterError(f"--window {text!r}: expected START:END in seconds, e.g. "
                             "120:180") from None
    if not lo < hi:
        raise ParameterError(f"--window {text!r}: START must be before END")
    return lo, hi


def change_indices(values: np.ndarray) -> np.ndarray:
    """Indices where *values* differ from the sample before (NaN equal to NaN), with the
    first and the last sample: the samples a staircase is drawn through."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) <= 2:
        return np.arange(len(v))
    nan = np.isnan(v)
    changed = (v[1:] != v[:-1]) & ~(nan[1:] & nan[:-1])
    keep = np.flatnonzero(changed) + 1
    return np.unique(np.concatenate(([0], keep, [len(v) - 1])))


def envelope_indices(values: np.ndarray, bins: int = ENVELOPE_BINS) -> np.ndarray:
    """Per bin of ``ceil(len / bins)`` samples, the index of its smallest and of its
    largest finite value (a bin of NaN only keeps its first sample), with the first and
    the last sample; sorted."""
    v = np.asarray(values, dtype=np.float64)
    n = len(v)
    width = -(-n // bins) if n else 1
    if width <= 1:
        return np.arange(n)
    picked = np.concatenate((bin_extreme_indices(v, width), [0, n - 1]))
    return np.unique(picked[picked < n])


def bin_extreme_indices(v: np.ndarray, width: int) -> np.ndarray:
    """Per bin of *width* consecutive samples of *v* (the last one may be short), the
    index of its smallest and of its largest finite value (a bin of NaN only: its first
    sample); the bins' minima first, then their maxima, unsorted."""
    pad = -len(v) % width
    grid = np.concatenate((v, np.full(pad, np.nan))).reshape(-1, width)
    finite = np.isfinite(grid)
    any_finite = finite.any(axis=1)
    lo = np.where(finite, grid, np.inf).argmin(axis=1)
    hi = np.where(finite, grid, -np.inf).argmax(axis=1)
    base = np.arange(grid.shape[0]) * width
    return np.concatenate((base + np.where(any_finite, lo, 0), base + np.where(any_finite, hi, 0)))


def _main(s: Series) -> bool:
    """A main-view signal, or a ``--compare`` variant of one."""
    base = LEAF_OF.get(s.signal, s.leaf)
    return base in MAIN_LEAVES


def _take(s: Series, idx: np.ndarray) -> Series:
    return dataclasses.replace(s, time_s=s.time_s[idx], rows=s.rows[idx], values=s.values[idx])


def _window_rows(s: Series, idx: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    """*idx* with every sample of *s* inside *window* added."""
    if window is None:
        return idx
    lo, hi = window
    return np.union1d(idx, np.flatnonzero((s.time_s >= lo) & (s.time_s <= hi)))


def series_kind(s: Series, n_rows: int, detail: Detail = Detail(),
                n_values: int | None = None) -> str:
    """How :func:`reduce` records *s* (of a log of *n_rows* rows; *n_values* samples,
    default its own) under *detail*: ``full`` (every sample), ``step`` (its changes,
    first and last) or ``envelope`` (:func:`envelope_indices`)."""
    if detail.everything or s.leaf in detail.signals:
        return "full"
    if s.step:
        return "step"
    n = len(s.values) if n_values is None else n_values
    if n_rows > SHORT_ROWS and not _main(s) and n > 2 * ENVELOPE_BINS:
        return "envelope"
    return "full"


def reduction_notes(steps: Sequence[str], envelopes: Sequence[str],
                    window: tuple[float, float] | None) -> tuple[str, ...]:
    """The notes of a long log whose step series *steps* and enveloped series
    *envelopes* (entity leaves) were shortened; empty if none was."""
    notes = []
    where = (f" (every sample inside {window[0]:g}–{window[1]:g} s)"
             if window is not None else "")
    if steps:
        notes.append(f"step series recorded at their changes only (drawn the same){where}: "
                     + ", ".join(steps))
    if envelopes:
        notes.append(f"recorded as a min/max envelope of {ENVELOPE_BINS} bins{where}: "
                     + ", ".join(envelopes))
    if notes:
        notes.append(f"a log longer than {SHORT_ROWS} rows keeps every sample of the main "
                     "signals only; get the rest at full rate with --signals NAME[,NAME], "
                     "--window START:END or --all")
    return tuple(notes)


def with_y_samples(s: Series, time_s: np.ndarray, values: np.ndarray) -> Series:
    """*s* with the samples its view's y range is computed from (a long log: the min/max
    envelope of the whole series, :func:`envelope_indices`)."""
    return dataclasses.replace(s, y_time_s=time_s, y_values=values)


def _y_of_envelope(s: Series) -> Series:
    idx = envelope_indices(s.values, ENVELOPE_BINS)
    return with_y_samples(s, s.time_s[idx], s.values[idx])


def reduce_one(s: Series, n_rows: int, detail: Detail = Detail()) -> tuple[Series, bool]:
    """*s* as recorded under *detail* in a log of *n_rows* rows (:func:`series_kind`; in
    a long log with its envelope as y samples), and whether samples were left out."""
    kind = series_kind(s, n_rows, detail)
    ys = _y_of_envelope(s) if n_rows > SHORT_ROWS else s
    if kind == "full":
        return ys, False
    idx = (change_indices(s.values) if kind == "step"
           else envelope_indices(s.values, ENVELOPE_BINS))
    idx = _window_rows(s, idx, detail.window)
    if len(idx) == len(s.values):
        return ys, False
    return _take(ys, idx), True


def reduce(series: Sequence[Series], n_rows: int,
           detail: Detail = Detail()) -> tuple[tuple[Series, ...], tuple[str, ...]]:
    """*series* as recorded under *detail*, and one note per kind of reduction of a long
    log (empty for a short one: nothing drawn is left out, see :func:`steps_note`):
    ``detail.everything`` keeps everything; a step series keeps its changes (every log);
    a long log (> :data:`SHORT_ROWS` rows) also reduces the rest, see the module text.
    In a long log every series also carries the min/max envelope of all its samples
    (``Series.y_values``): the layout's y ranges are taken from it, as a streamed
    recording (:mod:`fswlog.view.streamed`) takes them."""
    out: list[Series] = []
    steps: list[str] = []
    envelopes: list[str] = []
    for s in series:
        kept, shortened = reduce_one(s, n_rows, detail)
        if shortened:
            (steps if s.step and series_kind(s, n_rows, detail) == "step"
             else envelopes).append(s.leaf)
        out.append(kept)
    if n_rows <= SHORT_ROWS:
        return tuple(out), ()
    return tuple(out), reduction_notes(steps, envelopes, detail.window)


def steps_note(series: Sequence[Series], kept: Sequence[Series]) -> str | None:
    """The ``info`` note of a short log whose step series :func:`reduce` recorded at their
    changes (None if none was shortened): nothing drawn is left out, ``--all`` records
    every sample."""
    shortened = [s.leaf for s, k in zip(series, kept, strict=True)
                 if s.step and len(k.values) < len(s.values)]
    if not shortened:
        return None
    return ("step series recorded at their changes, first and last sample (the staircase "
            "drawn is the same; every sample with --all): " + ", ".join(shortened))
