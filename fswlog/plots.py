"""Figures of the reports (``fswlog report ... --plot DIR``), like Figs. 4–6 of the paper.

- :func:`plot_experiment` — one weld over time: measured T and T̂ (and T_set), the error
  T̂ − T at the evaluated samples, n_set (and the measured n); the phases shaded, the
  evaluation window and the controller's activation marked.
- :func:`plot_campaign` — RMSPE and mean error T̂ − T per experiment.

matplotlib is optional (``pip install 'fswlog[plot]'``) and imported only inside these
functions. The figures are drawn on matplotlib's Agg canvas directly (no pyplot, no
global backend switch), so they work headless and leave a notebook's backend alone.

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh, "Torque-Based Temperature Control in
Friction Stir Welding by Using a Digital Twin", Metals 10(7):914, 2020,
doi:10.3390/met10070914 — Figs. 4–6.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FswlogError
from .outputs import atomic_path
from .phases import Phases

#: Shading of the weld phases (light colours, drawn behind the lines).
PHASE_COLOURS = {"plunge": "#f4cccc", "dwell": "#fff2cc", "weld": "#d9ead3",
                 "retract": "#cfe2f3"}
DPI = 100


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


def require_matplotlib() -> tuple[Any, Any]:
    """matplotlib's ``Figure`` and the Agg canvas class.

    Raises
    ------
    FswlogError
        If matplotlib is not installed, with the command that installs it.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise FswlogError("figures need matplotlib, which is not installed: "
                          "pip install 'fswlog[plot]'") from err
    return Figure, FigureCanvasAgg


def _save(fig: Any, canvas_cls: Any, path: str) -> None:
    """Render on the Agg canvas and write the PNG atomically
    (:func:`fswlog.outputs.atomic_path`; figures of the same name are overwritten)."""
    canvas_cls(fig)
    with atomic_path(path, force=True, what=" the figure") as tmp, open(tmp, "xb") as f:
        fig.savefig(f, format="png", dpi=DPI, metadata={"Software": None})


def _shade(ax: Any, series: PlotSeries, *, labels: bool) -> None:
    ph = series.phases
    for name in ("plunge", "dwell", "weld", "retract"):
        iv = getattr(ph, name)
        if iv is not None:
            ax.axvspan(iv[0], iv[1], color=PHASE_COLOURS[name], alpha=0.6, lw=0,
                       zorder=0, label=name if labels else None)
    w = series.window
    if (w[0], w[1]) != (ph.weld[0], ph.weld[1]):
        for x in w:
            ax.axvline(x, color="k", ls=":", lw=1.0, zorder=1,
                       label="window" if labels and x == w[0] else None)
    for i, (a, _b) in enumerate(series.active_spans):
        ax.axvline(a, color="tab:purple", ls="--", lw=1.2, zorder=1,
                   label="controller on" if labels and i == 0 else None)
    for i, ts in enumerate(series.step_times_s):
        ax.axvline(ts, color="0.4", ls="-", lw=0.6, alpha=0.6, zorder=1,
                   label="n_set step" if labels and i == 0 else None)


def _error_limits(series: PlotSeries) -> tuple[float, float] | None:
    """y-limits of the error panel from the errors inside the window (the plunge's
    errors would dwarf them)."""
    t, e = series.error_time_s, series.error_k
    m = (t >= series.window[0]) & (t <= series.window[1])
    if not m.any():
        return None
    lo, hi = float(np.min(e[m])), float(np.max(e[m]))
    pad = max(0.15 * (hi - lo), 2.0)
    return lo - pad, hi + pad


