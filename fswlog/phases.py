"""Weld phases: plunge, dwell, weld and retract, found from the logged signals.

The twin is valid only in the weld phase (paper §3; spec §8), so every error statistic is
taken over the window :func:`detect_phases` returns. The phases are found by the first
method whose signals the log has, in this order:

1. ``welding_speed`` — the welding speed v is logged and moves: the weld is the longest
   stretch where v is above a fraction of its robust maximum.
2. ``tool_position`` — the tool position along the path is logged and moves: the same,
   with the speed taken from the position's slope.
3. ``force_speed`` — no motion signal, but the axial force (and, if logged, the spindle
   speed): the force ramps up in the plunge and holds its plateau through dwell and weld;
   the weld is taken from ``settle_s`` after the plateau is reached to where the force
   leaves the plateau.
4. ``experiment`` — the experiment file's ``weld_start_s`` / ``weld_end_s``.
5. ``whole_log`` — nothing else: the whole log.

With the axial force logged, methods 1 and 2 also find the plunge (contact, force
rising), the dwell (force at its plateau, tool not yet moving) and the retract (after the
weld until the force has gone). All signals are reduced to bin medians and a centred
moving median before any threshold, and the on/off decisions use two thresholds
(hysteresis), so 1 kHz noise and NaN gaps do not split a phase. Every threshold is a
field of :class:`PhaseSettings`; ``docs/statistics.md`` lists them. Each method is one
function (``_by_motion``, ``_by_force``, ``_by_experiment``); :func:`detect_phases` tries
them in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import longest_run, run_containing
from .errors import ParameterError, warn
from .sampling import (
    as_float,
    binned_median,
    check_time,
    fill_nan,
    hysteresis,
    median_period,
    moving_median,
    sorted_bin_medians,
)

#: Values of :attr:`Phases.method`, in the order they are tried.
METHODS = ("welding_speed", "tool_position", "force_speed", "experiment", "whole_log")

_METHOD_TEXT = {
    "welding_speed": "by welding speed",
    "tool_position": "by tool position",
    "force_speed": "by axial force and spindle speed",
    "experiment": "from the experiment file",
    "whole_log": "whole log (no phase signal)",
}

Interval = tuple[float, float]


@dataclass(frozen=True)
class Phases:
    """The phases of one weld, as ``(start_s, end_s)`` intervals [s] or None.

    Attributes
    ----------
    plunge
        Tool in contact, axial force rising to its plateau. [s]
    dwell
        Force at its plateau, tool not yet moving along the path. [s]
    weld
        The weld phase the twin is evaluated over; always set. [s]
    retract
        After the weld until the force has gone. [s]
    method
        How the weld was found, one of :data:`METHODS`.
    """

    plunge: Interval | None
    dwell: Interval | None
    weld: Interval
    retract: Interval | None
    method: str

    def describe(self) -> str:
        """One line, e.g. ``weld 15.00–85.00 s by welding speed; plunge 2.80–9.20 s``."""

        def fmt(iv: Interval) -> str:
            return f"{iv[0]:.2f}–{iv[1]:.2f} s"

        text = f"weld {fmt(self.weld)} {_METHOD_TEXT[self.method]}"
        others = [f"{name} {fmt(iv)}" for name, iv in
                  (("plunge", self.plunge), ("dwell", self.dwell), ("retract", self.retract))
                  if iv is not None]
        return "; ".join([text] + others)

    def as_dict(self) -> dict[str, Any]:
        """``{"plunge_start_s": .., "plunge_end_s": .., ..., "method": ..}`` (None if absent)."""
        d: dict[str, Any] = {}
        for name in ("plunge", "dwell", "weld", "retract"):
            iv = getattr(self, name)
            d[f"{name}_start_s"] = None if iv is None else iv[0]
            d[f"{name}_end_s"] = None if iv is None else iv[1]
        d["method"] = self.method
        return d


@dataclass(frozen=True, slots=True)
class PhaseSettings:
    """The thresholds of :func:`detect_phases` (``docs/statistics.md`` §1).

    Attributes
    ----------
    resolution_s
        Bin width of the detection grid (raised to the sample period). [s]
    smooth_s
        Width of the moving median (and of the position slope). [s]
    speed_on_fraction, speed_off_fraction
        Hysteresis thresholds of "moving", as fractions of v_max. [1]
    min_speed_mm_min
        Smallest v_max that counts as motion. [mm/min]
    contact_fraction
        Force threshold of tool contact, fraction of F_p. [1]
    plateau_on_fraction, plateau_off_fraction
        Hysteresis thresholds of "force at plateau", fractions of F_p. [1]
    min_force_n
        Smallest robust maximum force that counts as a weld. [N]
    spindle_on_rpm
        Smallest spindle speed that counts as turning. [1/min]
    settle_s
        ``force_speed`` only: dwell assumed after the force plateau is reached, before
        the weld phase begins. [s]

    Raises
    ------
    ParameterError
        Fractions out of order or out of (0, 1], a bin width ≤ 0 or a negative time.
    """

    resolution_s: float = 0.05
    smooth_s: float = 0.5
    speed_on_fraction: float = 0.5
    speed_off_fraction: float = 0.25
    min_speed_mm_min: float = 10.0
    contact_fraction: float = 0.1
    plateau_on_fraction: float = 0.9
    plateau_off_fraction: float = 0.8
    min_force_n: float = 100.0
    spindle_on_rpm: float = 100.0
    settle_s: float = 5.0

    def __post_init__(self) -> None:
        if not (0 < self.speed_off_fraction <= self.speed_on_fraction <= 1):
            raise ParameterError("need 0 < speed_off_fraction ≤ speed_on_fraction ≤ 1")
        if not (0 < self.contact_fraction < self.plateau_off_fraction
                <= self.plateau_on_fraction <= 1):
            raise ParameterError(
                "need 0 < contact_fraction < plateau_off_fraction ≤ plateau_on_fraction ≤ 1")
        if not (self.resolution_s > 0 and self.smooth_s >= 0 and self.settle_s >= 0):
            raise ParameterError("resolution_s must be > 0, smooth_s and settle_s ≥ 0")


def _logged(x: ArrayLike | None, n: int, name: str) -> np.ndarray | None:
    """The signal as a float array, or None if absent or never finite."""
    if x is None:
        return None
    a = as_float(x, n, name)
    return a if np.isfinite(a).any() else None


#: The signals phase detection reads, in the keyword order of :func:`detect_phases`.
PHASE_SIGNALS = ("welding_speed_mm_min", "tool_position_mm", "axial_force_n",
                 "spindle_speed_rpm")


def grid_resolution(median_period_s: float, resolution_s: float) -> float:
    """Bin width of the detection grid: ``resolution_s``, raised to the median sample
    period (:func:`fswlog.sampling.smooth_on_grid`'s rule). [s]"""
    dt = median_period_s
    return max(resolution_s, dt) if math.isfinite(dt) else resolution_s


@dataclass(frozen=True)
class PhaseBins:
    """What :func:`detect_phases` reads of a log: its first and last sample time [s],
    the bin width [s] and, per signal of :data:`PHASE_SIGNALS` that has a finite
    sample, its bin medians (:func:`fswlog.sampling.binned_median`; NaN for an empty
    bin). :func:`detect_phases_binned` finds the phases from it, so a long log can be
    reduced block by block (:class:`PhaseBinner`) without holding its columns."""

    t_first: float
    t_last: float
    res: float
    medians: dict[str, np.ndarray]


class _Grid:
    """Signals on a common uniform grid of bin medians, smoothed."""

    def __init__(self, bins: PhaseBins, smooth_s: float) -> None:
        self.bins = bins
        self.smooth_s = smooth_s
        self.t_first = bins.t_first
        self.t_last = bins.t_last
        self.res = bins.res

    def smooth(self, name: str) -> np.ndarray:
        """Bin medians of *name*, NaN bins bridged, then the centred moving median."""
        g = fill_nan(self.bins.medians[name])
        return moving_median(g, int(round(self.smooth_s / self.res)))

    def time(self, i: int) -> float:
        """Left edge of bin *i* (bin count = right edge of the last), clipped to the log."""
        return float(min(max(self.t_first + i * self.res, self.t_first), self.t_last))


@dataclass(frozen=True, slots=True)
class _Force:
    """The smoothed axial force on the grid and where the spindle turns (all rows if the
    spindle speed is not logged)."""

    force_n: np.ndarray
    turning: np.ndarray


def _motion_weld(
    speed: np.ndarray, on_fraction: float, off_fraction: float, min_speed: float
) -> tuple[int, int] | None:
    """Longest stretch of speed above ``on_fraction`` of its robust max (hysteresis)."""
    vmax = float(np.nanpercentile(speed, 99.0))
    if not (math.isfinite(vmax) and vmax >= min_speed):
        return None
    return longest_run(hysteresis(speed, on_fraction * vmax, off_fraction * vmax))


def _position_speed(grid: _Grid, smooth_s: float) -> np.ndarray:
    """|slope| of the smoothed tool position over ``smooth_s`` (centred difference), with
    the edges held. [mm/min]"""
    pos = grid.smooth("tool_position_mm")
    h = max(1, int(round(0.5 * smooth_s / grid.res)))
    speed = np.full(pos.size, np.nan)
    if pos.size > 2 * h:
        speed[h:-h] = np.abs(pos[2 * h:] - pos[:-2 * h]) / (2 * h * grid.res) * 60.0
        speed[:h] = speed[h]
        speed[-h:] = speed[-h - 1]
    return speed


def _force_around(grid: _Grid, force: _Force | None, i0: int, i1: int,
                  cfg: PhaseSettings) -> tuple[Interval | None, Interval | None,
                                               Interval | None]:
    """Plunge, dwell, retract around a weld found by motion (grid bins ``[i0, i1)``)."""
    if force is None:
        return None, None, None
    fg, ok = force.force_n, force.turning
    fp = float(np.nanmedian(fg[i0:i1]))
    if not (math.isfinite(fp) and fp > 0):
        return None, None, None
    contact = (fg >= cfg.contact_fraction * fp) & ok
    up = hysteresis(fg, cfg.plateau_on_fraction * fp, cfg.plateau_off_fraction * fp) & ok
    plunge = dwell = retract = None
    c_in = run_containing(contact, i0)
    d0 = run_containing(up, i0 - 1) if i0 > 0 and up[i0 - 1] else None
    if d0 is not None:
        dwell = (grid.time(d0[0]), grid.time(i0))
        p_end = d0[0]
    else:
        p_end = i0
    if c_in is not None and c_in[0] < p_end:
        plunge = (grid.time(c_in[0]), grid.time(p_end))
    c_out = run_containing(contact, i1 - 1)
    if c_out is not None and c_out[1] > i1:
        retract = (grid.time(i1), grid.time(c_out[1]))
    return plunge, dwell, retract


def _by_motion(grid: _Grid, method: str, speed: np.ndarray, force: _Force | None,
               cfg: PhaseSettings) -> Phases | None:
    """Methods ``welding_speed`` and ``tool_position``: the weld is the longest moving
    stretch of *speed* [mm/min]; None if the tool does not move."""
    run = _motion_weld(speed, cfg.speed_on_fraction, cfg.speed_off_fraction,
                       cfg.min_speed_mm_min)
    if run is None:
        return None
    i0, i1 = run
    plunge, dwell, retract = _force_around(grid, force, i0, i1, cfg)
    return Phases(plunge, dwell, (grid.time(i0), grid.time(i1)), retract, method)


def _by_force(grid: _Grid, force: _Force, cfg: PhaseSettings) -> Phases | None:
    """Method ``force_speed``: the weld from ``settle_s`` after the force plateau is
    reached to where the force leaves it; None without a weld-sized force."""
    fg, ok = force.force_n, force.turning
    fmax = float(np.nanpercentile(fg, 99.0))
    if not (math.isfinite(fmax) and fmax >= cfg.min_force_n):
        return None
    fp = float(np.nanmedian(fg[fg >= 0.5 * fmax]))
    up = hysteresis(fg, cfg.plateau_on_fraction * fp, cfg.plateau_off_fraction * fp) & ok
    run = longest_run(up)
    if run is None:
        return None
    p0, p1 = run
    contact = (fg >= cfg.contact_fraction * fp) & ok
    c = run_containing(contact, p0)
    t0, t1 = grid.time(p0), grid.time(p1)
    plunge = (grid.time(c[0]), t0) if c is not None and c[0] < p0 else None
    retract = (t1, grid.time(c[1])) if c is not None and c[1] > p1 else None
    settle_s = cfg.settle_s
    weld: Interval
    if t0 + settle_s < t1:
        dwell = (t0, t0 + settle_s) if settle_s > 0 else None
        weld = (t0 + settle_s, t1)
    else:
        warn(f"the force plateau ({t1 - t0:.2f} s) is not longer than the "
             f"assumed dwell settle_s = {settle_s:g} s: weld = whole plateau")
        dwell, weld = None, (t0, t1)
    return Phases(plunge, dwell, weld, retract, "force_speed")


def _by_experiment(t_first: float, t_last: float, weld_start_s: float | None,
                   weld_end_s: float | None) -> Phases | None:
    """Method ``experiment``: the experiment file's weld window (a missing end is the
    log's first / last sample); None if the file gives neither end."""
    if weld_start_s is None and weld_end_s is None:
        return None
    a = t_first if weld_start_s is None else float(weld_start_s)
    b = t_last if weld_end_s is None else float(weld_end_s)
    if not (math.isfinite(a) and math.isfinite(b) and b > a):
        raise ParameterError(f"experiment weld window {a:g}–{b:g} s is empty or "
                             "not finite")
    return Phases(None, None, (a, b), None, "experiment")


def detect_phases(
    time_s: ArrayLike,
    *,
    welding_speed_mm_min: ArrayLike | None = None,
    tool_position_mm: ArrayLike | None = None,
    axial_force_n: ArrayLike | None = None,
    spindle_speed_rpm: ArrayLike | None = None,
    weld_start_s: float | None = None,
    weld_end_s: float | None = None,
    settings: PhaseSettings | None = None,
) -> Phases:
    """Find the plunge, dwell, weld and retract phases of a weld log.

    Every signal is first reduced to medians in time bins of ``resolution_s`` (at least
    one sample period; NaN samples ignored, empty bins bridged linearly) and smoothed by
    a centred moving median of ``smooth_s``. Phase boundaries therefore resolve one bin.
    The thresholds named here are the fields of *settings*.

    Methods, tried in this order (the first that applies wins, see :data:`METHODS`):

    ``welding_speed``
        |v| is logged and its robust maximum v_max (99th percentile of the smoothed
        |v|) is at least ``min_speed_mm_min``. Moving = on above
        ``speed_on_fraction``·v_max, off below ``speed_off_fraction``·v_max; the weld is
        the longest moving stretch.
    ``tool_position``
        The tool position along the path is logged; its speed is the slope over
        ``smooth_s`` (centred difference of the smoothed position, in mm/min), then as
        above. A log whose position is the plunge depth is not a path: do not pass it.
    ``force_speed``
        The axial force is logged with a robust maximum (99th percentile) of at least
        ``min_force_n``. Plateau level F_p = median of the smoothed force where it is
        above half that maximum. At plateau = on above ``plateau_on_fraction``·F_p, off
        below ``plateau_off_fraction``·F_p; contact = force above
        ``contact_fraction``·F_p; both also need the spindle turning
        (≥ ``spindle_on_rpm``) if the spindle speed is logged. On the longest plateau
        stretch [p0, p1]: plunge = contact start → p0, dwell = p0 → p0 + ``settle_s``,
        weld = p0 + ``settle_s`` → p1, retract = p1 → contact end.
    ``experiment``
        ``weld_start_s`` and/or ``weld_end_s`` given: the weld is that interval (a missing
        end is the log's first / last sample).
    ``whole_log``
        The weld is the whole log.

    With the axial force logged, the motion methods also give: F_p = median force in the
    weld; contact stretch = the run of contact that holds the weld start; dwell = the
    plateau stretch that ends at the weld start; plunge = contact start → dwell start
    (→ weld start without dwell); retract = weld end → contact end. Without the force
    these are None.

    Parameters
    ----------
    time_s
        Sample times, finite and non-decreasing. [s]
    welding_speed_mm_min
        Welding (traverse) speed v. [mm/min]
    tool_position_mm
        Tool position along the weld path. [mm]
    axial_force_n
        Axial force F_z (magnitude). [N]
    spindle_speed_rpm
        Measured spindle speed n. [1/min]
    weld_start_s, weld_end_s
        The experiment file's weld window (fallback). [s]
    settings
        The thresholds (None: the defaults of :class:`PhaseSettings`).

    Returns
    -------
    Phases
        The phases and the method used.
    """
    t = check_time(time_s, min_len=2)
    n = t.size
    cfg = settings if settings is not None else PhaseSettings()
    res = grid_resolution(median_period(t), cfg.resolution_s)
    medians: dict[str, np.ndarray] = {}
    for name, x in zip(PHASE_SIGNALS, (welding_speed_mm_min, tool_position_mm,
                                       axial_force_n, spindle_speed_rpm), strict=True):
        a = _logged(x, n, name)
        if a is not None:
            medians[name] = binned_median(t, a, res)[1]
    return detect_phases_binned(PhaseBins(float(t[0]), float(t[-1]), res, medians),
                                weld_start_s=weld_start_s, weld_end_s=weld_end_s,
                                settings=cfg)


def detect_phases_binned(bins: PhaseBins, *, weld_start_s: float | None = None,
                         weld_end_s: float | None = None,
                         settings: PhaseSettings | None = None) -> Phases:
    """:func:`detect_phases` from a log's bin medians (:class:`PhaseBins`, made by
    :func:`detect_phases` itself or block by block by :class:`PhaseBinner`): the same
    phases, to the last bit."""
    cfg = settings if settings is not None else PhaseSettings()
    grid = _Grid(bins, cfg.smooth_s)
    have = bins.medians
    force = None
    if "axial_force_n" in have:
        fg = grid.smooth("axial_force_n")
        turning = (grid.smooth("spindle_speed_rpm") >= cfg.spindle_on_rpm
                   if "spindle_speed_rpm" in have else np.ones(fg.size, dtype=bool))
        force = _Force(fg, turning)
    found = None
    if "welding_speed_mm_min" in have:
        found = _by_motion(grid, "welding_speed", np.abs(grid.smooth("welding_speed_mm_min")),
                           force, cfg)
    if found is None and "tool_position_mm" in have:
        found = _by_motion(grid, "tool_position", _position_speed(grid, cfg.smooth_s),
                           force, cfg)
    if found is None and force is not None:
        found = _by_force(grid, force, cfg)
    if found is None:
        found = _by_experiment(bins.t_first, bins.t_last, weld_start_s, weld_end_s)
    if found is None:
        found = Phases(None, None, (bins.t_first, bins.t_last), None, "whole_log")
    return found


class PhaseBinner:
    """:class:`PhaseBins` of a log fed block by block in time order (:meth:`feed`), in
    memory that does not grow with the log: the bins of the detection grid are closed
    as the blocks pass (a bin that runs on into the next block waits for it).

    The bin width is ``settings.resolution_s``; :meth:`finish` returns None when the
    log's median sample period is longer (then the grid is wider: bin the columns with
    :func:`detect_phases`). The bin medians are those of
    :func:`fswlog.sampling.binned_median`, bit for bit.
    """

    def __init__(self, settings: PhaseSettings | None = None) -> None:
        self.cfg = settings if settings is not None else PhaseSettings()
        self.res = self.cfg.resolution_s
        self.t_first: float | None = None
        self.t_last: float | None = None
        self._carry_t = np.empty(0)
        self._carry: dict[str, np.ndarray] = {}
        self._idx: dict[str, list[np.ndarray]] = {}
        self._med: dict[str, list[np.ndarray]] = {}
        self._finite: set[str] = set()

    def feed(self, time_s: np.ndarray, signals: dict[str, np.ndarray]) -> None:
        """One block of rows: their times [s] (increasing, after the previous block's)
        and the phase signals of :data:`PHASE_SIGNALS` the log has (every block the
        same names)."""
        t = np.asarray(time_s, dtype=float)
        if t.size == 0:
            return
        if self.t_first is None:
            self.t_first = float(t[0])
            self._carry = {k: np.empty(0) for k in signals}
        self.t_last = float(t[-1])
        if self._carry_t.size:
            t = np.concatenate((self._carry_t, t))
            signals = {k: np.concatenate((self._carry[k], np.asarray(v, dtype=float)))
                       for k, v in signals.items()}
        self._close(t, signals, last=False)

    def _close(self, t: np.ndarray, signals: dict[str, np.ndarray], *, last: bool) -> None:
        assert self.t_first is not None
        b = np.floor((t - self.t_first) / self.res + 1e-9).astype(np.int64)
        # rows of the block's last bin may continue in the next block: carried
        cut = t.size if last else int(np.searchsorted(b, b[-1], side="left"))
        self._carry_t = t[cut:].copy()
        lo_bin = int(b[0]) if cut else 0
        nb = int(b[cut - 1]) - lo_bin + 1 if cut else 0
        for name, x in signals.items():
            x = np.asarray(x, dtype=float)
            self._carry[name] = x[cut:].copy()
            if not cut:
                continue
            idx, med = _bin_medians(b[:cut] - lo_bin, x[:cut], nb)
            if idx.size:
                self._finite.add(name)
                self._idx.setdefault(name, []).append(idx + lo_bin)
                self._med.setdefault(name, []).append(med)

    def finish(self, median_period_s: float) -> PhaseBins | None:
        """The bins, given the log's median sample period [s]
        (:func:`fswlog.sampling.median_period`); None if no block was fed or the grid
        would be wider than ``resolution_s``."""
        if self.t_first is None or self.t_last is None:
            return None
        if grid_resolution(median_period_s, self.cfg.resolution_s) != self.res:
            return None
        if self._carry_t.size:
            self._close(self._carry_t, self._carry, last=True)
        nb = int(math.floor((self.t_last - self.t_first) / self.res + 1e-9)) + 1
        medians: dict[str, np.ndarray] = {}
        for name in self._carry:
            if name not in self._finite:
                continue
            out = np.full(nb, np.nan)
            out[np.concatenate(self._idx[name])] = np.concatenate(self._med[name])
            medians[name] = out
        return PhaseBins(self.t_first, self.t_last, self.res, medians)


def _bin_medians(b: np.ndarray, x: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """Bins ``0 ≤ b < nb`` (non-decreasing) that hold a finite sample of *x*, and the
    median of those samples (the mean of the two middle ones for an even count), as
    :func:`fswlog.sampling.binned_median` computes it."""
    counts = np.bincount(b, minlength=nb)
    k = int(counts[0])
    if k and np.all(counts == k):
        # equal bins: sort each row (NaN last), the middle of the finite ones
        s = np.sort(x.reshape(nb, k), axis=1)
        c = np.count_nonzero(np.isfinite(s), axis=1)
        have = c > 0
        rows = np.flatnonzero(have)
        lo, hi = (c[have] - 1) // 2, c[have] // 2
        return rows, 0.5 * (s[rows, lo] + s[rows, hi])
    ok = np.isfinite(x)
    return sorted_bin_medians(b[ok], x[ok], nb)


__all__ = ["METHODS", "PHASE_SIGNALS", "Phases", "PhaseSettings", "PhaseBins", "PhaseBinner",
           "grid_resolution", "detect_phases", "detect_phases_binned"]
