"""Figures of fswlog, like Figs. 4–6 of the paper, in the one style of :mod:`fswlog.style`.

- :func:`plot_experiment` — one weld over time: measured T and T̂ (and T_set), the error
  T̂ − T at the evaluated samples, n_set as steps over the measured n; the phases shaded,
  n_set steps, a window other than the weld phase and the controller's switch-on marked.
  With the step statistics (``report steps``) each step's steady window and settling
  times are drawn; with the control statistics (``report control``) the evaluation
  window, the deviation band, T̂ + T_corr and the saturation intervals.
- :func:`plot_campaign` — RMSPE and mean error T̂ − T per experiment as bars, v and F_z
  on the axis labels, the paper's 8 % bound.
- :func:`sweep_figure` — a parameter sweep's result as a heat map or a line.

Each writes ``<base>.png`` / ``.svg`` / ``.pdf`` (:func:`fswlog.style.save`).
matplotlib is optional (``pip install 'fswlog[plot]'``) and imported only when a figure
is drawn, on matplotlib's Agg canvas (no pyplot, no global backend switch).

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh, "Torque-Based Temperature Control in
Friction Stir Welding by Using a Digital Twin", Metals 10(7):914, 2020,
doi:10.3390/met10070914 — Figs. 4–6.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import stats, style
from .arrays import runs
from .errors import ParameterError
from .phases import Phases
from .style import LINES, SPANS, SYMBOLS, axis_label, require_matplotlib

#: The paper's bound on the soft sensor's RMSPE ("below 8 %" for every experiment). [%]
RMSPE_BOUND_PERCENT = 8.0
#: Tolerance of "n_set at n_min / n_max", the one :func:`fswlog.stats.control_performance`
#: uses. [1/min]
SATURATION_TOL_RPM: float = inspect.signature(
    stats.control_performance).parameters["saturation_tol_rpm"].default
#: Height of a per-experiment figure. [in]
EXPERIMENT_HEIGHT_IN = 6.2
#: Height of the campaign figure. [in]
CAMPAIGN_HEIGHT_IN = 4.6


@dataclass(frozen=True)
class PlotSeries:
    """Decimated time series of one reported file, for :func:`plot_experiment`.

    Base-clock signals (``time_s`` [s], ``T_hat_c`` [°C], ``n_set_rpm`` and ``n_rpm``
    [1/min], ``T_set_c`` [°C]) are decimated to at most a report's
    ``PLOT_MAX_POINTS``; the thermocouple (``T_time_s`` [s], ``T_c`` [°C]) and the error
    T̂ − T at the evaluated samples (``error_time_s`` [s], ``error_k`` [K]) are not.
    ``active_spans``, ``window`` and ``step_times_s`` are times [s]; ``kind`` is the
    report kind, ``*_label`` the legend texts.
    """

    id: str
    kind: str
    time_s: np.ndarray
    T_hat_c: np.ndarray
    T_hat_label: str
    T_time_s: np.ndarray
    T_c: np.ndarray
    error_time_s: np.ndarray
    error_k: np.ndarray
    n_set_rpm: np.ndarray | None
    n_set_label: str
    n_rpm: np.ndarray | None
    T_set_c: np.ndarray | None
    active_spans: tuple[tuple[float, float], ...]
    phases: Phases
    window: tuple[float, float]
    step_times_s: tuple[float, ...] = ()
    subtitle: str = ""


@dataclass(frozen=True, slots=True)
class ControlMarks:
    """What ``report control`` adds to a figure: its statistics and the speed limits
    n_min, n_max [1/min] of the controller."""

    control: stats.ControlStats
    n_min_rpm: float
    n_max_rpm: float


def _symbolic(label: str) -> str:
    """A legend text with the paper's symbol for a leading ``T̂``, ``T`` or ``n_set``."""
    for plain, key in (("T̂", "T_hat"), ("n_set", "n_set"), ("T_set", "T_set"), ("T", "T"),
                       ("n", "n")):
        if label == plain or label.startswith(plain + " "):
            return SYMBOLS[key] + label[len(plain):]
    return label


def _span(ax: Any, a: float, b: float, role: str, label: str | None = None,
          zorder: float = 0.0) -> Any:
    color, alpha, hatch = SPANS[role]
    return ax.axvspan(a, b, facecolor=color, alpha=alpha, hatch=hatch or None,
                      edgecolor=color if hatch else "none", lw=0, zorder=zorder, label=label)


