"""Tests of fswlog.plots: matplotlib is optional, and its absence is one clear error."""

from __future__ import annotations

import sys

import pytest

from fswlog import plots, report
from fswlog.errors import FswlogError
from tests.report.builders import hand_log, write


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
