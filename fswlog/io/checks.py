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
    return _tspan(float(t[i]), float(t[j]))


def _tspan(ta: float, tb: float) -> str:
    return f"t = {ta:g} s to {tb:g} s"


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
        _zero_stretch_warning(path, res, name, why, float(t[a]), float(t[b]), len(stretches))


def _zero_stretch_warning(path: str, res: Resolution, name: str, why: str, ta: float,
                          tb: float, count: int) -> None:
    span = _tspan(ta, tb)
    more = _more(count - 1, "stretch", "stretches")
    warn(f"{name} is 0 over {span}{more}: {why}", path=path, where=f"{span}, {res.where(name)}")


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
        _gap_warning(path, where, float(t[a]), float(t[b]), float(length[g]), g,
                     len(length), period, gaps.size)


def _gap_warning(path: str, where: str, ta: float, tb: float, length: float, g: int,
                 n_gaps: int, period: float, count: int) -> None:
    """The thermocouple warning: gap *g* of *n_gaps* (0: before the first sample, the last:
    after the last) from *ta* to *tb* [s], *length* [s] long; *count* gaps long enough."""
    what = ("before its first sample" if g == 0 else "after its last sample"
            if g == n_gaps - 1 else "between two samples")
    period_text = f"; its median period is {period:g} s" if period else ""
    warn(f"temperature_c has no sample over {_tspan(ta, tb)} ({length:g} s, "
         f"{what}{period_text}){_more(count - 1, 'gap', 'gaps')}: thermocouple dropout?",
         path=path, where=f"{_tspan(ta, tb)}, {where}")


# --- the same checks batch by batch -----------------------------------------------------------

#: Distinct thermocouple sample periods kept for the median period; a log with more is
#: read whole (:class:`StreamChecks`).
MAX_DISTINCT_PERIODS = 1 << 18


class _ZeroRuns:
    """Stretches of 0 among the finite values of one signal, batch by batch (as
    :func:`_warn_zero_stretches`: rows without a finite value are left out, so a stretch
    may span them)."""

    def __init__(self) -> None:
        self.carry: tuple[float, float, int] | None = None  # open run: t first, t last, n
        self.first: tuple[float, float] | None = None
        self.count = 0

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        ok = np.isfinite(v)
        tt, z = t[ok], v[ok] == 0.0
        if not z.size:
            return
        d = np.diff(z.astype(np.int8))
        starts = np.flatnonzero(d == 1) + 1
        stops = np.flatnonzero(d == -1) + 1
        if z[0]:
            starts = np.concatenate(([0], starts))
        if z[-1]:
            stops = np.concatenate((stops, [z.size]))
        t0, t1, n = tt[starts], tt[stops - 1], (stops - starts).astype(np.int64)
        if self.carry is not None:
            c0, c1, cn = self.carry
            self.carry = None
            if starts.size and starts[0] == 0:
                t0[0], n[0] = c0, n[0] + cn
            else:
                self._close(c0, c1, cn)
        if starts.size and stops[-1] == z.size:
            self.carry = (float(t0[-1]), float(t1[-1]), int(n[-1]))
            t0, t1, n = t0[:-1], t1[:-1], n[:-1]
        good = np.flatnonzero((n >= 2) & (t1 - t0 >= LIFTED_MIN_S))
        if good.size:
            if self.first is None:
                self.first = (float(t0[good[0]]), float(t1[good[0]]))
            self.count += int(good.size)

    def _close(self, t0: float, t1: float, n: int) -> None:
        if n >= 2 and t1 - t0 >= LIFTED_MIN_S:
            if self.first is None:
                self.first = (t0, t1)
            self.count += 1

    def finish(self) -> None:
        if self.carry is not None:
            self._close(*self.carry)
            self.carry = None


class _Finite:
    """First and last time [s] with a finite value, and whether one is not 0."""

    def __init__(self) -> None:
        self.first: float | None = None
        self.last: float | None = None
        self.nonzero = False

    def add(self, t: np.ndarray, v: np.ndarray) -> np.ndarray:
        ok = np.flatnonzero(np.isfinite(v))
        if ok.size:
            if self.first is None:
                self.first = float(t[ok[0]])
            self.last = float(t[ok[-1]])
            self.nonzero = self.nonzero or bool(v[ok].any())
        return ok