def _vline(ax: Any, x: float, role: str, label: str | None = None) -> Any:
    s = LINES[role]
    return ax.axvline(x, color=s.color, ls=s.linestyle, lw=s.linewidth, zorder=s.zorder,
                      label=label)


def _marks(ax: Any, series: PlotSeries, *, labels: bool) -> None:
    """Phases shaded, a window other than the weld phase dotted, controller switch-on
    dashed, n_set steps as thin lines."""
    ph = series.phases
    for name in ("plunge", "dwell", "weld", "retract"):
        iv = getattr(ph, name)
        if iv is not None:
            _span(ax, iv[0], iv[1], name, f"{name} phase" if labels else None)
    w = series.window
    if (w[0], w[1]) != (ph.weld[0], ph.weld[1]):
        for x in w:
            _vline(ax, x, "window", "window" if labels and x == w[0] else None)
    for i, (a, _b) in enumerate(series.active_spans):
        _vline(ax, a, "switch_on", "controller on" if labels and i == 0 else None)
    for i, ts in enumerate(series.step_times_s):
        _vline(ax, ts, "step", f"{SYMBOLS['n_set']} step" if labels and i == 0 else None)


def _error_limits(series: PlotSeries) -> tuple[float, float] | None:
    """y-limits of the error panel from the errors inside the window (the plunge's
    errors would dwarf them)."""
    t, e = series.error_time_s, series.error_k
    m = (t >= series.window[0]) & (t <= series.window[1]) & np.isfinite(e)
    if not m.any():
        return None
    lo, hi = float(np.min(e[m])), float(np.max(e[m]))
    pad = max(0.15 * (hi - lo), 2.0)
    return lo - pad, hi + pad


def _temperature_limits(series: PlotSeries) -> tuple[float, float] | None:
    """y-limits of the temperature panel from T, T̂ and T_set inside the window (the
    plunge's heating from room temperature would flatten the weld's course)."""
    parts = []
    for t, v in ((series.T_time_s, series.T_c), (series.time_s, series.T_hat_c),
                 (series.time_s, series.T_set_c)):
        if v is not None:
            m = (t >= series.window[0]) & (t <= series.window[1])
            vv = np.asarray(v, dtype=float)[m]
            parts.append(vv[np.isfinite(vv)])
    vals = np.concatenate(parts) if parts else np.empty(0)
    if not vals.size:
        return None
    lo, hi = float(vals.min()), float(vals.max())
    pad = max(0.25 * (hi - lo), 10.0)
    return lo - pad, hi + pad


def saturation_spans(series: PlotSeries, n_min_rpm: float, n_max_rpm: float, *,
                     tol_rpm: float = SATURATION_TOL_RPM) -> tuple[tuple[float, float], ...]:
    """Time intervals [s] with the controller on and n_set at n_min or n_max (within
    *tol_rpm* [1/min]), the samples :func:`fswlog.stats.control_performance` counts as
    saturated, on the figure's (decimated) clock: from the first saturated sample to
    the sample after the last (its period included)."""
    if series.n_set_rpm is None:
        return ()
    t = series.time_s
    on = np.zeros(t.size, dtype=bool)
    for a, b in series.active_spans:
        on |= (t >= a) & (t <= b)
    ns = np.asarray(series.n_set_rpm, dtype=float)
    with np.errstate(invalid="ignore"):
        sat = on & np.isfinite(ns) & ((ns <= n_min_rpm + tol_rpm) | (ns >= n_max_rpm - tol_rpm))
    return tuple((float(t[s]), float(t[min(e, t.size - 1)])) for s, e in runs(sat))


def _draw_steps(ax_t: Any, steps: Sequence[stats.StepStats]) -> None:
    """Each step's steady window shaded; where T and T̂ settle, marked at their steady
    values."""
    for i, s in enumerate(steps):
        _span(ax_t, s.steady_start_s, s.steady_end_s, "steady",
              "steady window" if i == 0 else None, zorder=0.5)
    for key, time_of, level, marker in (
            ("T", "settling_time_T_s", "T_after_c", "v"),
            ("T_hat", "settling_time_T_hat_s", "T_hat_after_c", "^")):
        xs = [s.step_time_s + getattr(s, time_of) for s in steps]
        ys = [getattr(s, level) for s in steps]
        ok = [math.isfinite(x) and math.isfinite(y) for x, y in zip(xs, ys, strict=True)]
        if any(ok):
            ax_t.plot([x for x, k in zip(xs, ok, strict=True) if k],
                      [y for y, k in zip(ys, ok, strict=True) if k], ls="none",
                      marker=marker, ms=4.5, mfc="white", mec=LINES[key].color, mew=1.0,
                      zorder=6, label=f"{SYMBOLS[key]} settled")


