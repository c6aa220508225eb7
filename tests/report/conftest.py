"""Fixtures of the report tests: the hand log as a file, two short simulated welds."""

from __future__ import annotations

import pytest

from tests.report.builders import hand_log, write


@pytest.fixture
def hand_path(tmp_path):
    return write(hand_log(), tmp_path / "hand.mcap")


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """Two simulated welds as raw logs at 1 kHz, cut short to keep the tests fast: exp. 1
    (step weld, the first two n_set steps) and exp. 11 (closed loop)."""
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("sim")
    write_raw(simulate(1, duration_s=45.0), d, stem="exp01")
    write_raw(simulate(11, duration_s=40.0), d, stem="exp11")
    return d
