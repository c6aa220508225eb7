"""fswlog.sampling: time-axis checks, binned and moving medians, hysteresis — pinned to
values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fswlog.errors import InputError, ParameterError
from fswlog.sampling import (
    StepHistogram,
    as_float,
    as_mask,
    binned_median,
    check_time,
    fill_nan,
    hold_fill,
    hysteresis,
    median_period,
    moving_median,
    smooth_on_grid,
    window_mask,
)


def test_check_time_rejects_what_is_not_a_time_axis():
    assert check_time([0, 1, 1, 2]).dtype == float
    with pytest.raises(InputError, match="one-dimensional"):
        check_time([[0.0, 1.0]])
    with pytest.raises(InputError, match="at least 2"):
        check_time([0.0], min_len=2)
    with pytest.raises(InputError, match="decreases at sample 2"):
        check_time([0.0, 1.0, 0.5])


def test_shapes_and_flags():
    assert as_float(3.0, 2, "x", scalar_ok=True).tolist() == [3.0, 3.0]
    with pytest.raises(InputError, match=r"x has shape \(3,\), expected \(2,\)"):
        as_float([1, 2, 3], 2, "x")
    assert as_mask([0, 1, np.nan, 2], 4, "f").tolist() == [False, True, False, True]


def test_window_mask_includes_both_ends():
    t = np.arange(5.0)
    m, a, b = window_mask(t, (1.0, None))
    assert m.tolist() == [False, True, True, True, True] and (a, b) == (1.0, 4.0)
    with pytest.raises(ParameterError, match="before its start"):
        window_mask(t, (3.0, 1.0))


def test_fills_and_period():
    v = np.array([np.nan, 1.0, np.nan, 3.0, np.nan])
    assert fill_nan(v).tolist() == [1.0, 1.0, 2.0, 3.0, 3.0]
    assert hold_fill(v).tolist() == [1.0, 1.0, 1.0, 3.0, 3.0]
    assert median_period(np.array([0.0, 0.1, 0.2, 0.4])) == pytest.approx(0.1)
    assert math.isnan(median_period(np.array([1.0])))


def test_binned_and_moving_medians():
    t = np.arange(6) * 0.5  # bins of 1 s: [0, 0.5], [1, 1.5], [2, 2.5]
    edges, med = binned_median(t, np.array([1.0, 3.0, 5.0, np.nan, 0.0, 2.0]), 1.0)
    assert edges.tolist() == [0.0, 1.0, 2.0] and med.tolist() == [2.0, 5.0, 1.0]
    # width 3, reflected edges: [5, 1, 5, 1, 5] -> medians of (1,5,1), (5,1,5), ...
    assert moving_median(np.array([5.0, 1.0, 5.0, 1.0, 5.0]), 3).tolist() == [
        1.0, 5.0, 1.0, 5.0, 1.0]
    _, g, res = smooth_on_grid(np.arange(10) * 0.1, np.ones(10), 0.05, 0.0)
    assert res == pytest.approx(0.1) and np.all(g == 1.0)  # bin raised to the period


def test_hysteresis_holds_between_the_thresholds():
    x = np.array([0.0, 0.6, 1.0, 0.6, np.nan, 0.2, 0.6])
    assert hysteresis(x, 0.9, 0.5).tolist() == [False, False, True, True, True, False, False]


def test_sorted_bin_medians_is_each_bins_median():
    from fswlog.sampling import sorted_bin_medians

    rng = np.random.default_rng(7)
    b = np.sort(rng.integers(0, 9, size=200))
    b[b == 4] = 5  # bin 4 empty
    v = rng.normal(size=b.size)
    rows, med = sorted_bin_medians(b, v, 10)
    assert rows.tolist() == sorted(set(b.tolist()))
    for r, m in zip(rows, med, strict=True):
        assert m == np.median(v[b == r])
    rows, med = sorted_bin_medians(b[:0], v[:0], 10)
    assert rows.size == 0 and med.size == 0


@pytest.mark.parametrize("steps", [[0.001] * 7, [0.001, 0.002] * 5 + [0.003],
                                   [0.5, 0.1, 0.1, 0.3]])
def test_step_histogram_median(steps):
    h = StepHistogram()
    d = np.asarray(steps)
    for part in np.array_split(d, 3):
        h.add(part)
    assert h.median() == float(np.median(d))
    assert math.isnan(StepHistogram().median())
