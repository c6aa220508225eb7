"""Time columns that hold date-times instead of seconds.

A log's clock may be written as date-time text (``2024-03-12T08:15:03.250``,
``2024-03-12 08:15:03,250``, ``12.03.2024 08:15:03.250``), as epoch seconds,
milliseconds, microseconds or nanoseconds (large integers), as a Parquet ``timestamp``
column, or as MATLAB datenum (days since year 0). Each becomes a :class:`Clock`: integer
nanoseconds since the Unix epoch, from which ``time_s`` is the seconds since the first
sample, computed as ``(ns - ns0) / 1e9`` — one correctly rounded division of integers, so
a millisecond stamp ``k`` ms after the start gives the same double as the text ``k/1000``
of a clean log.

The format is detected from the cells, or given in a MAP file as ``[units] time_s`` (one
of :data:`TIME_FORMATS` or a strftime pattern such as ``"%d/%m/%Y %H:%M:%S.%f"``).
"""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..lazy import deferred

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
else:  # imported on first use (fswlog.lazy)
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")

#: Row index -> place in the file (``"line 12"``), as the readers name rows.
Locate = Callable[[int], str]

#: Named time formats a MAP file may give as ``[units] time_s``.
TIME_FORMATS: tuple[str, ...] = ("iso8601", "epoch_s", "epoch_ms", "epoch_us", "epoch_ns",
                                 "datenum")
#: Nanoseconds per unit of each epoch format.
EPOCH_NS: dict[str, int] = {"epoch_s": 10**9, "epoch_ms": 10**6, "epoch_us": 10**3,
                            "epoch_ns": 1}
#: MATLAB datenum of 1970-01-01 [d].
DATENUM_UNIX_EPOCH_D = 719529.0
#: Datenums fswlog detects without being told: 1900-01-01 to 2100-01-01 [d].
DATENUM_RANGE_D = (693962.0, 767011.0)
NS_PER_DAY = 86400 * 10**9

#: Date-time text forms read without a pattern: regex -> replacement giving ISO 8601.
_DATE_FORMS: tuple[tuple[str, str, str], ...] = (
    ("iso8601", r"^\s*(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})[.,](\d{1,9})\s*$",
     r"\1-\2-\3T\4:\5:\6.\7"),
    ("iso8601", r"^\s*(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})\s*$",
     r"\1-\2-\3T\4:\5:\6"),
    ("dd.mm.yyyy", r"^\s*(\d{2})\.(\d{2})\.(\d{4})[T ](\d{2}):(\d{2}):(\d{2})[.,](\d{1,9})\s*$",
     r"\3-\2-\1T\4:\5:\6.\7"),
    ("dd.mm.yyyy", r"^\s*(\d{2})\.(\d{2})\.(\d{4})[T ](\d{2}):(\d{2}):(\d{2})\s*$",
     r"\3-\2-\1T\4:\5:\6"),
)
_EPOCH_INT = re.compile(r"^\s*\d{10,19}\s*$")
_DATE_START = re.compile(r"^\s*(\d{4}-\d{2}-\d{2}|\d{2}\.\d{2}\.\d{4})[T ]\d{2}:\d{2}:\d{2}"
                         r"(?:[.,]\d{1,9})?\s*$")


@dataclass(frozen=True, slots=True)
class Clock:
    """An absolute clock.

    Attributes
    ----------
    ns
        Nanoseconds since the Unix epoch per row (int64; unused where *present* is False).
    present
        True where the row has a time.
    format
        How it was written (``"iso8601"``, ``"epoch_ms"``, ``"datenum"``, a pattern, ...).
    """

    ns: np.ndarray
    present: np.ndarray
    format: str

    @property
    def start_ns(self) -> int:
        """The first sample's time [ns since the epoch]."""
        return int(self.ns[0])

    def seconds_since(self, origin_ns: int) -> np.ndarray:
        """Seconds since *origin_ns* [s] per row, NaN where no time (exact for integer
        milliseconds: one division of integers)."""
        rel = (self.ns - np.int64(origin_ns)).astype(np.float64) / 1e9
        return np.where(self.present, rel, np.nan)

    def start_iso(self) -> str:
        """The first sample's time as ISO 8601 text (naive, as written in the source)."""
        return iso_text(self.start_ns)