def _draw_control(ax_t: Any, ax_e: Any, ax_n: Any, series: PlotSeries,
                  marks: ControlMarks) -> None:
    """Evaluation window, the band T_set ± max|T − T_set| over it, T̂ + T_corr, the
    saturation intervals and the speed limits."""
    cs = marks.control
    a, b = cs.settled_start_s, cs.settled_end_s
    if math.isfinite(a) and math.isfinite(b) and b > a:
        for ax in (ax_t, ax_e):
            _span(ax, a, b, "evaluation", "evaluation window" if ax is ax_t else None,
                  zorder=0.5)
        dev = cs.deviation_T_max_abs_k
        if series.T_set_c is not None and math.isfinite(dev):
            m = (series.time_s >= a) & (series.time_s <= b)
            ts = np.asarray(series.T_set_c, dtype=float)[m]
            color, alpha, _h = SPANS["band"]
            ax_t.fill_between(series.time_s[m], ts - dev, ts + dev, facecolor=color,
                              alpha=alpha, lw=0, zorder=0.8,
                              label=f"{SYMBOLS['T_set']} ± max|{SYMBOLS['T']} − "
                                    f"{SYMBOLS['T_set']}| = {dev:.1f} K")
            for sign in (-1.0, 1.0):
                ax_t.plot(series.time_s[m], ts + sign * dev, **LINES["band"].kwargs())
    if cs.T_corr_applied:
        ax_t.plot(series.time_s, series.T_hat_c + cs.T_corr_k,
                  label=f"{SYMBOLS['T_hat']} + {SYMBOLS['T_corr']} "
                        f"({SYMBOLS['T_corr']} = {cs.T_corr_k:g} K)",
                  **LINES["T_controlled"].kwargs())
    for i, (s0, s1) in enumerate(saturation_spans(series, marks.n_min_rpm, marks.n_max_rpm)):
        _span(ax_n, s0, s1, "saturation",
              f"{SYMBOLS['n_set']} at its limit" if i == 0 else None, zorder=0.6)
    lim = LINES["window"]
    for v in (marks.n_min_rpm, marks.n_max_rpm):
        lo, hi = ax_n.get_ylim()
        if lo - 0.05 * (hi - lo) <= v <= hi + 0.05 * (hi - lo):
            ax_n.axhline(v, color=lim.color, ls=lim.linestyle, lw=lim.linewidth, zorder=1)


