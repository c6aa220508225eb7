"""Tests of fswlog.plots: the artists of each figure kind, the sweep figure, and
matplotlib's absence as one clear error."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from fswlog import plots, report
from fswlog.errors import FswlogError, ParameterError
from tests.report.builders import control_log, hand_log, step_log, write


@pytest.fixture
def no_matplotlib(monkeypatch):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends",
                 "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)


def test_missing_matplotlib_message(no_matplotlib, tmp_path):
    with pytest.raises(FswlogError, match=r"pip install 'fswlog\[plot\]'"):
        plots.require_matplotlib()
    # the report fails before doing the work, not after it
    with pytest.raises(FswlogError, match="matplotlib, which is not installed"):
        report.rmspe([write(hand_log(), tmp_path / "a.mcap")], plot=True)


def _legend(ax) -> list[str]:
    leg = ax.get_legend()
    assert leg is not None
    return [t.get_text() for t in leg.get_texts()]


def _span_labels(ax) -> list[str]:
    return [p.get_label() for p in ax.patches if not p.get_label().startswith("_")]


def test_step_figure_draws_steady_windows_and_settling(tmp_path):
    f = report.steps([write(step_log(), tmp_path / "s.mcap")], plot=True).files[0]
    fig = plots.experiment_figure(f.series, steps=f.steps)
    ax_t, ax_e, ax_n = fig.axes
    labels = _legend(ax_t)
    for text in ("$T$ (thermocouple)", r"$\hat{T}$ (replay)", "weld phase", "steady window",
                 r"$n_\mathrm{set}$ step", r"$\hat{T}$ settled"):
        assert text in labels, text
    assert "steady window" in _span_labels(ax_t)
    steady = [p for p in ax_t.patches if p.get_label() == "steady window"]
    assert len(steady) == len(f.steps) == 1
    # n_set as steps, drawn under the measured n where logged; units on every axis
    (n_set,) = [ln for ln in ax_n.get_lines() if ln.get_label().startswith(r"$n_\mathrm")]
    assert n_set.get_drawstyle() == "steps-post"
    for ax, unit in ((ax_t, "[°C]"), (ax_e, "[K]"), (ax_n, "[1/min]")):
        assert ax.get_ylabel().endswith(unit)
    assert ax_n.get_xlabel() == "time $t$ [s]"
    assert "RMSPE" not in fig._suptitle.get_text() and "1 n_set step" in fig._suptitle.get_text()


def test_rmspe_figure_has_the_caption_line(tmp_path):
    f = report.rmspe([write(hand_log(), tmp_path / "h.mcap")], plot=True).files[0]
    fig = plots.experiment_figure(f.series)
    assert fig._suptitle.get_text() == ("hand-01 — RMSPE 1.96 % (T in °C), mean error 2.1 K, "
                                        "n = 14")


def test_control_figure_draws_window_band_t_corr_and_saturation(tmp_path):
    f = report.control([write(control_log(), tmp_path / "c.mcap")], plot=True).files[0]
    # n_min at the dip of n_set to 450 1/min (6.0–6.5 s): saturated there
    marks = plots.ControlMarks(f.control, n_min_rpm=450.0, n_max_rpm=3000.0)
    assert plots.saturation_spans(f.series, 450.0, 3000.0) == ((6.0, 6.5),)
    fig = plots.experiment_figure(f.series, control=marks)
    ax_t, ax_e, ax_n = fig.axes
    labels = _legend(ax_t)
    assert "controller on" in labels and "evaluation window" in labels
    assert any(t.startswith(r"$T_\mathrm{set}$ ± max|$T$ − $T_\mathrm{set}$| = 5.0 K")
               for t in labels)
    assert r"$\hat{T}$ + $T_\mathrm{corr}$ ($T_\mathrm{corr}$ = -3 K)" in labels
    assert r"$n_\mathrm{set}$ at its limit" in _legend(ax_n)
    assert "$n$ (measured)" not in _legend(ax_n)  # the log has no measured n
    assert any(p.get_x() == f.control.settled_start_s == 15.0 for p in ax_e.patches)


def test_campaign_figure_bars_axis_labels_and_bound(tmp_path):
    paths = [write(hand_log(exp_id=f"hand-{i:02d}-x", offset_k=5.0 * i), tmp_path / f"{i}.mcap")
             for i in (1, 2)]
    rep = report.rmspe(paths)
    fig = plots.campaign_figure(report.rows(rep))
    ax_r, ax_b = fig.axes
    assert len(ax_r.patches) == 2 and len(ax_b.patches) == 2
    assert "8 % (paper's bound)" in _legend(ax_r)
    assert [t.get_text() for t in ax_b.get_xticklabels()] == ["01\n200\n7.8", "02\n200\n7.8"]
    assert ax_b.get_xlabel() == ("experiment (hand-…-x) / welding speed $v$ [mm/min] / "
                                 "axial force $F_z$ [kN]")
    assert ax_r.get_ylabel() == "RMSPE [%]"
    kelvin = plots.campaign_figure(report.rows(report.rmspe(paths, kelvin=True)), kelvin=True)
    assert "8 % (paper's bound)" not in _legend(kelvin.axes[0])


@pytest.mark.parametrize("ids, short, removed", [
    (["paper-exp-01-simulated", "paper-exp-12-simulated"], ["01", "12"],
     "paper-exp-…-simulated"),
    (["a", "b"], ["a", "b"], ""),
    (["exp1", "exp1"], ["exp1", "exp1"], ""),
    (["only-one"], ["only-one"], ""),
    (["x-1", "x-1-b"], ["1", "1-b"], "x-…"),
])
def test_short_ids(ids, short, removed):
    assert plots.short_ids(ids) == (short, removed)


def test_sweep_heat_map_and_line(tmp_path):
    x, y = [0.05, 0.1, 0.15], [500.0, 1000.0]
    v = np.array([[3.0, 2.5, np.nan], [2.0, 1.5, 1.8]])
    fig = plots.sweep_figure(None, x, v, y_values=y, x_label="K_p [1]", y_label="K_i [1/s]",
                             value_label="RMSPE [%]", best=(0.1, 1000.0))
    ax = fig.axes[0]
    assert len(ax.images) == 1 and fig.axes[1].get_ylabel() == "RMSPE [%]"
    assert [t.get_text() for t in ax.texts] == ["3", "2.5", "2", "1.5", "1.8"]
    assert [p.get_label() for p in ax.patches] == ["best"]
    written = plots.sweep_figure(tmp_path / "line", x, [3.0, 2.0, 2.5], x_label="K_p [1]",
                                 value_label="RMSPE [%]", bound=8.0, best=0.1,
                                 formats=("png", "svg", "pdf"))
    assert [p.rsplit(".", 1)[1] for p in written] == ["png", "svg", "pdf"]
    with pytest.raises(ParameterError, match=r"shape \(3,\) for 2 × 3"):
        plots.sweep_figure(None, x, [1.0, 2.0, 3.0], y_values=y, x_label="", value_label="")
