"""Text cells as numbers: how every reader parses a column of strings (CSV cells, a
Parquet string column, a MATLAB cell array of text).

Whitespace around a value is ignored; an empty or whitespace-only cell (or a null) is
"no sample"; a literal ``nan``/``inf`` is a sample that is not finite. Parsing is done by
pyarrow's correctly rounded float conversion, so a value written with :func:`repr` reads
back bit-identical.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..lazy import deferred

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
else:  # imported on first use (fswlog.lazy)
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")

#: Longest cell text quoted in an error message [characters].
CELL_TEXT_LIMIT = 60


class BadCell(Exception):
    """A cell that is not a number (index into the column, and its text)."""

    def __init__(self, index: int, text: str) -> None:
        super().__init__(index, text)
        self.index = index
        self.text = text


def to_numpy(arr: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """*arr* as a numpy array, nulls NaN in a float64 column, without pandas (pyarrow's
    ``to_numpy`` imports it: half a second at start-up). float64 and boolean arrays are
    read from their buffers; other types go through ``to_numpy``."""
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    n = len(arr)
    if pa.types.is_float64(arr.type):
        buf = arr.buffers()[1]
        if n == 0 or buf is None:
            return np.full(n, np.nan)
        vals = np.frombuffer(buf, dtype=np.float64, count=n, offset=arr.offset * 8)
        if arr.null_count:
            vals = np.where(_bits(arr.buffers()[0], arr.offset, n), vals, np.nan)
        return vals
    if pa.types.is_boolean(arr.type) and arr.null_count == 0:
        return _bits(arr.buffers()[1], arr.offset, n)
    return arr.to_numpy(zero_copy_only=False)


#: numpy dtype of the Arrow types :func:`from_numpy` builds from buffers.
_BUFFER_DTYPES = {"double": np.float64, "int8": np.int8, "int32": np.int32, "int64": np.int64}


def from_numpy(values: np.ndarray, type: pa.DataType,
               mask: np.ndarray | None = None) -> pa.Array:
    """*values* as an Arrow array of *type*, null where *mask* is True — the same array
    as ``pa.array(values, mask=mask, type=type)``, built from its buffers because
    ``pa.array`` of a numpy array imports pandas (to ask whether it is a Series: about
    0.5 s at start-up). float64, int8, int32 and int64 whose numpy dtype matches are
    built from buffers (NaN stays a value, as in ``pa.array``); anything else goes
    through ``pa.array``."""
    dtype = _BUFFER_DTYPES.get(str(type))
    if dtype is None or values.ndim != 1 or values.dtype != dtype or (
            mask is not None and (mask.dtype != np.bool_ or mask.shape != values.shape)):
        return pa.array(values, mask=mask, type=type)
    data = pa.py_buffer(np.ascontiguousarray(values))
    n = len(values)
    nulls = 0 if mask is None else int(np.count_nonzero(mask))
    if mask is None or nulls == 0:
        return pa.Array.from_buffers(type, n, [None, data], null_count=0)
    bitmap = pa.py_buffer(np.packbits(~mask, bitorder="little"))
    return pa.Array.from_buffers(type, n, [bitmap, data], null_count=nulls)


def valid_mask(arr: pa.Array) -> np.ndarray:
    """True where *arr* holds a value (not null), as bools, without pandas."""
    return _bits(arr.buffers()[0], arr.offset, len(arr))


def _bits(buf: pa.Buffer | None, offset: int, n: int) -> np.ndarray:
    """*n* bits of an Arrow bitmap from bit *offset* as bools (all True for no bitmap)."""
    if buf is None:
        return np.ones(n, dtype=bool)
    bits = np.unpackbits(np.frombuffer(buf, dtype=np.uint8), bitorder="little")
    return bits[offset:offset + n].astype(bool)


def cell_text(text: str, limit: int = CELL_TEXT_LIMIT) -> str:
    """*text* quoted for an error message (``repr``), cut to *limit* characters + ``...``."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _strings(arr: pa.Array | pa.ChunkedArray) -> pa.Array:
    """*arr* as one contiguous pyarrow string array."""
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    if not pa.types.is_string(arr.type):
        arr = pc.cast(arr, pa.string())
    return arr


def strings_to_float(arr: pa.Array | pa.ChunkedArray, decimal: str = ".") -> tuple[
        np.ndarray, np.ndarray]:
    """Parse a pyarrow string array as numbers, the way the CSV reader parses cells.

    Parameters
    ----------
    arr
        The cells.
    decimal
        Decimal separator, ``"."`` or ``","`` (then a ``.`` in a cell is refused).

    Returns
    -------
    (values, present)
        float64 values with NaN where there is no value, and the bool present mask.

    Raises
    ------
    BadCell
        With the index and text of the first cell that is not a number.
    """
    arr = _strings(arr)
    s = pc.utf8_trim_whitespace(arr)
    empty = pc.fill_null(pc.equal(s, ""), True)
    present = np.asarray(to_numpy(pc.invert(empty)), dtype=bool)
    s = pc.if_else(empty, pa.scalar(None, pa.string()), s)
    if decimal == ",":
        dots = to_numpy(pc.fill_null(pc.match_substring(s, "."), False))
        if dots.any():
            i = int(np.argmax(dots))
            raise BadCell(i, str(arr[i].as_py()))
        s = pc.replace_substring(s, ",", ".")

    def ok(a: int, b: int) -> bool:
        try:
            pc.cast(s.slice(a, b - a), pa.float64())
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            return False
        return True

    try:
        values = pc.cast(s, pa.float64())
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        lo, hi = 0, len(s)  # bisect for the first bad cell
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(lo, mid):
                lo = mid
            else:
                hi = mid
        raise BadCell(lo, str(arr[lo].as_py())) from None
    out = np.asarray(to_numpy(values), dtype=np.float64)
    return (out if out.flags.writeable else out.copy()), present


def extra_column(arr: pa.Array | pa.ChunkedArray, decimal: str = ".") -> np.ndarray:
    """An unmapped text column: float64 (NaN for empty) if every non-empty cell is a
    number, else an object array of str (``''`` for empty)."""
    try:
        return strings_to_float(arr, decimal)[0]
    except BadCell:
        pass
    arr = _strings(arr)
    return np.asarray(pc.fill_null(arr, "").to_numpy(zero_copy_only=False), dtype=object)


__all__ = ["BadCell", "CELL_TEXT_LIMIT", "cell_text", "to_numpy", "valid_mask", "strings_to_float",
           "extra_column"]