def plot_experiment(series: PlotSeries, path: str | os.PathLike[str]) -> None:
    """One weld over time (like the paper's Figs. 4–6), written as PNG to *path*.

    Panels: temperature (measured T at its native samples, T̂, T_set), error T̂ − T at
    the evaluated samples, spindle speed (n_set, measured n). Phases shaded (plunge,
    dwell, weld, retract), a window other than the weld phase dotted, controller
    activation dashed, n_set steps as thin lines.
    """
    Figure, Canvas = require_matplotlib()
    fig = Figure(figsize=(11, 8.5), layout="constrained")
    ax_t, ax_e, ax_n = fig.subplots(3, 1, sharex=True, height_ratios=[3, 1.6, 1.8])
    for i, ax in enumerate((ax_t, ax_e, ax_n)):
        _shade(ax, series, labels=i == 0)
        ax.grid(True, lw=0.3, alpha=0.6)
    ax_t.plot(series.time_s, series.T_hat_c, color="tab:blue", lw=0.8, label=series.T_hat_label)
    ax_t.plot(series.T_time_s, series.T_c, color="tab:red", lw=0.8, marker=".", ms=1.5,
              label="T (thermocouple)")
    if series.T_set_c is not None:
        ax_t.plot(series.time_s, series.T_set_c, color="k", lw=0.8, ls="--", label="T_set")
    ax_t.set_ylabel("temperature [°C]")
    ax_t.legend(loc="lower right", fontsize=7, ncol=3)
    ax_e.plot(series.error_time_s, series.error_k, color="tab:green", lw=0.6, marker=".",
              ms=1.5)
    ax_e.axhline(0.0, color="k", lw=0.6)
    lim = _error_limits(series)
    if lim is not None:
        ax_e.set_ylim(*lim)
    ax_e.set_ylabel("T̂ − T [K]")
    if series.n_rpm is not None:
        ax_n.plot(series.time_s, series.n_rpm, color="0.6", lw=0.6, label="n (measured)")
    if series.n_set_rpm is not None:
        ax_n.plot(series.time_s, series.n_set_rpm, color="tab:orange", lw=1.0,
                  label=series.n_set_label)
    if series.n_rpm is not None or series.n_set_rpm is not None:
        ax_n.legend(loc="lower right", fontsize=7)
    ax_n.set_ylabel("spindle speed [1/min]")
    ax_n.set_xlabel("time [s]")
    title = series.id + (f" — {series.subtitle}" if series.subtitle else "")
    fig.suptitle(title, fontsize=10)
    _save(fig, Canvas, os.fspath(path))


def _values(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([math.nan if r.get(key) is None else float(r[key]) for r in rows])


def plot_campaign(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
                  kelvin: bool = False, window_text: str = "weld phase") -> None:
    """RMSPE and mean error T̂ − T (± its standard deviation) per experiment, with the
    mean of the experiments as a line; written as PNG to *path*.

    *rows* are :func:`fswlog.report.rows` of an ``rmspe`` report (campaign rows are
    used for the lines only); *window_text* names the window in the title.
    """
    Figure, Canvas = require_matplotlib()
    exps = [r for r in rows if r.get("row_type") == "experiment"]
    mean = next((r for r in rows if r.get("row_type") == "mean_of_experiments"), None)
    labels = [str(r["id"]) for r in exps]
    x = np.arange(len(exps))
    fig = Figure(figsize=(max(6.0, 0.7 * len(exps) + 3.0), 6.5), layout="constrained")
    ax_r, ax_b = fig.subplots(2, 1, sharex=True)
    rm = _values(exps, "rmspe_percent")
    ax_r.bar(x, np.nan_to_num(rm), width=0.6, color="tab:blue")
    ax_r.set_ylabel(("RMSPE (Kelvin variant)" if kelvin else "RMSPE, T in °C") + " [%]")
    bias = _values(exps, "bias_k")
    std = _values(exps, "std_k")
    ax_b.bar(x, np.nan_to_num(bias), width=0.6, yerr=np.nan_to_num(std), capsize=3,
             color=["tab:red" if b > 0 else "tab:green" for b in np.nan_to_num(bias)])
    ax_b.axhline(0.0, color="k", lw=0.6)
    ax_b.set_ylabel("mean error T̂ − T [K] (± std)")
    if mean is not None:
        for ax, key in ((ax_r, "rmspe_percent"), (ax_b, "bias_k")):
            if mean.get(key) is not None:
                ax.axhline(float(mean[key]), color="k", ls="--", lw=0.8,
                           label=f"mean of experiments {float(mean[key]):.2f}")
                ax.legend(fontsize=7)
    for ax in (ax_r, ax_b):
        ax.grid(True, axis="y", lw=0.3, alpha=0.6)
    ax_b.set_xticks(x, labels, rotation=45, ha="right", fontsize=7)
    ax_b.set_xlim(-0.75, max(len(exps), 1) - 0.25)
    fig.suptitle(f"Soft sensor over the campaign ({window_text})", fontsize=10)
    _save(fig, Canvas, os.fspath(path))


__all__ = ["PHASE_COLOURS", "PlotSeries", "require_matplotlib", "plot_experiment",
           "plot_campaign"]
