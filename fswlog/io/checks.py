"""The checks every reader applies last: a strictly increasing clock, 0/1 flags (errors),
and implausible but possible data (warnings: a standing spindle, a lifted tool, force in
kN labelled N, a thermocouple dropout).

Places in the file come from a *locate* callable, row index -> ``"line 12"`` (CSV) or
``"row index 11"`` (binary formats).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..arrays import runs
from ..errors import InputError, warn
from .resolve import Resolution

#: Row index (0-based) -> place in the source file, as named in messages.
Locate = Callable[[int], str]

#: A stretch of zero axial force at least this long is warned about [s].
LIFTED_MIN_S = 0.5
#: Axial force labelled N whose median non-zero magnitude is below this looks like kN [N].
FORCE_KN_SUSPECT_N = 100.0
#: A stretch without a finite thermocouple sample is warned about when it lasts at least
#: this long [s] and at least :data:`TC_GAP_PERIODS` of the thermocouple's median period.
TC_GAP_MIN_S = 2.0
TC_GAP_PERIODS = 10.0


def float_text(x: float) -> str:
    """A value as written in messages: its shortest round-trip form (``repr``)."""
    return repr(float(x))


def check_time(path: str, t: np.ndarray, pres: np.ndarray, raw: np.ndarray,
               locate: Locate, column: str) -> None:
    """Refuse an empty, non-finite, duplicate or decreasing time.

    Parameters
    ----------
    t
        Time of each row [s].
    pres
        True where the row has a time.
    raw
        The times as written (before the unit conversion), named in messages.
    column
        The time column as named in messages (``"column 'time_s'"``).

    Raises
    ------
    InputError
        Naming the row (and, for a clock that is not strictly increasing, the row before).
    """
    if t.size == 0:
        raise InputError("no data rows", path=path)
    if not pres.all():
        i = int(np.argmin(pres))
        raise InputError("time_s is empty: every row needs a time", path=path,
                         where=f"{locate(i)}, {column}")
    finite = np.isfinite(t)
    if not finite.all():
        i = int(np.argmin(finite))
        raise InputError(f"time_s is not a finite number ({float_text(raw[i])})", path=path,
                         where=f"{locate(i)}, {column}")
    ok = t[1:] > t[:-1]
    if not ok.all():
        j = int(np.argmin(ok)) + 1
        what = "duplicate time" if t[j] == t[j - 1] else "time goes backwards"
        msg = (f"{what}: t = {float_text(t[j])} s here after t = {float_text(t[j - 1])} s "
               f"on {locate(j - 1)}; time_s must be strictly increasing")
        raise InputError(msg, path=path, where=f"{locate(j)}, {column}")


def check_flag(path: str, name: str, raw: np.ndarray, pres: np.ndarray, locate: Locate,
               column: str) -> None:
    """Refuse a flag value other than 0 or 1 (an empty cell or a literal NaN is allowed,
    as in every signal).

    Raises
    ------
    InputError
        Naming the first row with another value.
    """
    bad = pres & ~np.isnan(raw) & (raw != 0.0) & (raw != 1.0)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name} must be 0 or 1, not {float_text(raw[i])}",
                         path=path, where=f"{locate(i)}, {column}")


def _span(t: np.ndarray, i: int, j: int) -> str:
    return f"t = {float(t[i]):g} s to {float(t[j]):g} s"


def _more(n: int, one: str, many: str) -> str:
    return f" and {n} more {one if n == 1 else many}" if n else ""


def warn_implausible(path: str, columns: dict[str, np.ndarray], res: Resolution) -> None:
    """Warn about implausible but possible data in the converted *columns* (never
    raises)."""
    with np.errstate(all="ignore"):  # the median of 1e308 and 1.7e308 overflows
        _warn_force_in_kn(path, columns, res)
        t = columns["time_s"]
        if "spindle_speed_rpm" in columns:
            n = columns["spindle_speed_rpm"]
            ok = np.flatnonzero(np.isfinite(n))
            if ok.size and not n[ok].any():
                warn(f"spindle_speed_rpm is 0 in every row ({_span(t, ok[0], ok[-1])}): the "
                     f"spindle is standing", path=path, where=res.where("spindle_speed_rpm"))
            else:
                _warn_zero_stretches(path, t, n, res, "spindle_speed_rpm", "spindle standing?")
        if "axial_force_n" in columns:
            _warn_zero_stretches(path, t, columns["axial_force_n"], res, "axial_force_n",
                                 "tool lifted?")
        if "temperature_c" in columns:
            _warn_thermocouple_gaps(path, t, columns["temperature_c"], res)


def _warn_force_in_kn(path: str, columns: dict[str, np.ndarray], res: Resolution) -> None:
    """Warn about a force labelled N whose values look like kN."""
    for name in ("axial_force_n", "axial_force_set_n"):
        if name not in columns or res.signals[name].conversion.scale != 1.0:
            continue
        f = columns[name]
        nz = f[np.isfinite(f) & (f != 0.0)]
        if nz.size and float(np.median(nz)) < FORCE_KN_SUSPECT_N:
            warn(f"{name} is labelled {res.signals[name].unit} but its median non-zero "
                 f"magnitude is {float(np.median(nz)):g} N: looks like kN; write the unit "
                 f"in the header ('[kN]') or set [units] {name} = \"kN\" in a MAP file",
                 path=path, where=res.where(name))


def _warn_zero_stretches(path: str, t: np.ndarray, v: np.ndarray, res: Resolution, name: str,
                         why: str) -> None:
    """Warn about stretches of at least :data:`LIFTED_MIN_S` where *v* is 0 (rows without
    a finite value are left out, so a stretch may span them)."""
    ok = np.flatnonzero(np.isfinite(v))
    zero = v[ok] == 0.0
    stretches = [(ok[a], ok[stop - 1]) for a, stop in runs(zero)
                 if stop - 1 > a and t[ok[stop - 1]] - t[ok[a]] >= LIFTED_MIN_S]
    if stretches:
        a, b = stretches[0]
        more = _more(len(stretches) - 1, "stretch", "stretches")
        warn(f"{name} is 0 over {_span(t, a, b)}{more}: {why}", path=path,
             where=f"{_span(t, a, b)}, {res.where(name)}")


def _warn_thermocouple_gaps(path: str, t: np.ndarray, T: np.ndarray, res: Resolution) -> None:
    """Warn about the longest stretch without a finite thermocouple sample (a dropout of
    the WLAN link, a broken thermocouple), at the start, inside or at the end of the log."""
    ok = np.flatnonzero(np.isfinite(T))
    where = res.where("temperature_c")
    if ok.size == 0:
        warn(f"temperature_c has no finite value in any row ({_span(t, 0, len(t) - 1)}): "
             f"nothing to compare the soft sensor with", path=path, where=where)
        return
    period = float(np.median(np.diff(t[ok]))) if ok.size > 1 else 0.0
    limit = max(TC_GAP_MIN_S, TC_GAP_PERIODS * period)
    edges = np.concatenate(([0], ok, [len(t) - 1]))  # row indices bounding each gap
    length = t[edges[1:]] - t[edges[:-1]]
    gaps = np.flatnonzero(length >= limit)
    if gaps.size:
        g = int(gaps[np.argmax(length[gaps])])
        a, b = int(edges[g]), int(edges[g + 1])
        what = ("before its first sample" if g == 0 else "after its last sample"
                if g == len(length) - 1 else "between two samples")
        period_text = f"; its median period is {period:g} s" if period else ""
        warn(f"temperature_c has no sample over {_span(t, a, b)} ({float(length[g]):g} s, "
             f"{what}{period_text}){_more(gaps.size - 1, 'gap', 'gaps')}: thermocouple dropout?",
             path=path, where=f"{_span(t, a, b)}, {where}")


__all__ = ["Locate", "check_time", "check_flag", "warn_implausible", "float_text",
           "LIFTED_MIN_S", "FORCE_KN_SUSPECT_N", "TC_GAP_MIN_S", "TC_GAP_PERIODS"]