class StreamChecks:
    """:func:`warn_implausible` batch by batch, for a reader that never holds a whole
    column: :meth:`add` each batch of converted columns (with ``time_s``), then
    :meth:`finish`, which warns as :func:`warn_implausible` does on the whole columns.

    State carried across batches: first and last finite times, open stretches of 0,
    counts of force values below :data:`FORCE_KN_SUSPECT_N`, the distinct thermocouple
    periods with their counts (for the exact median) and the gaps of at least
    :data:`TC_GAP_MIN_S`. Two cases need the whole column, and :meth:`finish` returns
    False for them (nothing warned: read the log whole): a force whose median non-zero
    magnitude may be below :data:`FORCE_KN_SUSPECT_N` (the warning names the median), and
    more than :data:`MAX_DISTINCT_PERIODS` distinct thermocouple periods.
    """

    def __init__(self, path: str, res: Resolution) -> None:
        self.path, self.res = path, res
        self.n_rows = 0
        self.t_first = self.t_last = 0.0
        self.kn: dict[str, list[int]] = {
            name: [0, 0] for name in ("axial_force_n", "axial_force_set_n")
                   if name in res.signals and res.signals[name].conversion.scale == 1.0}
        self.speed = _Finite()
        self.zeros: dict[str, _ZeroRuns] = {
            name: _ZeroRuns() for name in ("spindle_speed_rpm", "axial_force_n")
            if name in res.signals}
        self.tc = _Finite() if "temperature_c" in res.signals else None
        self.periods: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0, np.int64))
        self.gaps: list[tuple[float, float]] = []  # between samples, >= TC_GAP_MIN_S
        self.too_many_periods = False

    def add(self, columns: dict[str, np.ndarray]) -> None:
        """One batch of converted columns (canonical name -> values, ``time_s`` among
        them)."""
        t = columns["time_s"]
        if not t.size:
            return
        if not self.n_rows:
            self.t_first = float(t[0])
        self.n_rows += t.size
        self.t_last = float(t[-1])
        with np.errstate(all="ignore"):
            for name, counts in self.kn.items():
                f = columns[name]
                nz = f[np.isfinite(f) & (f != 0.0)]
                counts[0] += nz.size
                counts[1] += int(np.count_nonzero(nz < FORCE_KN_SUSPECT_N))
            if "spindle_speed_rpm" in columns:
                self.speed.add(t, columns["spindle_speed_rpm"])
            for name, z in self.zeros.items():
                z.add(t, columns[name])
            if self.tc is not None:
                self._add_tc(t, columns["temperature_c"])

    def _add_tc(self, t: np.ndarray, T: np.ndarray) -> None:
        assert self.tc is not None
        prev = self.tc.last
        ok = self.tc.add(t, T)
        tt = t[ok]
        if prev is not None:
            tt = np.concatenate(([prev], tt))
        if tt.size < 2 or self.too_many_periods:
            return
        d = np.diff(tt)
        big = np.flatnonzero(d >= TC_GAP_MIN_S)
        self.gaps += [(float(tt[i]), float(tt[i + 1])) for i in big]
        vals, counts = self.periods
        allv = np.concatenate((vals, d))
        allc = np.concatenate((counts, np.ones(d.size, np.int64)))
        u, inv = np.unique(allv, return_inverse=True)
        c = np.bincount(inv.ravel(), weights=allc, minlength=u.size).astype(np.int64)
        self.periods = (u, c)
        if u.size > MAX_DISTINCT_PERIODS:
            self.too_many_periods = True

    def finish(self) -> bool:
        """Warn as :func:`warn_implausible` would; False (and no warning) when the log must
        be read whole to know (see the class)."""
        res, path = self.res, self.path
        for n_nz, n_low in self.kn.values():
            if n_nz and n_low >= n_nz // 2:
                return False  # the median may be below the limit: it must be known exactly
        if self.too_many_periods:
            return False
        for z in self.zeros.values():
            z.finish()
        if "spindle_speed_rpm" in res.signals:
            s = self.speed
            if s.first is not None and s.last is not None and not s.nonzero:
                warn(f"spindle_speed_rpm is 0 in every row ({_tspan(s.first, s.last)}): the "
                     f"spindle is standing", path=path, where=res.where("spindle_speed_rpm"))
            else:
                self._zero_warning("spindle_speed_rpm", "spindle standing?")
        if "axial_force_n" in res.signals:
            self._zero_warning("axial_force_n", "tool lifted?")
        if self.tc is not None:
            self._tc_warning()
        return True

    def _zero_warning(self, name: str, why: str) -> None:
        z = self.zeros[name]
        if z.first is not None:
            _zero_stretch_warning(self.path, self.res, name, why, *z.first, z.count)

    def _tc_warning(self) -> None:
        assert self.tc is not None
        where = self.res.where("temperature_c")
        tc = self.tc
        if tc.first is None or tc.last is None:
            warn(f"temperature_c has no finite value in any row "
                 f"({_tspan(self.t_first, self.t_last)}): nothing to compare the soft sensor "
                 f"with", path=self.path, where=where)
            return
        vals, counts = self.periods
        n = int(counts.sum())
        period = 0.0
        if n:
            cum = np.cumsum(counts)
            m = n // 2
            hi = float(vals[np.searchsorted(cum, m, side="right")])
            if n % 2:
                period = hi
            else:
                lo = float(vals[np.searchsorted(cum, m - 1, side="right")])
                period = float(np.mean(np.array([lo, hi])))
        limit = max(TC_GAP_MIN_S, TC_GAP_PERIODS * period)
        # every gap in file order: before the first sample, between samples, after the last
        spans = [(self.t_first, tc.first), *self.gaps, (tc.last, self.t_last)]
        lengths = [b - a for a, b in spans]
        pos = [0, *[1] * len(self.gaps), n + 1]  # index among the n + 2 gaps (1: between)
        long_ = [k for k, x in enumerate(lengths) if x >= limit]
        if long_:
            k = max(long_, key=lambda i: (lengths[i], -i))
            a, b = spans[k]
            _gap_warning(self.path, where, a, b, lengths[k], pos[k], n + 2, period,
                         len(long_))


__all__ = ["Locate", "check_time", "check_flag", "warn_implausible", "float_text",
           "StreamChecks", "MAX_DISTINCT_PERIODS",
           "LIFTED_MIN_S", "FORCE_KN_SUSPECT_N", "TC_GAP_MIN_S", "TC_GAP_PERIODS"]