def iso_text(ns: int) -> str:
    """ISO 8601 text of *ns* nanoseconds since the epoch, without trailing zeros."""
    s = str(np.datetime64(int(ns), "ns"))
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return s


def is_time_format(text: str) -> bool:
    """True for a name of :data:`TIME_FORMATS` or a strftime pattern (holds ``%``)."""
    return text in TIME_FORMATS or "%" in text


def looks_like_datetime(cell: str) -> bool:
    """True if a time cell is date-time text or an epoch integer (10 to 19 digits), so
    the column must be read as text to keep every digit."""
    return bool(_DATE_START.match(cell) or _EPOCH_INT.match(cell))


def epoch_unit(first: int) -> str:
    """The epoch format of an integer stamp by its size: s, ms, µs or ns since 1970 for
    a date between 2001 and 2286."""
    for fmt, lo in (("epoch_ns", 10**17), ("epoch_us", 10**14), ("epoch_ms", 10**11)):
        if first >= lo:
            return fmt
    return "epoch_s"


def _bad(path: str, where: str, text: str, fmt: str) -> InputError:
    return InputError(f"time {text!r} is not a date-time of the form {fmt}", path=path,
                      where=where)


def _first_bad(arr: pa.Array, ok: np.ndarray) -> int:
    nonnull = np.asarray(pc.is_valid(arr).to_numpy(zero_copy_only=False), dtype=bool)
    return int(np.flatnonzero(nonnull & ~ok)[0])


def parse_text_clock(arr: pa.Array | pa.ChunkedArray, *, path: str, fmt: str | None,
                     locate: Locate) -> Clock:
    """A :class:`Clock` from a text time column.

    Parameters
    ----------
    arr
        The cells (null for an empty cell).
    fmt
        A name of :data:`TIME_FORMATS`, a strftime pattern, or None to detect it.
    locate
        Row index -> place in the file (``"line 12"``), for the error.

    Raises
    ------
    InputError
        Naming the first cell that does not fit the format.
    """
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    arr = arr.cast(pa.string())
    present = np.asarray(pc.is_valid(arr).to_numpy(zero_copy_only=False), dtype=bool)
    if not present.any():
        raise InputError("the time column holds no values", path=path)
    first = str(arr[int(np.flatnonzero(present)[0])].as_py())
    if fmt is None:
        if _EPOCH_INT.match(first):
            fmt = epoch_unit(int(first))
        else:
            fmt = "iso8601"
    if fmt in EPOCH_NS:
        return _epoch_text_clock(arr, present, path=path, fmt=fmt, locate=locate)
    if fmt == "datenum":
        vals = np.asarray(pc.cast(arr, pa.float64(), safe=False).to_numpy(
            zero_copy_only=False), dtype=np.float64)
        return datenum_clock(vals, present)
    if fmt == "iso8601":
        return _iso_clock(arr, present, path=path, locate=locate)
    return _pattern_clock(arr, present, path=path, pattern=fmt, locate=locate)


def _iso_clock(arr: pa.Array, present: np.ndarray, *, path: str, locate: Locate) -> Clock:
    out = arr
    ok = np.zeros(len(arr), dtype=bool)
    name = "iso8601"
    for form, pattern, repl in _DATE_FORMS:
        m = np.asarray(pc.match_substring_regex(arr, pattern).to_numpy(zero_copy_only=False),
                       dtype=bool)
        if m.any() and not ok.any():
            name = "iso8601" if form == "iso8601" else "%d.%m.%Y %H:%M:%S"
        ok |= m
        out = pc.replace_substring_regex(out, pattern=pattern, replacement=repl)
    if not ok[present].all():
        i = _first_bad(arr, ok)
        raise _bad(path, locate(i), str(arr[i].as_py()), "2024-03-12T08:15:03.250")
    ns = np.asarray(pc.cast(out, pa.timestamp("ns")).cast(pa.int64()).fill_null(0)
                    .to_numpy(zero_copy_only=False), dtype=np.int64)
    return Clock(ns, present, name)