def experiment_figure(series: PlotSeries, *, steps: Sequence[stats.StepStats] = (),
                      control: ControlMarks | None = None) -> Any:
    """One weld over time (like the paper's Figs. 4–6) as a matplotlib ``Figure``.

    Panels: temperature [°C] (T at its native samples, T̂, T_set), error T̂ − T [K] at
    the evaluated samples, spindle speed [1/min] (n_set as steps over the measured n).
    Phases shaded, a window other than the weld phase dotted, controller switch-on
    dashed, n_set steps as thin lines. *steps* (:func:`fswlog.stats.step_response`)
    adds the steady windows and settling marks; *control* the evaluation window,
    deviation band, T̂ + T_corr (if T_corr ≠ 0) and saturation intervals. The caption
    line is ``series.id`` and ``series.subtitle``.
    """
    with style.rc_context():
        fig = style.figure(style.FULL_WIDTH_IN, EXPERIMENT_HEIGHT_IN)
        ax_t, ax_e, ax_n = fig.subplots(3, 1, sharex=True, height_ratios=[3, 1.4, 1.8])
        for i, ax in enumerate((ax_t, ax_e, ax_n)):
            _marks(ax, series, labels=i == 0)
            ax.grid(True)
        ax_t.plot(series.T_time_s, series.T_c, label=f"{SYMBOLS['T']} (thermocouple)",
                  **LINES["T"].kwargs())
        ax_t.plot(series.time_s, series.T_hat_c, label=_symbolic(series.T_hat_label),
                  **LINES["T_hat"].kwargs())
        if series.T_set_c is not None:
            ax_t.plot(series.time_s, series.T_set_c, label=SYMBOLS["T_set"],
                      **LINES["T_set"].kwargs())
        if steps:
            _draw_steps(ax_t, steps)
        tlim = _temperature_limits(series)
        if tlim is not None:
            ax_t.set_ylim(*tlim)
        ax_t.set_ylabel(axis_label("temperature", "°C"))
        ax_e.plot(series.error_time_s, series.error_k, **LINES["error"].kwargs())
        ax_e.axhline(0.0, color="k", lw=0.5, zorder=1)
        lim = _error_limits(series)
        if lim is not None:
            ax_e.set_ylim(*lim)
        ax_e.set_ylabel(axis_label("error", "K", "error"))
        if series.n_rpm is not None:
            ax_n.plot(series.time_s, series.n_rpm, label=f"{SYMBOLS['n']} (measured)",
                      **LINES["n"].kwargs())
        if series.n_set_rpm is not None:
            ax_n.plot(series.time_s, series.n_set_rpm, drawstyle="steps-post",
                      label=_symbolic(series.n_set_label), **LINES["n_set"].kwargs())
        ax_n.set_ylabel(axis_label("spindle speed", "1/min"))
        ax_n.set_xlabel(axis_label("time", "s", "t"))
        if control is not None:
            _draw_control(ax_t, ax_e, ax_n, series, control)
        ax_t.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, frameon=False,
                    borderaxespad=0.2, handlelength=2.6)
        if ax_n.get_legend_handles_labels()[0]:
            ax_n.legend(loc="lower right", ncol=3, handlelength=2.6)
        fig.suptitle(series.id + (f" — {series.subtitle}" if series.subtitle else ""))
    return fig


def plot_experiment(series: PlotSeries, base: str | os.PathLike[str],
                    formats: Sequence[str] = ("png",), *,
                    steps: Sequence[stats.StepStats] = (),
                    control: ControlMarks | None = None) -> list[str]:
    """:func:`experiment_figure` written as ``<base>.<format>`` per format; returns the
    written paths."""
    return style.save(experiment_figure(series, steps=steps, control=control), base, formats)


