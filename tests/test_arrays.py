"""fswlog.arrays: runs, longest_run and run_containing (half-open index ranges)."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog.arrays import longest_run, run_containing, runs

M = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)


@pytest.mark.parametrize("mask", [np.array([], dtype=bool), np.zeros(5, dtype=bool)])
def test_no_true_means_no_runs(mask):
    assert runs(mask) == []
    assert longest_run(mask) is None
    assert run_containing(mask, 0) is None


def test_runs_are_half_open_and_include_both_ends():
    assert runs(M) == [(0, 2), (4, 5), (6, 9)]
    for a, b in runs(M):
        assert M[a:b].all() and (a == 0 or not M[a - 1]) and (b == len(M) or not M[b])


def test_all_true_is_one_run():
    assert runs(np.ones(4, dtype=bool)) == [(0, 4)]
    assert runs(np.array([True])) == [(0, 1)]


def test_non_boolean_input_counts_nonzero():
    assert runs(np.array([0.0, 2.5, -1.0, 0.0])) == [(1, 3)]
    assert runs(np.array([0, 1])) == [(1, 2)]


def test_runs_are_plain_ints():
    assert all(type(v) is int for r in runs(M) for v in r)


def test_longest_run_at_the_end_and_first_of_equal_ones():
    assert longest_run(M) == (6, 9)
    assert longest_run(np.array([1, 1, 0, 1, 1], dtype=bool)) == (0, 2)


@pytest.mark.parametrize("i, want", [(0, (0, 2)), (1, (0, 2)), (2, None), (4, (4, 5)),
                                     (5, None), (6, (6, 9)), (8, (6, 9)), (9, None),
                                     (-1, None)])
def test_run_containing(i, want):
    assert run_containing(M, i) == want