def _epoch_text_clock(arr: pa.Array, present: np.ndarray, *, path: str, fmt: str,
                      locate: Locate) -> Clock:
    scale = EPOCH_NS[fmt]
    ints = np.asarray(pc.match_substring_regex(arr, r"^\s*[+-]?\d+\s*$").to_numpy(
        zero_copy_only=False), dtype=bool)
    if ints[present].all():
        vals = pc.cast(pc.utf8_trim_whitespace(arr), pa.int64()).fill_null(0)
        ns = np.asarray(vals.to_numpy(zero_copy_only=False), dtype=np.int64) * np.int64(scale)
        return Clock(ns, present, fmt)
    # decimal stamps (epoch seconds with a fraction): digit by digit, exact
    digits = len(str(scale)) - 1
    ns = np.zeros(len(arr), dtype=np.int64)
    for i, cell in enumerate(arr.to_pylist()):
        if cell is None:
            continue
        m = re.fullmatch(r"\s*(\d+)(?:[.,](\d*))?\s*", cell)
        if m is None or len(m.group(2) or "") > digits:
            raise _bad(path, locate(i), cell, fmt)
        frac = (m.group(2) or "").ljust(digits, "0")
        ns[i] = int(m.group(1)) * scale + (int(frac) if frac else 0)
    return Clock(ns, present, fmt)


def _pattern_clock(arr: pa.Array, present: np.ndarray, *, path: str, pattern: str,
                   locate: Locate) -> Clock:
    epoch = dt.datetime(1970, 1, 1)
    ns = np.zeros(len(arr), dtype=np.int64)
    for i, cell in enumerate(arr.to_pylist()):
        if cell is None:
            continue
        try:
            t = dt.datetime.strptime(cell.strip(), pattern)
        except ValueError:
            raise _bad(path, locate(i), cell, pattern) from None
        if t.tzinfo is not None:
            t = t.astimezone(dt.UTC).replace(tzinfo=None)
        d = t - epoch
        ns[i] = (d.days * 86400 + d.seconds) * 10**9 + d.microseconds * 1000
    return Clock(ns, present, pattern)


def datenum_clock(days: np.ndarray, present: np.ndarray | None = None) -> Clock:
    """A :class:`Clock` from MATLAB datenums [d]. A datenum holds about 10 µs, so the
    times are rounded to whole milliseconds when every stamp is within 50 µs of one, else
    to microseconds."""
    d = np.asarray(days, dtype=np.float64)
    pres = np.isfinite(d) if present is None else present & np.isfinite(d)
    ms = np.where(pres, (d - DATENUM_UNIX_EPOCH_D) * 86400e3, 0.0)
    if np.all(np.abs(ms - np.round(ms)) < 0.05):
        ns = np.round(ms).astype(np.int64) * np.int64(10**6)
    else:
        ns = np.round(ms * 1e3).astype(np.int64) * np.int64(1000)
    return Clock(ns, pres, "datenum")


def looks_like_datenum(values: np.ndarray) -> bool:
    """True if a numeric time column is MATLAB datenums: every value in
    :data:`DATENUM_RANGE_D` and steps under 1e-4 d (10 s)."""
    v = values[np.isfinite(values)]
    if v.size < 2:
        return False
    lo, hi = DATENUM_RANGE_D
    return bool(v.min() >= lo and v.max() <= hi and np.median(np.diff(v)) < 1e-4)


def timestamp_clock(arr: pa.Array | pa.ChunkedArray) -> Clock:
    """A :class:`Clock` from an Arrow ``timestamp`` column (Parquet)."""
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    unit = arr.type.unit
    present = np.asarray(pc.is_valid(arr).to_numpy(zero_copy_only=False), dtype=bool)
    ints = np.asarray(arr.cast(pa.int64()).fill_null(0).to_numpy(zero_copy_only=False),
                      dtype=np.int64)
    scale = {"s": 10**9, "ms": 10**6, "us": 10**3, "ns": 1}[unit]
    return Clock(ints * np.int64(scale), present, f"timestamp[{unit}]")


__all__ = ["Clock", "TIME_FORMATS", "is_time_format", "looks_like_datetime", "epoch_unit",
           "parse_text_clock", "datenum_clock", "looks_like_datenum",
           "timestamp_clock", "iso_text"]
