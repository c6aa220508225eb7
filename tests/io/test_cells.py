"""fswlog.io.cells: text cells as numbers (empty, NaN, whitespace, decimal comma)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow as pa
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fswlog.errors import FswlogWarning
from fswlog.io import read_table
from fswlog.io.cells import from_numpy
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


# --- from_numpy: numpy -> Arrow without pandas ------------------------------------------


def _same_array(a, b) -> None:
    """Same type, length, nulls and values (NaN equal to NaN, which Arrow's equals is not)."""
    assert a.type == b.type and len(a) == len(b) and a.null_count == b.null_count
    assert a.is_null().equals(b.is_null())
    if pa.types.is_floating(a.type):
        x, y = a.to_pylist(), b.to_pylist()
        assert [repr(v) for v in x] == [repr(v) for v in y]
    else:
        assert a.equals(b)


@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40),
       nulls=st.lists(st.booleans(), max_size=40), with_mask=st.booleans())
def test_from_numpy_builds_what_pa_array_builds(values, nulls, with_mask):
    v = np.array(values, dtype=np.float64)
    mask = (np.resize(np.array(nulls or [False], dtype=bool), len(v)) if with_mask else None)
    _same_array(from_numpy(v, pa.float64(), mask), pa.array(v, mask=mask, type=pa.float64()))
    ints = np.arange(len(v), dtype=np.int8)
    _same_array(from_numpy(ints, pa.int8(), mask), pa.array(ints, mask=mask, type=pa.int8()))
    # a strided view (a column of a 2-D block) and a dtype it does not build from buffers
    block = np.stack([v, v + 1.0], axis=1)
    _same_array(from_numpy(block[:, 1], pa.float64(), mask),
                pa.array(block[:, 1], mask=mask, type=pa.float64()))
    _same_array(from_numpy(ints, pa.float64(), mask), pa.array(ints, mask=mask,
                                                               type=pa.float64()))


def test_from_numpy_does_not_import_pandas():
    code = """
import sys
import numpy as np
import pyarrow as pa
from fswlog.io.cells import from_numpy
a = from_numpy(np.arange(4.0), pa.float64(), np.array([0, 1, 0, 0], dtype=bool))
b = from_numpy(np.arange(4, dtype=np.int8), pa.int8())
assert a.null_count == 1 and b.to_pylist() == [0, 1, 2, 3]
assert "pandas" not in sys.modules
"""
    subprocess.run([sys.executable, "-c", code], check=True)
