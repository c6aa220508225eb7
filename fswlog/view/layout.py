"""The default blueprint: per experiment the paper's panels left, information and
internals right; several experiments as a tab each (``rrb.Tabs``). Views name their
entities explicitly (``auto_views`` off)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .paths import TIME_TIMELINE
from .records import PreparedLog, Series
from .styles import PANEL_BY_KEY, PANELS, Panel

if TYPE_CHECKING:  # pragma: no cover
    import rerun.blueprint as rrb


def _y_samples(s: Series) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], values) the y range of *s* is taken from: its own samples, or in a
    long log its min/max envelope (``Series.y_values``)."""
    if s.y_values is not None and s.y_time_s is not None:
        return s.y_time_s, s.y_values
    return s.time_s, s.values


def _y_range(panel: Panel, series: Sequence[Series],
             window: tuple[float, float] | None) -> tuple[float, float] | None:
    """The y range of a view: flags 0–1; the error symmetric, 1.2 × its 99th percentile
    |T̂ − T| in the weld phase (at least ±5 K); other views the full range of the logged
    series and the 1st–99th percentiles of the replayed ones (an observer's start-up
    transient does not squash the plot), 5 % margin, from zero for magnitudes near it.
    A long log's series give their min/max envelopes (:func:`_y_samples`)."""
    if panel.y == "flag":
        return (-0.05, 1.05)
    if panel.y == "error":
        parts = []
        for s in series:
            t, v = _y_samples(s)
            m = np.isfinite(v)
            if window is not None and np.any(m & (t >= window[0]) & (t <= window[1])):
                m &= (t >= window[0]) & (t <= window[1])
            parts.append(np.abs(v[m]))
        a = np.concatenate(parts) if parts else np.array([])
        if not a.size:
            return None
        b = max(5.0, 1.2 * float(np.percentile(a, 99)))
        return (-b, b)
    lows, highs = [], []
    for s in series:
        if not s.visible:
            continue
        v = _y_samples(s)[1]
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        if s.replayed:
            lo_s, hi_s = np.percentile(v, [1.0, 99.0])
        else:
            lo_s, hi_s = v.min(), v.max()
        lows.append(float(lo_s))
        highs.append(float(hi_s))
    if not lows:
        return None
    lo_d, hi_d = min(lows), max(highs)
    pad = 0.05 * (hi_d - lo_d) if hi_d > lo_d else max(1.0, 0.05 * abs(hi_d))
    lo, hi = lo_d - pad, hi_d + pad
    if lo_d >= 0 and lo < 0.3 * (hi - lo):
        lo = 0.0  # non-negative data starting near zero: start the axis at zero
    return (lo, hi)


def experiment_layout(p: PreparedLog) -> rrb.Container:
    """The layout of one weld: the paper's panels left, information and internals right."""
    import rerun.blueprint as rrb

    by_panel: dict[str, list[Series]] = {}
    for s in p.series:
        by_panel.setdefault(s.panel, []).append(s)
    views: dict[str, list[rrb.TimeSeriesView]] = {"main": [], "internals": [], "motion": []}
    for panel in PANELS:
        members = by_panel.get(panel.key)
        if not members:
            continue
        rng = _y_range(panel, members, p.weld_window)
        views[panel.place].append(rrb.TimeSeriesView(
            origin=f"/{p.root}", contents=[f"/{p.root}/{s.leaf}" for s in members],
            name=panel.title, axis_y=rrb.ScalarAxis(range=rng) if rng else None,
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True)))
    info = rrb.Vertical(
        rrb.TextDocumentView(origin=f"/{p.root}/info", contents="$origin", name="Experiment"),
        rrb.TextLogView(origin=f"/{p.root}/events", contents="$origin",
                        name="Phases and controller"),
        row_shares=[3, 1], name="Info")
    side: list[rrb.Container | rrb.View] = [info]
    if views["internals"]:
        side.append(rrb.Vertical(*views["internals"], name="Internals"))
    if views["motion"]:
        side.append(rrb.Vertical(*views["motion"], name="Motion"))
    side.append(rrb.TextDocumentView(origin=f"/{p.root}/parameters", contents="$origin",
                                     name="Parameters"))
    right = rrb.Tabs(*side, active_tab=0, name="Details")
    if not views["main"]:
        return rrb.Horizontal(right, name=p.title)
    tall = PANEL_BY_KEY["temperature"].title
    shares = [2.0 if v.name == tall else 1.0 for v in views["main"]]
    main = rrb.Vertical(*views["main"], row_shares=shares, name="Figures")
    return rrb.Horizontal(main, right, column_shares=[3, 1], name=p.title)


def blueprint(prepared: Sequence[PreparedLog],
              layouts: Sequence[rrb.Container] | None = None) -> rrb.Blueprint:
    """The default blueprint: one experiment's layout, or a tab per experiment.
    *layouts*: the :func:`experiment_layout` of each of *prepared*, if already made (a
    stream makes each as its weld arrives)."""
    import rerun.blueprint as rrb

    layouts = (list(layouts) if layouts is not None
               else [experiment_layout(p) for p in prepared])
    root = layouts[0] if len(layouts) == 1 else rrb.Tabs(*layouts, active_tab=0,
                                                         name="Campaign")
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIME_TIMELINE, state="expanded"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"),
                         auto_views=False, auto_layout=False)
