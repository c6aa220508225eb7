"""Statistics of the digital twin and the L1 controller: the one library module for them.

Every number fswlog reports about how well T̂ follows the thermocouple T, how the
temperatures answer a step of n_set, and how well the closed loop holds its set point is
computed here, from plain arrays in canonical units (time [s], temperatures [°C],
spindle speeds [1/min]). The definitions, windows and exclusion rules are written out in
``docs/statistics.md``; the docstrings below repeat the parts a caller needs.

- :func:`error_statistics` — RMSPE (eq. A1 of the paper) and the error statistics of
  spec §8 for one experiment, over a window (normally the weld phase, see
  :mod:`fswlog.phases`), with the lag of T̂ behind T.
- :func:`pooled_error_statistics` and :func:`campaign_summary` — several experiments,
  pooled exactly (from the kept per-sample errors) and as the mean of the experiments.
- :func:`detect_steps` and :func:`step_response` — steps of n_set in the step-response
  welds (Table 1 of the paper): steady states, steady-state error, settling times, delays.
- :func:`control_performance` — closed-loop welds (Table 2): deviations from the set
  point, n_set undershoot, saturation time, n_set oscillation.

Samples are never silently dropped: every function counts what it left out and why.

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh, "Torque-Based Temperature Control in
Friction Stir Welding by Using a Digital Twin", Metals 10(7):914, 2020,
doi:10.3390/met10070914 — eq. (A1) (RMSPE), §3 (results).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Final

import numpy as np

from .errors import InputError, ParameterError, warn
from .sampling import (
    as_float,
    as_mask,
    check_time,
    hold_fill,
    median_period,
    smooth_on_grid,
    window_mask,
)

#: Offset between °C and K, used by the Kelvin variant of the RMSPE [K].
KELVIN_OFFSET_K = 273.15
#: Delta degrees of freedom of every standard deviation here: the population std, so
#: that ``rmse_k**2 == bias_k**2 + std_k**2`` holds exactly.
STD_DDOF = 0
#: numpy percentile method used for every percentile here (numpy's default).
PERCENTILE_METHOD: Final = "linear"

_STAT_KEYS = (
    "rmspe_percent", "bias_k", "std_k", "mae_k", "rmse_k", "min_k", "max_k", "p05_k",
    "p95_k",
)


def _finite_or_none(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# --- error statistics (spec §8) --------------------------------------------------------


@dataclass(frozen=True)
class ErrorStats:
    """Statistics of the temperature error e = T̂ − T over one window (spec §8).

    Attributes
    ----------
    rmspe_percent
        Root mean squared percentage error, eq. (A1) of the paper. [%]
    bias_k, std_k, mae_k, rmse_k
        Mean, population standard deviation (ddof = 0), mean absolute value and root
        mean square of e. [K]
    min_k, max_k, p05_k, p95_k
        Extremes and the 5th / 95th percentiles of e (numpy's linear method). [K]
    lag_s
        Lag of T̂ behind T from the cross-correlation (positive: T̂ behind). [s]
    ill_conditioned_share, saturated_share
        Share of the used samples flagged ill-conditioned / saturated, None if the flag
        was not given. [1]
    n_used
        Samples used (in the window, both temperatures finite, not excluded).
    n_excluded
        Samples not used: ``n_outside_window + n_missing + n_masked``.
    n_outside_window, n_missing, n_masked
        Breakdown of ``n_excluded``: outside the window; inside it but T or T̂ not finite;
        inside, finite, but set in the ``exclude`` mask.
    n_zero_temperature
        Used samples left out of the RMSPE only, because their reference temperature
        (T in °C, or T + 273.15 in the Kelvin variant) is exactly 0.
    window_start_s, window_end_s
        The window the statistics are taken over (both ends included). [s]
    rmspe_kelvin
        True if the RMSPE divides by T + 273.15 (Kelvin variant), False for °C (paper).
    n_ill_conditioned, n_saturated
        Flagged used samples (None if the flag was not given); kept for exact pooling.
    errors_k
        The used errors e, in time order (read-only); kept for exact pooling. [K]
    relative_errors
        e / T_ref of the samples in the RMSPE, in time order (read-only). [1]
    """

    rmspe_percent: float
    bias_k: float
    std_k: float
    mae_k: float
    rmse_k: float
    min_k: float
    max_k: float
    p05_k: float
    p95_k: float
    lag_s: float
    ill_conditioned_share: float | None
    saturated_share: float | None
    n_used: int
    n_excluded: int
    n_outside_window: int
    n_missing: int
    n_masked: int
    n_zero_temperature: int
    window_start_s: float
    window_end_s: float
    rmspe_kelvin: bool
    n_ill_conditioned: int | None = None
    n_saturated: int | None = None
    errors_k: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False,
                                 compare=False)
    relative_errors: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False,
                                        compare=False)

    def as_dict(self) -> dict[str, Any]:
        """The statistics as a flat dict whose keys carry their units.

        The per-sample arrays and the pooling counts are left out; a non-finite value
        (a statistic that could not be computed) becomes None, so the dict is valid JSON.
        """
        skip = {"errors_k", "relative_errors", "n_ill_conditioned", "n_saturated"}
        return {f.name: _finite_or_none(getattr(self, f.name))
                for f in fields(self) if f.name not in skip}


def _summarize(e: np.ndarray, rel: np.ndarray) -> dict[str, float]:
    """The statistics of :class:`ErrorStats` from errors [K] and relative errors [1]."""
    nan = math.nan
    out = dict.fromkeys(_STAT_KEYS, nan)
    if rel.size:
        out["rmspe_percent"] = float(np.sqrt(np.mean(rel * rel)) * 100.0)
    if e.size:
        p05, p95 = np.percentile(e, [5.0, 95.0], method=PERCENTILE_METHOD)
        out.update(
            bias_k=float(np.mean(e)),
            std_k=float(np.std(e, ddof=STD_DDOF)),
            mae_k=float(np.mean(np.abs(e))),
            rmse_k=float(np.sqrt(np.mean(e * e))),
            min_k=float(np.min(e)),
            max_k=float(np.max(e)),
            p05_k=float(p05),
            p95_k=float(p95),
        )
    return out


def estimate_lag(
    time_s: Any, T_hat_c: Any, T_c: Any, *, max_lag_s: float = 5.0
) -> float:
    """Lag of T̂ behind T by cross-correlation of the mean-removed signals.

    Both signals are put on a uniform clock (the median sample period, from the first
    to the last time where both have a finite value); NaN samples are bridged by linear
    interpolation in time. The means are removed, the correlation at each lag k is
    normalised by the energies of the overlapping parts (a Pearson-like coefficient,
    so that the shrinking overlap does not favour small lags), and the lag with the
    largest coefficient in ±``max_lag_s`` is returned. Resolution: one sample period.

    Parameters
    ----------
    time_s
        Sample times, non-decreasing. [s]
    T_hat_c
        Estimated temperature T̂. [°C]
    T_c
        Thermocouple temperature T. [°C]
    max_lag_s
        Largest lag searched, both directions; capped at half the signal length. [s]

    Returns
    -------
    float
        Lag [s]; positive when T̂ follows T later (T̂(t) ≈ T(t − lag)). NaN if fewer
        than 3 common samples or if either signal is constant. A value at ±max_lag_s
        means "at least that much".
    """
    t = check_time(time_s)
    a = as_float(T_hat_c, t.size, "T_hat_c")
    b = as_float(T_c, t.size, "T_c")
    if not max_lag_s >= 0:
        raise ParameterError(f"max_lag_s must be ≥ 0, got {max_lag_s!r}")
    fa, fb = np.isfinite(a), np.isfinite(b)
    if fa.sum() < 3 or fb.sum() < 3:
        return math.nan
    t0 = max(t[fa][0], t[fb][0])
    t1 = min(t[fa][-1], t[fb][-1])
    dt = median_period(t)
    if not (math.isfinite(dt) and t1 > t0):
        return math.nan
    n = int(math.floor((t1 - t0) / dt + 1e-9)) + 1
    if n < 3:
        return math.nan
    g = t0 + dt * np.arange(n)
    x = np.interp(g, t[fa], a[fa])
    y = np.interp(g, t[fb], b[fb])
    x -= x.mean()
    y -= y.mean()
    if not (np.any(x != 0) and np.any(y != 0)):
        return math.nan
    kmax = min(int(round(max_lag_s / dt)), n // 2)
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    c = np.fft.irfft(np.fft.rfft(x, nfft) * np.conj(np.fft.rfft(y, nfft)), nfft)
    lags = np.arange(-kmax, kmax + 1)
    cc = c[lags % nfft]  # cc[k] = sum_t x[t + k] * y[t]
    cx = np.concatenate(([0.0], np.cumsum(x * x)))
    cy = np.concatenate(([0.0], np.cumsum(y * y)))
    pos = lags >= 0
    ex = np.where(pos, cx[n] - cx[np.abs(lags) * pos], cx[n - np.abs(lags)])
    ey = np.where(pos, cy[n - np.abs(lags)], cy[n] - cy[np.abs(lags) * (~pos)])
    den = np.sqrt(ex * ey)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(den > 0, cc / den, -np.inf)
    return float(lags[int(np.argmax(r))] * dt)


def error_statistics(
    time_s: Any,
    T_hat_c: Any,
    T_c: Any,
    *,
    window: tuple[float | None, float | None] | None = None,
    exclude: Any = None,
    kelvin: bool = False,
    ill_conditioned: Any = None,
    saturated: Any = None,
    lag: bool = True,
    max_lag_s: float = 5.0,
) -> ErrorStats:
    """Error statistics of T̂ against the thermocouple T (spec §8), with RMSPE eq. (A1).

    The error is e = T̂ − T. The RMSPE is eq. (A1) of the paper,

        RMSPE = sqrt( (1/q) · Σ ((T̂_i − T_i) / T_i)² ) · 100 %,

    with T in °C as the paper reports it; ``kelvin=True`` divides by T + 273.15 instead
    (labelled by ``rmspe_kelvin`` in the result).

    A sample is used if it lies in the window (both ends included), both temperatures
    are finite and the ``exclude`` mask is not set there; every other sample is counted
    in ``n_excluded`` (split into outside-window, missing and masked). A used sample
    whose reference temperature is exactly 0 cannot enter the RMSPE (division by
    zero): it is left out of the RMSPE only and counted in ``n_zero_temperature``; all
    other statistics still use it.

    Parameters
    ----------
    time_s
        Sample times, finite and non-decreasing. [s]
    T_hat_c
        Estimated temperature T̂ (logged online or replayed). [°C]
    T_c
        Thermocouple temperature T; NaN where missing. [°C]
    window
        ``(start_s, end_s)`` to evaluate over, normally the weld phase
        (:attr:`fswlog.phases.Phases.weld`); None (or a None end) means the log's first /
        last sample. [s]
    exclude
        Flag per sample (bool or 0/1; NaN counts as 0); set samples are not used, e.g.
        the replay's ``input_held`` flag.
    kelvin
        Divide by T + 273.15 K instead of T in the RMSPE.
    ill_conditioned, saturated
        The replay's ``soft_sensor_ill_conditioned`` / ``observer_saturated`` flags; their
        share among the used samples is reported. [1]
    lag
        Compute :attr:`ErrorStats.lag_s` (see :func:`estimate_lag`) over the window, from the
        used samples only (the others are bridged by interpolation).
    max_lag_s
        Largest lag searched. [s]

    Returns
    -------
    ErrorStats
        The statistics, the counts, the window, and the used errors for pooling. With
        no used sample every statistic is NaN and a FswlogWarning is emitted.

    References
    ----------
    Sigl et al., Metals 10(7):914, 2020, doi:10.3390/met10070914, eq. (A1).
    """
    t = check_time(time_s)
    n = t.size
    th = as_float(T_hat_c, n, "T_hat_c")
    tc = as_float(T_c, n, "T_c")
    in_win, start, end = window_mask(t, window)
    finite = np.isfinite(th) & np.isfinite(tc)
    masked = as_mask(exclude, n, "exclude") if exclude is not None else np.zeros(n, bool)
    used = in_win & finite & ~masked
    n_used = int(used.sum())
    e = th[used] - tc[used]
    ref = tc[used] + (KELVIN_OFFSET_K if kelvin else 0.0)
    nonzero = ref != 0
    rel = e[nonzero] / ref[nonzero]
    stats = _summarize(e, rel)
    if n_used == 0:
        warn(f"no sample to evaluate in the window {start:g}–{end:g} s "
             "(temperatures missing or excluded): error statistics are NaN")

    def share(flag: Any, name: str) -> tuple[float | None, int | None]:
        if flag is None:
            return None, None
        k = int(as_mask(flag, n, name)[used].sum())
        return (k / n_used if n_used else math.nan), k

    ill_share, n_ill = share(ill_conditioned, "ill_conditioned")
    sat_share, n_sat = share(saturated, "saturated")
    lag_value = math.nan
    if lag and n_used >= 3:
        a = np.where(used, th, np.nan)[in_win]
        b = np.where(used, tc, np.nan)[in_win]
        lag_value = estimate_lag(t[in_win], a, b, max_lag_s=max_lag_s)
    e.setflags(write=False)
    rel.setflags(write=False)
    return ErrorStats(
        **stats,
        lag_s=lag_value,
        ill_conditioned_share=ill_share,
        saturated_share=sat_share,
        n_used=n_used,
        n_excluded=n - n_used,
        n_outside_window=int((~in_win).sum()),
        n_missing=int((in_win & ~finite).sum()),
        n_masked=int((in_win & finite & masked).sum()),
        n_zero_temperature=int((~nonzero).sum()),
        window_start_s=start,
        window_end_s=end,
        rmspe_kelvin=bool(kelvin),
        n_ill_conditioned=n_ill,
        n_saturated=n_sat,
        errors_k=e,
        relative_errors=rel,
    )


def pooled_error_statistics(stats: Sequence[ErrorStats]) -> ErrorStats:
    """Pool several experiments exactly, as if their used samples were one series.

    The statistics are recomputed from the concatenated per-sample errors kept in each
    :class:`ErrorStats` (so the pooled RMSPE weights every sample equally, not every
    experiment); the counts are summed; a flag share pools the experiments that gave
    that flag. The lag and the window are not defined for a pool (NaN).

    Parameters
    ----------
    stats
        Results of :func:`error_statistics`, all with the same ``rmspe_kelvin``.

    Returns
    -------
    ErrorStats
        Pooled statistics; ``window_start_s``, ``window_end_s`` and ``lag_s`` are NaN.
    """
    stats = list(stats)
    if not stats:
        raise ParameterError("no experiment to pool")
    kelvins = {s.rmspe_kelvin for s in stats}
    if len(kelvins) != 1:
        raise ParameterError("cannot pool RMSPE in °C with RMSPE in K (rmspe_kelvin differs)")
    e = np.concatenate([s.errors_k for s in stats])
    rel = np.concatenate([s.relative_errors for s in stats])
    n_used = sum(s.n_used for s in stats)

    def pooled_share(attr: str) -> tuple[float | None, int | None]:
        have = [s for s in stats if getattr(s, attr) is not None]
        if not have:
            return None, None
        k = sum(getattr(s, attr) for s in have)
        m = sum(s.n_used for s in have)
        return (k / m if m else math.nan), k

    ill_share, n_ill = pooled_share("n_ill_conditioned")
    sat_share, n_sat = pooled_share("n_saturated")
    e.setflags(write=False)
    rel.setflags(write=False)
    return ErrorStats(
        **_summarize(e, rel),
        lag_s=math.nan,
        ill_conditioned_share=ill_share,
        saturated_share=sat_share,
        n_used=n_used,
        n_excluded=sum(s.n_excluded for s in stats),
        n_outside_window=sum(s.n_outside_window for s in stats),
        n_missing=sum(s.n_missing for s in stats),
        n_masked=sum(s.n_masked for s in stats),
        n_zero_temperature=sum(s.n_zero_temperature for s in stats),
        window_start_s=math.nan,
        window_end_s=math.nan,
        rmspe_kelvin=kelvins.pop(),
        n_ill_conditioned=n_ill,
        n_saturated=n_sat,
        errors_k=e,
        relative_errors=rel,
    )


#: Per-experiment values averaged in ``campaign_summary()["mean_of_experiments"]``.
_MEAN_KEYS = _STAT_KEYS + ("lag_s", "ill_conditioned_share", "saturated_share")


def campaign_summary(
    stats: Sequence[ErrorStats], *, labels: Sequence[str] | None = None
) -> dict[str, Any]:
    """Summary of a campaign of experiments: pooled and mean-of-experiments statistics.

    Parameters
    ----------
    stats
        One :func:`error_statistics` result per experiment, all with the same
        ``rmspe_kelvin``.
    labels
        A label per experiment (e.g. the experiment id), copied into ``experiments``.

    Returns
    -------
    dict
        ``n_experiments``; ``rmspe_kelvin``;
        ``pooled``: :func:`pooled_error_statistics` as a dict (every used sample of every
        experiment weighted equally; ``lag_s`` None, no window keys);
        ``mean_of_experiments``: the unweighted mean over the experiments of each
        per-experiment statistic (``rmspe_percent``, ``bias_k``, ..., ``lag_s``, the
        shares), skipping experiments where it is undefined, with ``n_experiments``
        counted (those with at least one used sample);
        ``range_of_experiments``: ``{key: {"min": .., "max": ..}}`` over the same values
        (the paper reports e.g. "mean errors from −31 K to +15 K");
        ``experiments``: each experiment's :meth:`ErrorStats.as_dict` with its ``label``.
        Non-finite values are None.
    """
    stats = list(stats)
    if labels is not None and len(labels) != len(stats):
        raise ParameterError(f"{len(labels)} labels for {len(stats)} experiments")
    pooled = pooled_error_statistics(stats).as_dict()
    pooled.pop("window_start_s")
    pooled.pop("window_end_s")
    mean: dict[str, Any] = {}
    rng: dict[str, Any] = {}
    for key in _MEAN_KEYS:
        vals = np.array([np.nan if getattr(s, key) is None else getattr(s, key)
                         for s in stats], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            mean[key] = float(np.mean(vals))
            rng[key] = {"min": float(np.min(vals)), "max": float(np.max(vals))}
        else:
            mean[key] = None
            rng[key] = {"min": None, "max": None}
    mean["n_experiments"] = sum(1 for s in stats if s.n_used > 0)
    experiments = []
    for i, s in enumerate(stats):
        d = {"label": None if labels is None else labels[i]}
        d.update(s.as_dict())
        experiments.append(d)
    return {
        "n_experiments": len(stats),
        "rmspe_kelvin": stats[0].rmspe_kelvin,
        "pooled": pooled,
        "mean_of_experiments": mean,
        "range_of_experiments": rng,
        "experiments": experiments,
    }


# --- step responses (Table 1 welds) ----------------------------------------------------


def detect_steps(
    time_s: Any,
    n_set_rpm: Any,
    *,
    window: tuple[float | None, float | None] | None = None,
    min_step_rpm: float = 50.0,
    min_hold_s: float = 1.0,
    smooth_s: float = 0.1,
    resolution_s: float = 0.01,
) -> list[tuple[float, float, float]]:
    """Find the steps of a piecewise-constant, possibly noisy n_set.

    n_set is held over NaN gaps, reduced to medians in bins of ``resolution_s`` (at
    least one sample period) and smoothed by a centred moving median of ``smooth_s``
    (which removes spikes shorter than half of it and keeps edges in place). Walking
    along the bins, a step starts where the smoothed n_set leaves the current level by
    at least ``min_step_rpm``/2; the new level is the median of the following
    ``min_hold_s``, and the step counts if it differs from the old level by at least
    ``min_step_rpm``/2 (else it was a blip). So every step of ``min_step_rpm`` or more
    that holds for ``min_hold_s`` is found, and no change below ``min_step_rpm``/2.
    The step time is then refined on the raw samples near the edge as the least-squares
    change point between the two levels; the levels reported are the medians of the raw
    n_set over the segments between steps.

    Parameters
    ----------
    time_s
        Sample times. [s]
    n_set_rpm
        Spindle speed command n_set. [1/min]
    window
        ``(start_s, end_s)`` to look in (both ends included); None: the whole log. [s]
    min_step_rpm
        Smallest step reported (Table 1's smallest step is 100 1/min). [1/min]
    min_hold_s
        Shortest time a new level must hold; steps closer together merge. [s]
    smooth_s
        Width of the moving median. [s]
    resolution_s
        Bin width of the detection grid. [s]

    Returns
    -------
    list of (step_time_s, n_before_rpm, n_after_rpm)
        In time order. [s, 1/min, 1/min]
    """
    t_all = check_time(time_s)
    n_all = as_float(n_set_rpm, t_all.size, "n_set_rpm")
    if not min_step_rpm > 0:
        raise ParameterError(f"min_step_rpm must be > 0, got {min_step_rpm!r}")
    in_win, _, _ = window_mask(t_all, window)
    t = t_all[in_win]
    x = hold_fill(n_all[in_win])
    if t.size < 2 or not np.isfinite(x).any():
        return []
    edges, g, res = smooth_on_grid(t, x, resolution_s, smooth_s)
    hold = max(1, int(math.ceil(min_hold_s / res)))
    half = 0.5 * min_step_rpm
    found: list[int] = []  # grid index of each step
    levels = [float(g[0])]
    i = 1
    while i < g.size:
        if abs(g[i] - levels[-1]) >= half:
            new = float(np.median(g[i:i + hold]))
            if abs(new - levels[-1]) >= half:
                found.append(i)
                levels.append(new)
                i += hold
                continue
        i += 1
    # refine each step time on the raw samples: least-squares change point
    k = int(round(smooth_s / res)) // 2 + 2
    idx_steps: list[int] = []
    for j, gi in enumerate(found):
        a, b = levels[j], levels[j + 1]
        lo_t = edges[max(gi - k, 0)]
        hi_t = edges[min(gi + k, g.size - 1)] + res
        if j > 0:
            lo_t = max(lo_t, t[idx_steps[-1]])
        s0 = int(np.searchsorted(t, lo_t, "left"))
        s1 = int(np.searchsorted(t, hi_t, "left"))
        seg = x[s0:s1]
        if seg.size < 2:
            idx_steps.append(int(np.searchsorted(t, edges[gi], "left")))
            continue
        gain = (seg - b) ** 2 - (seg - a) ** 2  # cost of calling a sample "after"
        suffix = np.cumsum(gain[::-1])[::-1]
        s = int(np.argmin(suffix[1:])) + 1 if seg.size > 1 else 0
        idx_steps.append(s0 + s)
    out = []
    bounds = [0] + idx_steps + [t.size]
    for j, si in enumerate(idx_steps):
        before = float(np.median(x[bounds[j]:si]))
        after = float(np.median(x[si:bounds[j + 2]]))
        out.append((float(t[si]), before, after))
    return out


@dataclass(frozen=True)
class StepStats:
    """Response of T and T̂ to one step of n_set.

    Attributes
    ----------
    step_time_s
        Time of the step. [s]
    n_before_rpm, n_after_rpm
        Median n_set over the segment before / after the step. [1/min]
    segment_end_s
        End of the segment after the step: the next step, or the window's end. [s]
    steady_start_s, steady_end_s
        Window of the steady state after the step: the last ``steady_window_s`` of the
        segment (the whole segment if shorter). [s]
    T_before_c, T_hat_before_c
        Mean T / T̂ over the steady window of the previous segment. [°C]
    T_after_c, T_hat_after_c
        Mean T / T̂ over the steady window after the step. [°C]
    steady_error_k
        ``T_hat_after_c − T_after_c``. [K]
    settle_band_T_k, settle_band_T_hat_k
        Settling band: max(fraction·|steady change|, minimum). [K]
    settling_time_T_s, settling_time_T_hat_s
        Time from the step until the (smoothed) signal stays within the band around its
        steady value for the rest of the segment; NaN if it never does. [s]
    delay_T_s, delay_T_hat_s
        Time from the step until the (smoothed) signal has moved by ``delay_fraction``
        of its steady change; NaN if the change is 0 or never reached. [s]
    """

    step_time_s: float
    n_before_rpm: float
    n_after_rpm: float
    segment_end_s: float
    steady_start_s: float
    steady_end_s: float
    T_before_c: float
    T_after_c: float
    T_hat_before_c: float
    T_hat_after_c: float
    steady_error_k: float
    settle_band_T_k: float
    settle_band_T_hat_k: float
    settling_time_T_s: float
    settling_time_T_hat_s: float
    delay_T_s: float
    delay_T_hat_s: float

    @property
    def delta_n_rpm(self) -> float:
        """Height of the step, ``n_after_rpm − n_before_rpm``. [1/min]"""
        return self.n_after_rpm - self.n_before_rpm

    def as_dict(self) -> dict[str, Any]:
        """Flat dict with unit-suffixed keys (``delta_n_rpm`` included; NaN → None)."""
        d = {f.name: _finite_or_none(getattr(self, f.name)) for f in fields(self)}
        d["delta_n_rpm"] = _finite_or_none(self.delta_n_rpm)
        return d


def _settling_time(
    edges: np.ndarray, g: np.ndarray, res: float, lo: int, hi: int, t_step: float,
    target: float, band: float,
) -> float:
    """Settling time on a smoothed grid: after the last bin outside the band."""
    if hi <= lo or not (math.isfinite(target) and math.isfinite(band)):
        return math.nan
    out = np.abs(g[lo:hi] - target) > band
    if out[-1]:
        return math.nan
    if not out.any():
        return 0.0
    last = int(np.flatnonzero(out)[-1])
    # the crossing lies between the centres of bins `last` and `last + 1`: take the edge
    return max(0.0, float(edges[lo + last] + res) - t_step)


def _delay(
    edges: np.ndarray, g: np.ndarray, lo: int, hi: int, t_step: float, before: float,
    after: float, fraction: float,
) -> float:
    """Time until the smoothed signal has moved by *fraction* of its steady change."""
    delta = after - before
    if hi <= lo or not math.isfinite(delta) or delta == 0:
        return math.nan
    moved = (g[lo:hi] - before) * math.copysign(1.0, delta) >= fraction * abs(delta)
    if not moved.any():
        return math.nan
    first = int(np.argmax(moved))
    # the crossing lies between the centres of bins `first − 1` and `first`
    return max(0.0, float(edges[lo + first]) - t_step)


def step_response(
    time_s: Any,
    n_set_rpm: Any,
    T_c: Any,
    T_hat_c: Any,
    *,
    window: tuple[float | None, float | None] | None = None,
    min_step_rpm: float = 50.0,
    min_hold_s: float = 1.0,
    steady_window_s: float = 3.0,
    settle_band_fraction: float = 0.05,
    settle_band_min_k: float = 3.0,
    delay_fraction: float = 0.1,
    smooth_s: float = 0.2,
    resolution_s: float = 0.01,
) -> list[StepStats]:
    """Step-response metrics of T and T̂ for welds where n_set is stepped (Table 1).

    Steps are found by :func:`detect_steps`. For each step the segment after it runs to
    the next step (or the window's end). Steady states are the means (NaN skipped) of
    the raw T and T̂ over the last ``steady_window_s`` of a segment (samples with
    ``end − steady_window_s <= t < end``; the whole segment if it is shorter); the
    state before a step is that of the previous segment (for the first step, the
    stretch from the window's start to the step).

    Settling times and delays use T and T̂ smoothed like n_set in :func:`detect_steps`
    (bin medians of ``resolution_s``, NaN gaps bridged, moving median of ``smooth_s``;
    a moving median leaves a monotone response unchanged), so they resolve one bin:
    - settling band = max(``settle_band_fraction``·|steady change|, ``settle_band_min_k``)
      — for a first-order lag of time constant τ and a fractional band b this gives
      t_settle = τ·ln(1/b);
    - settling time = time from the step until the signal stays inside the band around
      its steady value after the step, for the rest of the segment;
    - delay = time from the step until the signal has moved by ``delay_fraction`` of its
      steady change (τ·ln(1/(1 − f)) plus any dead time for a first-order lag).

    Parameters
    ----------
    time_s
        Sample times. [s]
    n_set_rpm
        Spindle speed command n_set. [1/min]
    T_c
        Thermocouple temperature T (NaN gaps allowed). [°C]
    T_hat_c
        Estimated temperature T̂. [°C]
    window
        ``(start_s, end_s)`` to evaluate, normally the weld phase; None: the whole log. [s]
    min_step_rpm, min_hold_s
        Step detection, see :func:`detect_steps`. [1/min], [s]
    steady_window_s
        Length of the steady-state window at the end of each segment. [s]
    settle_band_fraction
        Settling band as a fraction of the steady change. [1]
    settle_band_min_k
        Smallest settling band (thermocouple resolution and noise). [K]
    delay_fraction
        Fraction of the steady change that defines the delay. [1]
    smooth_s
        Moving-median width for settling and delay (and step detection). [s]
    resolution_s
        Grid bin width. [s]

    Returns
    -------
    list of StepStats
        One per step, in time order (empty if n_set has no step).
    """
    t_all = check_time(time_s, min_len=2)
    n = t_all.size
    ns = as_float(n_set_rpm, n, "n_set_rpm")
    tc = as_float(T_c, n, "T_c")
    th = as_float(T_hat_c, n, "T_hat_c")
    if not steady_window_s > 0:
        raise ParameterError(f"steady_window_s must be > 0, got {steady_window_s!r}")
    if not 0 < delay_fraction < 1:
        raise ParameterError(f"delay_fraction must be in (0, 1), got {delay_fraction!r}")
    steps = detect_steps(t_all, ns, window=window, min_step_rpm=min_step_rpm,
                         min_hold_s=min_hold_s, smooth_s=smooth_s, resolution_s=resolution_s)
    if not steps:
        return []
    in_win, w0, w1 = window_mask(t_all, window)
    t, tc, th = t_all[in_win], tc[in_win], th[in_win]
    t_end = float(t[-1])
    grids = {}
    for name, v in (("T", tc), ("T_hat", th)):
        edges, g, res = smooth_on_grid(t, v, resolution_s, smooth_s)
        grids[name] = (edges, g, res)

    def steady(v: np.ndarray, a: float, b: float, closed: bool) -> tuple[float, float, float]:
        s = max(a, b - steady_window_s)
        m = (t >= s) & ((t <= b) if closed else (t < b)) & np.isfinite(v)
        return (float(np.mean(v[m])) if m.any() else math.nan), s, b

    times = [s[0] for s in steps]
    out = []
    for j, (ts, nb, na) in enumerate(steps):
        prev = times[j - 1] if j > 0 else float(t[0])
        nxt = times[j + 1] if j + 1 < len(steps) else t_end
        last = j + 1 == len(steps)
        T_b, _, _ = steady(tc, prev, ts, False)
        Th_b, _, _ = steady(th, prev, ts, False)
        T_a, s0, s1 = steady(tc, ts, nxt, last)
        Th_a, _, _ = steady(th, ts, nxt, last)
        res_vals = {}
        for name, before, after in (("T", T_b, T_a), ("T_hat", Th_b, Th_a)):
            edges, g, res = grids[name]
            centres = edges + 0.5 * res
            lo = int(np.searchsorted(centres, ts, "left"))
            hi = int(np.searchsorted(centres, nxt, "right" if last else "left"))
            band = max(settle_band_fraction * abs(after - before), settle_band_min_k)
            res_vals[name] = (
                band,
                _settling_time(edges, g, res, lo, hi, ts, after, band),
                _delay(edges, g, lo, hi, ts, before, after, delay_fraction),
            )
        out.append(StepStats(
            step_time_s=ts, n_before_rpm=nb, n_after_rpm=na, segment_end_s=nxt,
            steady_start_s=s0, steady_end_s=s1,
            T_before_c=T_b, T_after_c=T_a, T_hat_before_c=Th_b, T_hat_after_c=Th_a,
            steady_error_k=Th_a - T_a,
            settle_band_T_k=res_vals["T"][0], settle_band_T_hat_k=res_vals["T_hat"][0],
            settling_time_T_s=res_vals["T"][1], settling_time_T_hat_s=res_vals["T_hat"][1],
            delay_T_s=res_vals["T"][2], delay_T_hat_s=res_vals["T_hat"][2],
        ))
    return out


# --- closed-loop control (Table 2 welds) -----------------------------------------------


@dataclass(frozen=True)
class ControlStats:
    """Performance of a closed-loop weld.

    Attributes
    ----------
    t_on_s
        First sample with the controller active. [s]
    settled_start_s, settled_end_s
        Evaluation window: ``t_on_s + settle_s`` to the last active sample (intersected
        with the window, if one was given). [s]
    deviation_T_mean_k, deviation_T_max_abs_k, deviation_T_rms_k
        Mean, largest magnitude and RMS of the measured deviation T − T_set over the
        active samples of the evaluation window. [K]
    deviation_controlled_mean_k, deviation_controlled_max_abs_k, deviation_controlled_rms_k
        The same for the controlled signal (T̂ + T_corr) − T_set. [K]
    n_used_T, n_used_controlled
        Samples behind the two deviations (finite T, resp. T̂, and T_set).
    n_set_steady_rpm
        Median n_set over the evaluation window. [1/min]
    n_set_min_transient_rpm
        Smallest n_set from activation to ``t_on_s + settle_s``. [1/min]
    n_set_undershoot_rpm
        ``max(0, n_set_steady_rpm − n_set_min_transient_rpm)``. [1/min]
    undershoot_at_n_min
        True if that minimum reached n_min (within the saturation tolerance): the
        saturation limited the undershoot.
    time_at_n_min_s, time_at_n_max_s, saturation_time_s
        Time with the controller active and n_set at n_min / at n_max (within the
        tolerance), and their sum; each sample counts its own period. [s]
    n_set_oscillation_rpm
        Half the spread between the 1st and 99th percentile of n_set over the
        evaluation window after removing a least-squares straight line (≈ the amplitude
        of a sinusoidal oscillation, robust to single spikes). [1/min]
    T_corr_k
        Offset T_corr the controller added to T̂. [K]
    T_corr_applied
        True if T_corr ≠ 0.
    """

    t_on_s: float
    settled_start_s: float
    settled_end_s: float
    deviation_T_mean_k: float
    deviation_T_max_abs_k: float
    deviation_T_rms_k: float
    deviation_controlled_mean_k: float
    deviation_controlled_max_abs_k: float
    deviation_controlled_rms_k: float
    n_used_T: int
    n_used_controlled: int
    n_set_steady_rpm: float
    n_set_min_transient_rpm: float
    n_set_undershoot_rpm: float
    undershoot_at_n_min: bool
    time_at_n_min_s: float
    time_at_n_max_s: float
    saturation_time_s: float
    n_set_oscillation_rpm: float
    T_corr_k: float
    T_corr_applied: bool

    def as_dict(self) -> dict[str, Any]:
        """Flat dict with unit-suffixed keys (NaN → None)."""
        return {f.name: _finite_or_none(getattr(self, f.name)) for f in fields(self)}


def _deviation(d: np.ndarray) -> tuple[float, float, float]:
    if not d.size:
        return math.nan, math.nan, math.nan
    return (float(np.mean(d)), float(np.max(np.abs(d))), float(np.sqrt(np.mean(d * d))))


def control_performance(
    time_s: Any,
    T_c: Any,
    T_hat_c: Any,
    T_set_c: Any,
    active: Any,
    n_set_rpm: Any,
    *,
    n_min_rpm: float,
    n_max_rpm: float,
    T_corr_k: float,
    settle_s: float = 10.0,
    saturation_tol_rpm: float = 1.0,
    window: tuple[float | None, float | None] | None = None,
) -> ControlStats:
    """Control metrics of a closed-loop weld (Table 2 of the paper).

    The controller switches on at ``t_on`` (first sample with ``active`` set). The
    deviations are taken over the *evaluation window*: active samples with
    ``t >= t_on + settle_s`` (and inside ``window``, normally the weld phase). The
    transient is the active stretch ``t_on <= t < t_on + settle_s``. The saturation
    time counts every active sample (transient included).

    Parameters
    ----------
    time_s
        Sample times. [s]
    T_c
        Thermocouple temperature T (NaN gaps allowed). [°C]
    T_hat_c
        Soft-sensor estimate T̂ the controller used. [°C]
    T_set_c
        Set point r, per sample or one number. [°C]
    active
        ``controller_active`` flag per sample (bool or 0/1; NaN counts as 0).
    n_set_rpm
        Spindle speed command n_set. [1/min]
    n_min_rpm, n_max_rpm
        Saturation limits of the controller. [1/min]
    T_corr_k
        Offset added to T̂ (y = T̂ + T_corr, spec §5). [K]
    settle_s
        Time after activation excluded from the deviations and the steady n_set. [s]
    saturation_tol_rpm
        n_set within this of n_min / n_max counts as saturated. [1/min]
    window
        ``(start_s, end_s)`` the evaluation window is cut to; None: no cut. [s]

    Returns
    -------
    ControlStats
        The metrics; those that cannot be computed (e.g. a weld shorter than
        ``settle_s`` after activation, which also emits a FswlogWarning) are NaN.

    Raises
    ------
    InputError
        If the controller is never active.
    """
    t = check_time(time_s, min_len=2)
    n = t.size
    tc = as_float(T_c, n, "T_c")
    th = as_float(T_hat_c, n, "T_hat_c")
    ts = as_float(T_set_c, n, "T_set_c", scalar_ok=True)
    on = as_mask(active, n, "active")
    ns = as_float(n_set_rpm, n, "n_set_rpm")
    if n_max_rpm < n_min_rpm:
        raise ParameterError(f"n_max_rpm {n_max_rpm:g} is below n_min_rpm {n_min_rpm:g}")
    if not settle_s >= 0:
        raise ParameterError(f"settle_s must be ≥ 0, got {settle_s!r}")
    if not on.any():
        raise InputError("the controller is never active: not a closed-loop weld")
    i_on = int(np.argmax(on))
    t_on = float(t[i_on])
    in_win, _, _ = window_mask(t, window)
    settled = on & (t >= t_on + settle_s) & in_win
    transient = on & (t < t_on + settle_s)
    if settled.any():
        s_start = float(t[settled][0])
        s_end = float(t[settled][-1])
    else:
        s_start = s_end = math.nan
        warn(f"no active sample {settle_s:g} s after the controller switched on at "
             f"{t_on:g} s: control deviations are NaN")

    mT = settled & np.isfinite(tc) & np.isfinite(ts)
    mC = settled & np.isfinite(th) & np.isfinite(ts)
    dev_T = _deviation(tc[mT] - ts[mT])
    dev_C = _deviation(th[mC] + T_corr_k - ts[mC])

    fin = np.isfinite(ns)
    n_set_settled = ns[settled & fin]
    n_ss = float(np.median(n_set_settled)) if n_set_settled.size else math.nan
    n_tr = ns[transient & fin]
    n_min_tr = float(np.min(n_tr)) if n_tr.size else math.nan
    undershoot = max(0.0, n_ss - n_min_tr) if math.isfinite(n_ss + n_min_tr) else math.nan
    at_min_flag = bool(math.isfinite(n_min_tr) and n_min_tr <= n_min_rpm + saturation_tol_rpm)

    period = np.empty(n)
    period[:-1] = np.diff(t)
    period[-1] = median_period(t)
    at_min = on & fin & (ns <= n_min_rpm + saturation_tol_rpm)
    at_max = on & fin & (ns >= n_max_rpm - saturation_tol_rpm) & ~at_min
    t_min = float(period[at_min].sum())
    t_max = float(period[at_max].sum())

    osc = math.nan
    if n_set_settled.size >= 3:
        tt = t[settled & fin]
        tt = tt - tt.mean()
        coef = np.polyfit(tt, n_set_settled, 1)
        resid = n_set_settled - np.polyval(coef, tt)
        p1, p99 = np.percentile(resid, [1.0, 99.0], method=PERCENTILE_METHOD)
        osc = float(0.5 * (p99 - p1))

    return ControlStats(
        t_on_s=t_on, settled_start_s=s_start, settled_end_s=s_end,
        deviation_T_mean_k=dev_T[0], deviation_T_max_abs_k=dev_T[1],
        deviation_T_rms_k=dev_T[2],
        deviation_controlled_mean_k=dev_C[0], deviation_controlled_max_abs_k=dev_C[1],
        deviation_controlled_rms_k=dev_C[2],
        n_used_T=int(mT.sum()), n_used_controlled=int(mC.sum()),
        n_set_steady_rpm=n_ss, n_set_min_transient_rpm=n_min_tr,
        n_set_undershoot_rpm=undershoot, undershoot_at_n_min=at_min_flag,
        time_at_n_min_s=t_min, time_at_n_max_s=t_max, saturation_time_s=t_min + t_max,
        n_set_oscillation_rpm=osc, T_corr_k=float(T_corr_k),
        T_corr_applied=bool(T_corr_k != 0),
    )


__all__ = [
    "KELVIN_OFFSET_K",
    "STD_DDOF",
    "PERCENTILE_METHOD",
    "ErrorStats",
    "error_statistics",
    "estimate_lag",
    "pooled_error_statistics",
    "campaign_summary",
    "detect_steps",
    "StepStats",
    "step_response",
    "ControlStats",
    "control_performance",
]
