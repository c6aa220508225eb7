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


def test_to_numpy_reads_float_and_bool_buffers_as_pyarrow_does():
    import pyarrow as pa

    from fswlog.io.cells import to_numpy, valid_mask

    arr = pa.array([1.5, None, -0.0, float("inf"), None, 7.0])
    for a in (arr, arr.slice(1, 4), pa.chunked_array([arr.slice(0, 2), arr.slice(2)])):
        want = a.to_numpy(zero_copy_only=False) if not isinstance(a, pa.ChunkedArray) else \
            a.combine_chunks().to_numpy(zero_copy_only=False)
        got = to_numpy(a)
        np.testing.assert_array_equal(got, want)
        assert got.dtype == np.float64 and np.signbit(got).tolist() == np.signbit(want).tolist()
    np.testing.assert_array_equal(valid_mask(arr.slice(1, 4)), [False, True, True, False])
    flags = pa.array([True, False, True] * 5).slice(3)
    np.testing.assert_array_equal(to_numpy(flags), flags.to_numpy(zero_copy_only=False))
    assert to_numpy(pa.array([], pa.float64())).shape == (0,)
