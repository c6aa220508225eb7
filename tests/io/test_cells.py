"""fswlog.io.cells: text cells as numbers (empty, NaN, whitespace, decimal comma)."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog.errors import FswlogWarning
from fswlog.io import read_table
from tests.helpers import TWIN_HEADER as TWIN
from tests.helpers import strict_warnings
from tests.helpers import write_log as write

_strict = pytest.fixture(autouse=True)(strict_warnings)


def test_empty_vs_nan_vs_whitespace_cells(tmp_path):
    text = (TWIN + ",temperature_c,extra\n0,1,1,8300,,\n1,1,1,8300,nan,x\n2,1,1,8300,  ,\n"
            "3,1,1,8300,-inf, \n4,1,1,8300,\"\",7\n")
    with pytest.warns(FswlogWarning, match="temperature_c has no finite value in any row"):
        t = read_table(write(tmp_path, text))
    assert t.present["temperature_c"].tolist() == [False, True, False, True, False]
    assert np.isnan(t.columns["temperature_c"]).all()
    assert t.extra["extra"].tolist() == ["", "x", "", " ", "7"]


def test_numeric_extra_with_decimal_comma_and_nan(tmp_path):
    text = "time_s;v [mm/min];n\n0;1,5;\n1;nan;3\n"
    t = read_table(write(tmp_path, text), required=())
    assert t.extra["v [mm/min]"][0] == 1.5 and np.isnan(t.extra["v [mm/min]"][1])
    assert np.isnan(t.extra["n"][0]) and t.extra["n"][1] == 3.0