def _values(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([math.nan if r.get(key) is None else float(r[key]) for r in rows])


def short_ids(ids: Sequence[str]) -> tuple[list[str], str]:
    """Experiment ids without the prefix and suffix they all share (cut at ``-``,
    ``_``, ``.`` or a space), and the pattern that was removed (``paper-exp-…-simulated``;
    empty if nothing was)."""
    if len(ids) < 2:
        return list(ids), ""
    seps = "-_. "
    pre = os.path.commonprefix(list(ids))
    pre = pre[:max((pre.rfind(c) for c in seps), default=-1) + 1]
    rev = [s[len(pre):][::-1] for s in ids]
    suf = os.path.commonprefix(rev)
    suf = suf[:max((suf.rfind(c) for c in seps), default=-1) + 1][::-1]
    out = [s[len(pre):len(s) - len(suf)] for s in ids]
    if not pre and not suf or any(not s for s in out) or len(set(out)) < len(out):
        return list(ids), ""
    return out, f"{pre}…{suf}"


def _tick(row: dict[str, Any], short: str) -> str:
    v, f = row.get("welding_speed_mm_min"), row.get("axial_force_n")
    vs = "–" if v is None else f"{float(v):.0f}"
    fs = "–" if f is None else f"{float(f) / 1000.0:.1f}"
    return f"{short}\n{vs}\n{fs}"


def campaign_figure(rows: Sequence[dict[str, Any]], *, kelvin: bool = False,
                    window_text: str = "weld phase") -> Any:
    """RMSPE [%] and mean error T̂ − T [K] (± its standard deviation) per experiment as
    bars, each experiment labelled with its id, v [mm/min] and F_z [kN]; the mean of
    the experiments as a dashed line and (T in °C) the paper's 8 % bound; a matplotlib
    ``Figure``.

    *rows* are :func:`fswlog.report.rows` of an ``rmspe`` report (the mean row is used
    for the lines only); *window_text* names the window in the title.
    """
    exps = [r for r in rows if r.get("row_type") == "experiment"]
    mean = next((r for r in rows if r.get("row_type") == "mean_of_experiments"), None)
    short, removed = short_ids([str(r["id"]) for r in exps])
    x = np.arange(len(exps))
    with style.rc_context():
        width = max(style.FULL_WIDTH_IN, 0.42 * len(exps) + 1.5)
        fig = style.figure(width, CAMPAIGN_HEIGHT_IN)
        ax_r, ax_b = fig.subplots(2, 1, sharex=True)
        rm = _values(exps, "rmspe_percent")
        bars = ax_r.bar(x, np.nan_to_num(rm), width=0.6, color=style.BARS["rmspe"],
                        edgecolor="k", linewidth=0.4, zorder=2)
        ax_r.bar_label(bars, labels=["–" if not math.isfinite(v) else f"{v:.2f}" for v in rm],
                       fontsize=style.FONT_SIZE_PT - 2, padding=1.5)
        ax_r.set_ylabel(axis_label("RMSPE" + (" (T + 273.15 K)" if kelvin else ""), "%"))
        top = float(np.nanmax(rm)) if np.isfinite(rm).any() else 1.0
        if not kelvin:
            b = LINES["bound"]
            ax_r.axhline(RMSPE_BOUND_PERCENT, color=b.color, ls=b.linestyle, lw=b.linewidth,
                         zorder=b.zorder, label=f"{RMSPE_BOUND_PERCENT:g} % (paper's bound)")
            top = max(top, RMSPE_BOUND_PERCENT)
        ax_r.set_ylim(0.0, 1.18 * top)
        bias = _values(exps, "bias_k")
        std = _values(exps, "std_k")
        colours = [style.BARS["positive"] if bv > 0 else style.BARS["negative"]
                   for bv in np.nan_to_num(bias)]
        ax_b.bar(x, np.nan_to_num(bias), width=0.6, yerr=np.nan_to_num(std), capsize=2.5,
                 color=colours, edgecolor="k", linewidth=0.4, zorder=2,
                 error_kw={"elinewidth": 0.7, "capthick": 0.7})
        ax_b.axhline(0.0, color="k", lw=0.6)
        ax_b.set_ylabel(axis_label("mean error", "K", "error") + " ± std")
        if mean is not None:
            m = LINES["mean"]
            for ax, key, unit, digits in ((ax_r, "rmspe_percent", "%", 2),
                                          (ax_b, "bias_k", "K", 1)):
                if mean.get(key) is not None:
                    ax.axhline(float(mean[key]), color=m.color, ls=m.linestyle, lw=m.linewidth,
                               zorder=m.zorder,
                               label=f"mean of experiments {float(mean[key]):.{digits}f} {unit}")
        for ax in (ax_r, ax_b):
            ax.grid(True, axis="y", zorder=0)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best", ncol=2)
        ax_b.set_xticks(x, [_tick(r, s) for r, s in zip(exps, short, strict=True)])
        ax_b.set_xlim(-0.75, max(len(exps), 1) - 0.25)
        ax_b.set_xlabel(f"experiment{f' ({removed})' if removed else ''} / "
                        f"{axis_label('welding speed', 'mm/min', 'v')} / "
                        f"{axis_label('axial force', 'kN', 'F_z')}")
        fig.suptitle(f"Soft sensor over the campaign ({window_text}): "
                     f"{SYMBOLS['T_hat']} against {SYMBOLS['T']}")
    return fig


def plot_campaign(rows: Sequence[dict[str, Any]], base: str | os.PathLike[str],
                  formats: Sequence[str] = ("png",), *, kelvin: bool = False,
                  window_text: str = "weld phase") -> list[str]:
    """:func:`campaign_figure` written as ``<base>.<format>`` per format; returns the
    written paths."""
    return style.save(campaign_figure(rows, kelvin=kelvin, window_text=window_text), base,
                      formats)


def sweep_figure(base: str | os.PathLike[str] | None, x_values: Sequence[float],
                 values: Any, *, x_label: str, value_label: str,
                 y_values: Sequence[float] | None = None, y_label: str | None = None,
                 title: str = "", formats: Sequence[str] = ("png",),
                 best: tuple[float, float] | float | None = None,
                 bound: float | None = None, value_format: str = "{:.3g}") -> Any:
    """A parameter sweep's result, in the style of the report figures.

    Parameters
    ----------
    base
        Output path without the ending; ``<base>.<format>`` is written per format.
        None: nothing is written, the matplotlib ``Figure`` is returned.
    x_values
        The swept values of the first parameter (the x axis). [its unit]
    values
        The result per sweep point: shape ``(len(x_values),)`` for a line, or
        ``(len(y_values), len(x_values))`` for a heat map (row i = ``y_values[i]``).
        Non-finite values are sweep points without a result (a gap, a blank cell).
    x_label, y_label, value_label
        Axis labels with their units, e.g. ``style.axis_label("gain K_i", "1/s")`` and
        ``style.axis_label("RMSPE", "%")``; *value_label* labels the y axis of a line
        or the colour bar of a heat map.
    y_values
        The swept values of the second parameter (heat map); None for a line.
    title
        The caption line.
    formats
        Figure formats, a subset of :data:`fswlog.style.FORMATS`.
    best
        A sweep point to mark: ``x`` (line) or ``(x, y)`` (heat map).
    bound
        A horizontal bound on the line (e.g. the 8 % RMSPE bound); not drawn on a heat
        map.
    value_format
        How a heat map's cells print their value (up to 144 cells), e.g. ``"{:.2f}"``.

    Returns
    -------
    list of str or Figure
        The written paths; the ``Figure`` if *base* is None.

    Raises
    ------
    fswlog.errors.ParameterError
        If the shape of *values* does not match the axes.
    """
    x = np.asarray(x_values, dtype=float)
    v = np.asarray(values, dtype=float)
    with style.rc_context():
        if y_values is None:
            if v.shape != x.shape:
                raise ParameterError(f"sweep values of shape {v.shape} for {x.size} x values")
            fig = style.figure(style.HALF_WIDTH_IN * 1.4, 2.8)
            ax = fig.subplots()
            s = LINES["T_hat"]
            ax.plot(x, v, color=s.color, lw=s.linewidth, marker="o", ms=3.5, zorder=3)
            if bound is not None:
                b = LINES["bound"]
                ax.axhline(bound, color=b.color, ls=b.linestyle, lw=b.linewidth,
                           label=f"bound {bound:g}")
            if best is not None and not isinstance(best, tuple):
                i = int(np.argmin(np.abs(x - float(best))))
                ax.plot([x[i]], [v[i]], ls="none", marker="o", ms=7, mfc="none",
                        mec=style.PALETTE["vermillion"], mew=1.2, zorder=4, label="best")
            ax.set_xlabel(x_label)
            ax.set_ylabel(value_label)
            ax.grid(True)
            if ax.get_legend_handles_labels()[0]:
                ax.legend()
        else:
            y = np.asarray(y_values, dtype=float)
            if v.shape != (y.size, x.size):
                raise ParameterError(f"sweep values of shape {v.shape} for {y.size} × "
                                     f"{x.size} (y × x) sweep points")
            fig = style.figure(style.HALF_WIDTH_IN * 1.6, 3.2)
            ax = fig.subplots()
            masked = np.ma.masked_invalid(v)
            im = ax.imshow(masked, origin="lower", aspect="auto", cmap=style.COLORMAP,
                           interpolation="nearest")
            cb = fig.colorbar(im, ax=ax)
            cb.set_label(value_label)
            if v.size <= 144:
                finite = v[np.isfinite(v)]
                mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
                for (i, j), val in np.ndenumerate(v):
                    if math.isfinite(val):
                        ax.text(j, i, value_format.format(val), ha="center", va="center",
                                fontsize=style.FONT_SIZE_PT - 2,
                                color="k" if val > mid else "w")
            ax.set_xticks(np.arange(x.size), [f"{xv:g}" for xv in x])
            ax.set_yticks(np.arange(y.size), [f"{yv:g}" for yv in y])
            if isinstance(best, tuple):
                j = int(np.argmin(np.abs(x - best[0])))
                i = int(np.argmin(np.abs(y - best[1])))
                ax.add_patch(_rectangle(j - 0.5, i - 0.5))
            ax.set_xlabel(x_label)
            ax.set_ylabel(y_label or "")
        if title:
            fig.suptitle(title)
    return fig if base is None else style.save(fig, base, formats)


def _rectangle(x0: float, y0: float) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), 1.0, 1.0, fill=False, edgecolor=style.PALETTE["vermillion"],
                     lw=1.6, label="best")


__all__ = ["RMSPE_BOUND_PERCENT", "SATURATION_TOL_RPM", "PlotSeries", "ControlMarks",
           "require_matplotlib", "saturation_spans", "short_ids", "experiment_figure",
           "plot_experiment", "campaign_figure", "plot_campaign", "sweep_figure"]
