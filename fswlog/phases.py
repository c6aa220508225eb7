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
keyword parameter of :func:`detect_phases`; ``docs/statistics.md`` lists them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ParameterError, warn
from .stats import (
    _as_float,
    _check_time,
    _hysteresis,
    _longest_run,
    _run_containing,
    _smooth_on_grid,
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


def _logged(x: Any, n: int, name: str) -> np.ndarray | None:
    """The signal as a float array, or None if absent or never finite."""
    if x is None:
        return None
    a = _as_float(x, n, name)
    return a if np.isfinite(a).any() else None


class _Grid:
    """Signals on a common uniform grid of bin medians, smoothed."""

    def __init__(self, t: np.ndarray, resolution_s: float, smooth_s: float) -> None:
        self.t = t
        self.resolution_s = resolution_s
        self.smooth_s = smooth_s
        self.t_first = float(t[0])
        self.t_last = float(t[-1])
        self.res = resolution_s

    def smooth(self, x: np.ndarray) -> np.ndarray:
        _, g, self.res = _smooth_on_grid(self.t, x, self.resolution_s, self.smooth_s)
        return g

    def time(self, i: int) -> float:
        """Left edge of bin *i* (bin count = right edge of the last), clipped to the log."""
        return float(min(max(self.t_first + i * self.res, self.t_first), self.t_last))


def _motion_weld(
    speed: np.ndarray, on_fraction: float, off_fraction: float, min_speed: float
) -> tuple[int, int] | None:
    """Longest stretch of speed above ``on_fraction`` of its robust max (hysteresis)."""
    vmax = float(np.nanpercentile(speed, 99.0))
    if not (math.isfinite(vmax) and vmax >= min_speed):
        return None
    return _longest_run(_hysteresis(speed, on_fraction * vmax, off_fraction * vmax))


def detect_phases(
    time_s: Any,
    *,
    welding_speed_mm_min: Any = None,
    tool_position_mm: Any = None,
    axial_force_n: Any = None,
    spindle_speed_rpm: Any = None,
    weld_start_s: float | None = None,
    weld_end_s: float | None = None,
    resolution_s: float = 0.05,
    smooth_s: float = 0.5,
    speed_on_fraction: float = 0.5,
    speed_off_fraction: float = 0.25,
    min_speed_mm_min: float = 10.0,
    contact_fraction: float = 0.1,
    plateau_on_fraction: float = 0.9,
    plateau_off_fraction: float = 0.8,
    min_force_n: float = 100.0,
    spindle_on_rpm: float = 100.0,
    settle_s: float = 5.0,
) -> Phases:
    """Find the plunge, dwell, weld and retract phases of a weld log.

    Every signal is first reduced to medians in time bins of ``resolution_s`` (at least
    one sample period; NaN samples ignored, empty bins bridged linearly) and smoothed by
    a centred moving median of ``smooth_s``. Phase boundaries therefore resolve one bin.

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
    resolution_s
        Bin width of the detection grid. [s]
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

    Returns
    -------
    Phases
        The phases and the method used.
    """
    t = _check_time(time_s, min_len=2)
    n = t.size
    if not (0 < speed_off_fraction <= speed_on_fraction <= 1):
        raise ParameterError("need 0 < speed_off_fraction ≤ speed_on_fraction ≤ 1")
    if not (0 < contact_fraction < plateau_off_fraction <= plateau_on_fraction <= 1):
        raise ParameterError(
            "need 0 < contact_fraction < plateau_off_fraction ≤ plateau_on_fraction ≤ 1")
    if not (resolution_s > 0 and smooth_s >= 0 and settle_s >= 0):
        raise ParameterError("resolution_s must be > 0, smooth_s and settle_s ≥ 0")
    grid = _Grid(t, resolution_s, smooth_s)
    v = _logged(welding_speed_mm_min, n, "welding_speed_mm_min")
    x = _logged(tool_position_mm, n, "tool_position_mm")
    f = _logged(axial_force_n, n, "axial_force_n")
    s = _logged(spindle_speed_rpm, n, "spindle_speed_rpm")

    fg = grid.smooth(f) if f is not None else None
    spin = grid.smooth(s) >= spindle_on_rpm if s is not None else None

    def force_around(i0: int, i1: int) -> tuple[Interval | None, Interval | None,
                                                 Interval | None]:
        """Plunge, dwell, retract around a weld found by motion (grid bins i0..i1)."""
        if fg is None:
            return None, None, None
        fp = float(np.nanmedian(fg[i0:i1]))
        if not (math.isfinite(fp) and fp > 0):
            return None, None, None
        ok = spin if spin is not None else np.ones(fg.size, dtype=bool)
        contact = (fg >= contact_fraction * fp) & ok
        up = _hysteresis(fg, plateau_on_fraction * fp, plateau_off_fraction * fp) & ok
        plunge = dwell = retract = None
        c_in = _run_containing(contact, i0)
        if i0 > 0 and up[i0 - 1]:
            d0 = _run_containing(up, i0 - 1)
            assert d0 is not None
            dwell = (grid.time(d0[0]), grid.time(i0))
            p_end = d0[0]
        else:
            p_end = i0
        if c_in is not None and c_in[0] < p_end:
            plunge = (grid.time(c_in[0]), grid.time(p_end))
        c_out = _run_containing(contact, i1 - 1)
        if c_out is not None and c_out[1] > i1:
            retract = (grid.time(i1), grid.time(c_out[1]))
        return plunge, dwell, retract

    # 1. welding speed, 2. tool position
    for method, sig in (("welding_speed", v), ("tool_position", x)):
        if sig is None:
            continue
        if method == "welding_speed":
            speed = np.abs(grid.smooth(sig))
        else:
            pos = grid.smooth(sig)
            h = max(1, int(round(0.5 * smooth_s / grid.res)))
            speed = np.full(pos.size, np.nan)
            if pos.size > 2 * h:
                speed[h:-h] = np.abs(pos[2 * h:] - pos[:-2 * h]) / (2 * h * grid.res) * 60.0
                speed[:h] = speed[h]
                speed[-h:] = speed[-h - 1]
        run = _motion_weld(speed, speed_on_fraction, speed_off_fraction, min_speed_mm_min)
        if run is None:
            continue
        i0, i1 = run
        plunge, dwell, retract = force_around(i0, i1)
        return Phases(plunge, dwell, (grid.time(i0), grid.time(i1)), retract, method)

    # 3. force (and spindle speed) pattern
    if fg is not None:
        fmax = float(np.nanpercentile(fg, 99.0))
        if math.isfinite(fmax) and fmax >= min_force_n:
            fp = float(np.nanmedian(fg[fg >= 0.5 * fmax]))
            ok = spin if spin is not None else np.ones(fg.size, dtype=bool)
            up = _hysteresis(fg, plateau_on_fraction * fp, plateau_off_fraction * fp) & ok
            run = _longest_run(up)
            if run is not None:
                p0, p1 = run
                contact = (fg >= contact_fraction * fp) & ok
                c = _run_containing(contact, p0)
                t0, t1 = grid.time(p0), grid.time(p1)
                plunge = (grid.time(c[0]), t0) if c is not None and c[0] < p0 else None
                retract = (t1, grid.time(c[1])) if c is not None and c[1] > p1 else None
                if t0 + settle_s < t1:
                    dwell = (t0, t0 + settle_s) if settle_s > 0 else None
                    weld = (t0 + settle_s, t1)
                else:
                    warn(f"the force plateau ({t1 - t0:.2f} s) is not longer than the "
                         f"assumed dwell settle_s = {settle_s:g} s: weld = whole plateau")
                    dwell, weld = None, (t0, t1)
                return Phases(plunge, dwell, weld, retract, "force_speed")

    # 4. experiment file
    if weld_start_s is not None or weld_end_s is not None:
        a = float(t[0]) if weld_start_s is None else float(weld_start_s)
        b = float(t[-1]) if weld_end_s is None else float(weld_end_s)
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ParameterError(f"experiment weld window {a:g}–{b:g} s is empty or "
                                 "not finite")
        return Phases(None, None, (a, b), None, "experiment")

    # 5. whole log
    return Phases(None, None, (float(t[0]), float(t[-1])), None, "whole_log")


__all__ = ["METHODS", "Phases", "detect_phases"]
