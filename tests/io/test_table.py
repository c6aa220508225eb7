"""fswlog.io.table: assemble (unit conversion, magnitudes folded)."""

from __future__ import annotations

import pytest

from fswlog.io import read_table
from tests.helpers import TWIN_HEADER as TWIN
from tests.helpers import strict_warnings
from tests.helpers import write_log as write

_strict = pytest.fixture(autouse=True)(strict_warnings)


def test_magnitudes_folded(tmp_path):
    text = TWIN + ",spindle_speed_set_rpm\n0,-20,-1000,-8300,1000\n1,20,1000,8300,-1000\n"
    t = read_table(write(tmp_path, text))
    for name in ("spindle_torque_nm", "spindle_speed_rpm", "axial_force_n",
                 "spindle_speed_set_rpm"):
        assert (t.columns[name] > 0).all()
    assert ("axial_force_n: negative sign convention folded to magnitude "
            "(1 of 2 values negative)") in t.notes
