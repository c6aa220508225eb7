"""Raw tabular weld logs: the :class:`RawTable` every reader returns, :func:`read_table`
(dispatch by file extension) and the CSV reader.

Every reader ends in :func:`assemble`, which applies the one data model of
:mod:`fswlog.signals`: columns are matched to canonical signals (canonical headers, or a
MAP file, see :mod:`fswlog.io.mapping`), units written in headers are converted to the
canonical unit (:mod:`fswlog.units`), signed magnitudes are folded, the clock is checked
and implausible data is warned about. Columns that match no signal are kept in
``RawTable.extra`` under their source header.

CSV files are parsed with :mod:`pyarrow.csv` (multi-threaded C++, correctly rounded
float parsing, so a value written with :func:`repr` reads back bit-identical). The
delimiter (``,`` ``;`` TAB ``|``) and a decimal comma are detected unless given; leading
``#`` lines are comments; an empty cell is "no sample" and a literal ``nan``/``inf`` is a
sample that is not finite. Gzip-compressed CSV (``.csv.gz``) is read transparently.

Errors are :class:`~fswlog.errors.InputError` naming the file and the place: the 1-based
physical line number for CSV, the 0-based row index for the binary formats.
"""

from __future__ import annotations

import csv
import gzip
import io
import os
import re
import stat
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, warn
from ..signals import LOG_BY_NAME, LOG_SIGNALS, MAGNITUDE_SIGNALS, TWIN_REQUIRED
from ..units import Conversion, conversion, normalize_unit, parse_header
from .mapping import DECIMALS, DELIMITERS, Mapping, load_mapping, normalize_delimiter

if TYPE_CHECKING:
    import pyarrow as pa

#: File name endings per source format.
SUFFIXES: dict[str, tuple[str, ...]] = {
    "csv": (".csv", ".txt", ".tsv", ".csv.gz", ".txt.gz", ".tsv.gz"),
    "parquet": (".parquet", ".pq"),
    "mat": (".mat",),
    "mf4": (".mf4", ".mdf"),
}
#: Longest comment or header line accepted [bytes].
MAX_HEADER_LINE_BYTES = 1 << 20
#: pyarrow's CSV block size; a data line longer than this is refused [bytes].
CSV_BLOCK_BYTES = 16 << 20
#: Data lines looked at to detect the delimiter and the decimal separator.
SNIFF_LINES = 200
#: A stretch of zero axial force at least this long is warned about [s].
LIFTED_MIN_S = 0.5
#: Axial force labelled N whose median non-zero magnitude is below this looks like kN [N].
FORCE_KN_SUSPECT_N = 100.0
#: A stretch without a finite thermocouple sample is warned about when it lasts at least
#: this long [s] and at least :data:`TC_GAP_PERIODS` of the thermocouple's median period.
TC_GAP_MIN_S = 2.0
TC_GAP_PERIODS = 10.0

_Locate = Callable[[int], str]


@dataclass
class RawTable:
    """One raw log, in the canonical data model, before resampling.

    Attributes
    ----------
    path
        Source file.
    n_rows
        Number of data rows.
    columns
        Canonical name -> float64 per row in the canonical unit; magnitudes for
        :data:`~fswlog.signals.MAGNITUDE_SIGNALS`; NaN where the cell was empty or the
        value is not finite.
    present
        Canonical name -> bool per row: True where the source had a value in that row
        (a literal nan/inf counts as present, an empty cell does not).
    extra
        Columns that map to no canonical signal, keyed by their source header: float64
        (NaN for empty) if every non-empty cell is numeric, else an object array of str
        (``''`` for empty).
    units
        Canonical name -> the unit as found in the source (the canonical unit if none
        was written).
    notes
        One human-readable line per conversion applied, and the file's leading comment
        lines as ``"comment: ..."``.
    source_format
        ``"csv"``, ``"parquet"``, ``"mat"`` or ``"mf4"``.
    """

    path: str
    n_rows: int
    columns: dict[str, np.ndarray]
    present: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    units: dict[str, str]
    notes: list[str]
    source_format: str


# --- format dispatch --------------------------------------------------------------------


def detect_format(path: str | os.PathLike[str]) -> str:
    """The source format of *path* from its extension (case-insensitive).

    Raises
    ------
    InputError
        For an extension fswlog does not read.
    """
    p = os.fspath(path)
    low = os.path.basename(p).lower()
    for fmt, suffixes in SUFFIXES.items():
        if low.endswith(suffixes):
            return fmt
    ext = "".join(s for s in [os.path.splitext(low)[1]] if s) or "(none)"
    known = ", ".join(s for suf in SUFFIXES.values() for s in suf)
    raise InputError(f"unknown file type {ext} (fswlog reads {known})", path=p)


def check_file(path: str) -> os.stat_result:
    """Refuse a missing path, a directory, a special file, an empty or unreadable file."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except OSError as err:
        raise InputError(f"cannot access: {err.strerror or err}", path=path) from err
    if stat.S_ISDIR(st.st_mode):
        raise InputError("is a directory, not a data file", path=path)
    if not stat.S_ISREG(st.st_mode):
        raise InputError("is not a regular file", path=path)
    if st.st_size == 0:
        raise InputError("is empty (0 bytes)", path=path)
    try:
        with open(path, "rb"):
            pass
    except PermissionError as err:
        raise InputError("cannot read: permission denied", path=path) from err
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", path=path) from err
    return st


def read_table(
    path: str | os.PathLike[str],
    *,
    mapping: Mapping | str | os.PathLike[str] | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    required: tuple[str, ...] = TWIN_REQUIRED,
) -> RawTable:
    """Read a raw weld log (CSV, Parquet, MATLAB .mat or MF4) into a :class:`RawTable`.

    Parameters
    ----------
    path
        The log; its format comes from the extension (``.csv``, ``.txt``, ``.tsv``, any
        of them ``.gz``-compressed, ``.parquet``, ``.mat``, ``.mf4``/``.mdf``).
    mapping
        A :class:`~fswlog.io.mapping.Mapping` (or the path of a MAP.toml) for logs whose
        headers are not canonical names.
    delimiter, decimal
        CSV dialect; overrides the mapping's ``[csv]`` section and detection. The
        delimiter is one of ``,`` ``;`` TAB (also ``"tab"``, ``"\\t"``) ``|``; the decimal
        ``.`` or ``,``. Ignored (with a note) for the binary formats.
    required
        Canonical signals that must be present; ``time_s`` is always required.

    Raises
    ------
    InputError
        If the file cannot be read, a value cannot be parsed, a required signal is
        missing, a unit is unknown or the clock is not strictly increasing.
    ParameterError
        If *mapping* is a path to an invalid MAP file.
    """
    p = os.fspath(path)
    for name in required:
        if name not in LOG_BY_NAME:
            raise ValueError(f"required signal {name!r} is not a canonical log signal")
    if delimiter is not None:
        delimiter = normalize_delimiter(delimiter)
    if delimiter is not None and delimiter not in DELIMITERS:
        raise InputError(f"delimiter must be one of {', '.join(map(repr, DELIMITERS))}, "
                         f"not {delimiter!r}", path=p)
    if decimal is not None and decimal not in DECIMALS:
        raise InputError(f"decimal must be '.' or ',', not {decimal!r}", path=p)
    if mapping is not None and not isinstance(mapping, Mapping):
        mapping = load_mapping(mapping)
    if os.path.isdir(p):
        raise InputError("is a directory, not a data file", path=p)
    fmt = detect_format(p)
    check_file(p)
    req = tuple(dict.fromkeys(("time_s", *required)))
    if fmt == "csv":
        return read_csv(p, mapping=mapping, delimiter=delimiter, decimal=decimal,
                        required=req)
    from . import columnar

    notes = []
    if delimiter is not None or decimal is not None:
        notes.append(f"delimiter/decimal options ignored for {fmt}")
    reader = {"parquet": columnar.read_parquet, "mat": columnar.read_mat,
              "mf4": columnar.read_mf4}[fmt]
    table = reader(p, mapping=mapping, required=req)
    table.notes[:0] = notes
    return table


# --- matching columns to signals ----------------------------------------------------------


@dataclass(frozen=True)
class Resolved:
    """A source column matched to a canonical signal."""

    name: str  #: canonical name
    index: int  #: position among the source columns
    header: str  #: the source header, stripped
    unit: str  #: the unit as found in the source (canonical if none written)
    conversion: Conversion


@dataclass
class Resolution:
    """Which source column feeds which signal; the rest are extras."""

    signals: dict[str, Resolved]
    extras: list[tuple[int, str]]
    unnamed: list[int]
    notes: list[str] = field(default_factory=list)

    def where(self, name: str) -> str:
        return f"column {self.signals[name].header!r}"


def _clean(header: str) -> str:
    return header.replace("\ufeff", "").strip()


def resolve_columns(
    headers: Sequence[str],
    *,
    path: str,
    mapping: Mapping | None,
    required: Sequence[str],
    header_units: Sequence[str | None] | None = None,
    time_index: int | None = None,
) -> Resolution:
    """Match source headers to canonical signals and work out each unit conversion.

    Parameters
    ----------
    headers
        Source column names, in order.
    mapping
        Explicit ``canonical = "source header"`` pairs and unit overrides.
    required
        Signals that must be found.
    header_units
        Units known from the format's metadata (MF4 channel units, Parquet field
        metadata), per column; they win over a unit written in the header.
    time_index
        Column to take as ``time_s`` if nothing else provides it (the MF4 master).

    Raises
    ------
    InputError
        On duplicate headers, a mapped header that is missing, a signal fed by two
        columns, an unknown unit, a canonical header with a contradicting unit, or a
        missing required signal.
    """
    cleaned = [_clean(h) for h in headers]
    parsed = [parse_header(h) for h in cleaned]
    by_header: dict[str, int] = {}
    for i, h in enumerate(cleaned):
        if not h:
            continue
        if h in by_header:
            raise InputError(f"duplicate column header {h!r} (columns {by_header[h] + 1} "
                             f"and {i + 1})", path=path)
        by_header[h] = i
    found = ", ".join(repr(h) for h in cleaned if h) or "(none)"

    assigned: dict[str, tuple[int, str]] = {}
    used: set[int] = set()
    if mapping is not None:
        map_path = mapping.path or path
        for name, source in mapping.columns.items():
            idx = by_header.get(source)
            if idx is None:
                cands = [i for i, (n, _) in enumerate(parsed) if n == source and cleaned[i]]
                if len(cands) > 1:
                    raise InputError(
                        f"source header {source!r} matches several columns of {path}: "
                        f"{', '.join(repr(cleaned[i]) for i in cands)}; write the whole "
                        f"header", path=map_path, where=f"[columns] {name}")
                idx = cands[0] if cands else None
            if idx is None:
                raise InputError(f"source header {source!r} is not a column of {path}; "
                                 f"columns found: {found}", path=map_path,
                                 where=f"[columns] {name}")
            if idx in used:
                other = next(n for n, (j, _) in assigned.items() if j == idx)
                raise InputError(f"column {cleaned[idx]!r} is already mapped to {other}",
                                 path=map_path, where=f"[columns] {name}")
            assigned[name] = (idx, "map")
            used.add(idx)
    for i, h in enumerate(cleaned):
        if i in used or not h:
            continue
        name = h if h in LOG_BY_NAME else parsed[i][0] if parsed[i][0] in LOG_BY_NAME else None
        if name is None:
            continue
        if name in assigned:
            j, origin = assigned[name]
            via = " (mapped in [columns])" if origin == "map" else ""
            raise InputError(f"{name} is given by two columns: {cleaned[j]!r}{via} and {h!r}",
                             path=path)
        assigned[name] = (i, "canonical")
        used.add(i)
    if "time_s" not in assigned and time_index is not None and time_index not in used:
        assigned["time_s"] = (time_index, "master")
        used.add(time_index)

    missing = [r for r in dict.fromkeys(required) if r not in assigned]
    if missing:
        hint = (f"add them to [columns] in {mapping.path}" if mapping is not None and mapping.path
                else "map them in a MAP.toml [columns] section")
        raise InputError(f"missing required signal{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)}; columns found: {found}; {hint}", path=path)

    notes: list[str] = []
    signals: dict[str, Resolved] = {}
    for sig in LOG_SIGNALS:
        if sig.name not in assigned:
            continue
        idx, origin = assigned[sig.name]
        header = cleaned[idx]
        where = f"column {header!r}"
        meta_unit = header_units[idx] if header_units is not None else None
        head_unit = meta_unit if meta_unit not in (None, "") else parsed[idx][1]
        from_map = mapping is not None and sig.name in mapping.units
        unit = mapping.units[sig.name] if from_map else head_unit
        if from_map and head_unit not in (None, "") and (
                normalize_unit(head_unit) != normalize_unit(unit)):
            notes.append(f"{sig.name}: unit {unit!r} from the MAP file overrides "
                         f"{head_unit!r} of column {header!r}")
        try:
            conv = conversion(sig.quantity, unit, path=path, where=where)
        except InputError as err:
            hint = "" if from_map else f"; set [units] {sig.name} in a MAP file"
            raise InputError(f"{err.message} for {sig.name}{hint}", path=path,
                             where=where) from err
        if origin == "canonical" and not from_map and not conv.is_identity:
            raise InputError(
                f"unit {unit!r} contradicts the unit of the canonical signal {sig.name} "
                f"({sig.unit}); write the values in {sig.unit}, or rename the column and "
                f"map it in a MAP file", path=path, where=where)
        found_unit = unit.strip() if unit is not None and unit.strip() else sig.unit
        signals[sig.name] = Resolved(sig.name, idx, header, found_unit, conv)
    extras = [(i, cleaned[i]) for i in range(len(cleaned)) if i not in used and cleaned[i]]
    unnamed = [i for i in range(len(cleaned)) if i not in used and not cleaned[i]]
    return Resolution(signals, extras, unnamed, notes)


# --- shared final step ------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return repr(float(x))


def _span(t: np.ndarray, i: int, j: int) -> str:
    return f"t = {float(t[i]):g} s to {float(t[j]):g} s"


def assemble(
    *,
    path: str,
    source_format: str,
    n_rows: int,
    resolution: Resolution,
    data: dict[str, tuple[np.ndarray, np.ndarray]],
    extra: dict[str, np.ndarray],
    notes: Sequence[str],
    locate: _Locate,
) -> RawTable:
    """Turn parsed source columns into a :class:`RawTable`.

    Parameters
    ----------
    data
        Canonical name -> (float64 values in the source unit, bool present mask).
    extra
        Unmapped columns, already typed.
    notes
        Notes gathered by the reader (comments, dialect); conversion notes are appended.
    locate
        Row index -> place in the file (``"line 12"``, ``"row index 11"``).

    Raises
    ------
    InputError
        On an empty or non-finite time, a clock that is not strictly increasing, or a
        ``controller_active`` value other than 0/1 (an empty cell or a literal NaN is
        allowed there, as in every signal).
    """
    all_notes = list(notes) + list(resolution.notes)
    columns: dict[str, np.ndarray] = {}
    present: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, res in resolution.signals.items():
        raw, pres = data[name]
        raw = np.asarray(raw, dtype=np.float64)
        pres = np.asarray(pres, dtype=bool)
        where = f"column {res.header!r}"
        if name == "controller_active":
            bad = pres & ~np.isnan(raw) & (raw != 0.0) & (raw != 1.0)
            if bad.any():
                i = int(np.argmax(bad))
                raise InputError(f"controller_active must be 0 or 1, not {_fmt(raw[i])}",
                                 path=path, where=f"{locate(i)}, {where}")
        y = res.conversion.apply(raw)
        if not res.conversion.is_identity:
            all_notes.append(f"{name}: {res.conversion.describe()}")
        finite = np.isfinite(y)
        if not finite.all():
            y = np.where(finite, y, np.nan)
        if name in MAGNITUDE_SIGNALS and np.signbit(y[finite]).any():
            n_neg = int(np.count_nonzero(y < 0))
            y = np.abs(y)
            if n_neg:
                all_notes.append(f"{name}: negative sign convention folded to magnitude "
                                 f"({n_neg} of {int(finite.sum())} values negative)")
        if not y.flags.writeable:
            y = y.copy()
        if not pres.flags.writeable:
            pres = pres.copy()
        columns[name] = y
        present[name] = pres
        units[name] = res.unit

    check_time(path, columns["time_s"], present["time_s"], data["time_s"][0], locate,
               resolution.where("time_s"))
    _plausibility(path, columns, resolution)
    return RawTable(path=path, n_rows=n_rows, columns=columns, present=present, extra=extra,
                    units=units, notes=all_notes, source_format=source_format)


def check_time(path: str, t: np.ndarray, pres: np.ndarray, raw: np.ndarray,
               locate: _Locate, column: str) -> None:
    """Refuse an empty, non-finite, duplicate or decreasing time (*t* in seconds, *raw*
    as written)."""
    if t.size == 0:
        raise InputError("no data rows", path=path)
    if not pres.all():
        i = int(np.argmin(pres))
        raise InputError("time_s is empty: every row needs a time", path=path,
                         where=f"{locate(i)}, {column}")
    finite = np.isfinite(t)
    if not finite.all():
        i = int(np.argmin(finite))
        raise InputError(f"time_s is not a finite number ({_fmt(raw[i])})", path=path,
                         where=f"{locate(i)}, {column}")
    ok = t[1:] > t[:-1]
    if not ok.all():
        j = int(np.argmin(ok)) + 1
        what = "duplicate time" if t[j] == t[j - 1] else "time goes backwards"
        msg = (f"{what}: t = {_fmt(t[j])} s here after t = {_fmt(t[j - 1])} s on "
               f"{locate(j - 1)}; time_s must be strictly increasing")
        raise InputError(msg, path=path, where=f"{locate(j)}, {column}")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in *mask*."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _plausibility(path: str, columns: dict[str, np.ndarray], res: Resolution) -> None:
    """Warn about implausible but possible data (never raises)."""
    with np.errstate(all="ignore"):  # the median of 1e308 and 1.7e308 overflows
        _plausibility_checks(path, columns, res)


def _plausibility_checks(path: str, columns: dict[str, np.ndarray], res: Resolution) -> None:
    t = columns["time_s"]
    for name in ("axial_force_n", "axial_force_set_n"):
        if name not in columns or res.signals[name].conversion.scale != 1.0:
            continue
        f = columns[name]
        nz = f[np.isfinite(f) & (f != 0.0)]
        if nz.size and float(np.median(nz)) < FORCE_KN_SUSPECT_N:
            warn(f"{name} is labelled {res.signals[name].unit} but its median non-zero "
                 f"magnitude is {float(np.median(nz)):g} N: looks like kN; write the unit "
                 f"in the header ('[kN]') or set [units] {name} = \"kN\" in a MAP file",
                 path=path, where=res.where(name))
    if "spindle_speed_rpm" in columns:
        n = columns["spindle_speed_rpm"]
        ok = np.flatnonzero(np.isfinite(n))
        if ok.size and not n[ok].any():
            warn(f"spindle_speed_rpm is 0 in every row ({_span(t, ok[0], ok[-1])}): the "
                 f"spindle is standing", path=path, where=res.where("spindle_speed_rpm"))
        else:
            _warn_zero_stretches(path, t, n, res, "spindle_speed_rpm", "spindle standing?")
    if "axial_force_n" in columns:
        _warn_zero_stretches(path, t, columns["axial_force_n"], res, "axial_force_n",
                             "tool lifted?")
    if "temperature_c" in columns:
        _warn_thermocouple_gaps(path, t, columns["temperature_c"], res)


def _more(n: int, one: str, many: str) -> str:
    return f" and {n} more {one if n == 1 else many}" if n else ""


def _warn_zero_stretches(path: str, t: np.ndarray, v: np.ndarray, res: Resolution, name: str,
                         why: str) -> None:
    """Warn about stretches of at least :data:`LIFTED_MIN_S` where *v* is 0."""
    ok = np.flatnonzero(np.isfinite(v))
    zero = v[ok] == 0.0
    stretches = [(ok[a], ok[b]) for a, b in _runs(zero)
                 if b > a and t[ok[b]] - t[ok[a]] >= LIFTED_MIN_S]
    if stretches:
        a, b = stretches[0]
        more = _more(len(stretches) - 1, "stretch", "stretches")
        warn(f"{name} is 0 over {_span(t, a, b)}{more}: {why}", path=path,
             where=f"{_span(t, a, b)}, {res.where(name)}")


def _warn_thermocouple_gaps(path: str, t: np.ndarray, T: np.ndarray, res: Resolution) -> None:
    """Warn about the longest stretch without a finite thermocouple sample (a dropout of
    the WLAN link, a broken thermocouple), at the start, inside or at the end of the log."""
    ok = np.flatnonzero(np.isfinite(T))
    where = res.where("temperature_c")
    if ok.size == 0:
        warn(f"temperature_c has no finite value in any row ({_span(t, 0, len(t) - 1)}): "
             f"nothing to compare the soft sensor with", path=path, where=where)
        return
    period = float(np.median(np.diff(t[ok]))) if ok.size > 1 else 0.0
    limit = max(TC_GAP_MIN_S, TC_GAP_PERIODS * period)
    edges = np.concatenate(([0], ok, [len(t) - 1]))  # row indices bounding each gap
    length = t[edges[1:]] - t[edges[:-1]]
    gaps = np.flatnonzero(length >= limit)
    if gaps.size:
        g = int(gaps[np.argmax(length[gaps])])
        a, b = int(edges[g]), int(edges[g + 1])
        what = ("before its first sample" if g == 0 else "after its last sample"
                if g == len(length) - 1 else "between two samples")
        period_text = f"; its median period is {period:g} s" if period else ""
        warn(f"temperature_c has no sample over {_span(t, a, b)} ({float(length[g]):g} s, "
             f"{what}{period_text}){_more(gaps.size - 1, 'gap', 'gaps')}: thermocouple dropout?",
             path=path, where=f"{_span(t, a, b)}, {where}")


# --- parsing numbers from strings -------------------------------------------------------------


class BadCell(Exception):
    """A cell that is not a number (index into the column, and its text)."""

    def __init__(self, index: int, text: str) -> None:
        super().__init__(index, text)
        self.index = index
        self.text = text


def _short(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")


def strings_to_float(arr: pa.Array | pa.ChunkedArray, decimal: str = ".") -> tuple[
        np.ndarray, np.ndarray]:
    """Parse a pyarrow string array as numbers, the way the CSV reader parses cells.

    Whitespace around a value is ignored; an empty or whitespace-only cell (or a null)
    is no value. Returns (float64 values with NaN where no value, bool present mask).

    Raises
    ------
    BadCell
        With the index and text of the first cell that is not a number.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    if not pa.types.is_string(arr.type):
        arr = pc.cast(arr, pa.string())
    s = pc.utf8_trim_whitespace(arr)
    empty = pc.fill_null(pc.equal(s, ""), True)
    present = np.asarray(pc.invert(empty).to_numpy(zero_copy_only=False), dtype=bool)
    s = pc.if_else(empty, pa.scalar(None, pa.string()), s)
    if decimal == ",":
        dots = pc.fill_null(pc.match_substring(s, "."), False).to_numpy(zero_copy_only=False)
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
        lo, hi = 0, len(s)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(lo, mid):
                lo = mid
            else:
                hi = mid
        raise BadCell(lo, str(arr[lo].as_py())) from None
    out = np.asarray(values.to_numpy(zero_copy_only=False), dtype=np.float64)
    return (out if out.flags.writeable else out.copy()), present


def extra_column(arr: pa.Array | pa.ChunkedArray, decimal: str = ".") -> np.ndarray:
    """An unmapped text column: float64 if every non-empty cell is a number, else str
    (``''`` for empty)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    try:
        return strings_to_float(arr, decimal)[0]
    except BadCell:
        pass
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    if not pa.types.is_string(arr.type):
        arr = pc.cast(arr, pa.string())
    return np.asarray(pc.fill_null(arr, "").to_numpy(zero_copy_only=False), dtype=object)


# --- CSV ------------------------------------------------------------------------------------------

_COMMA_NUMBER = re.compile(r"^\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*$")
_DOT_NUMBER = re.compile(r"^\s*[+-]?(?:\d*\.\d+|\d+\.)(?:[eE][+-]?\d+)?\s*$")


def _read_bytes(path: str) -> tuple[bytes, list[str]]:
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except PermissionError as err:
        raise InputError("cannot read: permission denied", path=path) from err
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", path=path) from err
    notes: list[str] = []
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as err:
            raise InputError(f"corrupt gzip data: {err}", path=path) from err
        notes.append("gzip-compressed: decompressed")
        if not raw:
            raise InputError("is empty (gzip holding 0 bytes)", path=path)
    elif path.lower().endswith(".gz"):
        raise InputError("is named .gz but is not gzip data", path=path)
    return raw, notes


def _check_text(path: str, raw: bytes) -> None:
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise InputError("is UTF-16 text; save it as UTF-8", path=path)
    nul = raw.find(b"\x00")
    if nul >= 0:
        line = raw.count(b"\n", 0, nul) + 1
        raise InputError(f"binary data, not a text CSV: NUL byte at byte offset {nul}",
                         path=path, where=f"line {line}")
    if not raw.isascii():
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError as err:
            line = raw.count(b"\n", 0, err.start) + 1
            raise InputError(
                f"not UTF-8 text: invalid byte 0x{raw[err.start]:02x} at byte offset "
                f"{err.start} (binary data, or another encoding: save it as UTF-8)",
                path=path, where=f"line {line}") from err


def _split(line: str, delimiter: str) -> list[str]:
    try:
        return next(csv.reader([line], delimiter=delimiter), [])
    except csv.Error:  # e.g. a lone carriage return inside the line
        return line.split(delimiter)


def sniff_delimiter(header: str, sample: Sequence[str]) -> str:
    """The one of ``,`` ``;`` TAB ``|`` that splits the header into the most fields (at
    least two), preferring one that splits every sample line into as many; ``,`` if
    none splits the header."""
    best: tuple[bool, int] | None = None
    delimiter = ","
    lines = [s for s in sample if s.strip()]
    for d in DELIMITERS:
        n = len(_split(header, d))
        if n < 2:
            continue
        score = (all(len(_split(s, d)) == n for s in lines), n)
        if best is None or score > best:
            best, delimiter = score, d
    return delimiter


def sniff_decimal(delimiter: str, sample: Sequence[str]) -> str:
    """``","`` if the delimiter is not ``,`` and the sample lines hold more numbers like
    ``8,3`` than like ``8.3``; else ``"."``."""
    if delimiter == ",":
        return "."
    cells = [c for s in sample if s.strip() for c in _split(s, delimiter)]
    commas = sum(1 for c in cells if _COMMA_NUMBER.match(c))
    dots = sum(1 for c in cells if _DOT_NUMBER.match(c))
    return "," if commas > dots else "."


class _Lines:
    """Row index -> 1-based physical line number of a CSV body (computed on demand)."""

    def __init__(self, raw: bytes, start: int, first_line: int, delimiter: str) -> None:
        self.raw = raw
        self.start = start  # byte offset of the first data line
        self.first_line = first_line
        self.delimiter = delimiter
        self._simple: bool | None = None
        self.quoted: bool | None = None  # set by the reader when it has scanned for quotes

    @property
    def simple(self) -> bool:
        """No quotes and no blank lines: row k is physical line first_line + k."""
        if self._simple is None:
            b, s = self.raw, self.start
            quoted = self.quoted if self.quoted is not None else b.find(b'"', s) >= 0
            self._simple = not (quoted or b.find(b"\n\n", s) >= 0
                                or b.find(b"\n\r\n", s) >= 0
                                or b.startswith((b"\n", b"\r\n"), s))
        return self._simple

    def records(self):
        """(fields, physical line) of each non-blank record; csv.Error on a field the
        csv module cannot take (its line is then in ``self.error_line``)."""
        text = self.raw[self.start:].decode("utf-8")
        reader = csv.reader(io.StringIO(text, newline=""), delimiter=self.delimiter)
        while True:
            try:
                rec = next(reader)
            except StopIteration:
                return
            except csv.Error:
                self.error_line = self.first_line - 1 + reader.line_num
                raise
            if rec:
                yield rec, self.first_line - 1 + reader.line_num

    def where(self, row: int) -> str:
        """``"line N"`` of data row *row* (0-based)."""
        if self.simple:
            return f"line {self.first_line + row}"
        try:
            for k, (_, line) in enumerate(self.records()):
                if k == row:
                    return f"line {line}"
        except csv.Error:
            pass
        return f"data row {row + 1}"

    def bad_field_count(self, n: int) -> tuple[int, int | None] | None:
        """(line, number of fields) of the first record without *n* fields; the number
        is None for a line longer than :data:`MAX_HEADER_LINE_BYTES`."""
        raw, pos, line = self.raw, self.start, self.first_line
        if self.simple:
            d = self.delimiter.encode()
            while pos < len(raw):
                nl = raw.find(b"\n", pos)
                end = len(raw) if nl < 0 else nl
                if end - pos > MAX_HEADER_LINE_BYTES:
                    return line, None
                k = raw.count(d, pos, end) + 1
                if k != n:
                    return line, k
                pos, line = end + 1, line + 1
            return None
        try:
            for rec, line in self.records():
                if len(rec) != n:
                    return line, len(rec)
        except csv.Error:
            return self.error_line, None
        return None


def read_csv(
    path: str,
    *,
    mapping: Mapping | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    required: Sequence[str] = ("time_s", *TWIN_REQUIRED),
) -> RawTable:
    """Read a (possibly gzip-compressed) CSV weld log. See :func:`read_table`."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    raw, notes = _read_bytes(path)
    _check_text(path, raw)
    if b"\n" not in raw and b"\r" in raw.rstrip(b"\r"):
        # classic Mac line ends (CR only), as some spreadsheet exports still write them
        raw = raw.replace(b"\r", b"\n")
        notes.append("line ends are CR only (classic Mac): read as line breaks")

    # preamble: blank lines and '#' comments, then the header line
    pos = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    line_no = 0
    header: str | None = None
    while pos < len(raw):
        line_no += 1
        nl = raw.find(b"\n", pos, pos + MAX_HEADER_LINE_BYTES + 1)
        if nl < 0 and len(raw) - pos > MAX_HEADER_LINE_BYTES:
            raise InputError(f"line is longer than {MAX_HEADER_LINE_BYTES >> 20} MiB without "
                             f"a line break: not a CSV log", path=path, where=f"line {line_no}")
        end = len(raw) if nl < 0 else nl + 1
        text = raw[pos:end].decode("utf-8").rstrip("\r\n")
        pos = end
        if not text.strip():
            continue
        if text.lstrip().startswith("#"):
            notes.append(f"comment: {text}")
            continue
        header = text
        break
    if header is None:
        raise InputError("no header line: the file holds only comments or blank lines",
                         path=path)
    header_line = line_no
    body = memoryview(raw)[pos:]  # no copy

    if delimiter is None and mapping is not None:
        delimiter = mapping.delimiter
    if decimal is None and mapping is not None:
        decimal = mapping.decimal
    if delimiter is None or decimal is None:
        sample = bytes(body[: 1 << 16]).decode("utf-8", errors="replace").splitlines()
        if len(body) > 1 << 16:
            sample = sample[:-1]  # cut short
        sample = sample[:SNIFF_LINES]
        if delimiter is None:
            delimiter = sniff_delimiter(header, sample)
        if decimal is None:
            decimal = sniff_decimal(delimiter, sample)
    if delimiter == decimal:
        raise InputError(f"delimiter and decimal separator are both {delimiter!r}", path=path)
    if (delimiter, decimal) != (",", "."):
        notes.append(f"delimiter {delimiter!r}, decimal {decimal!r}")

    headers = [_unquote(h) for h in _split(header, delimiter)]
    res = resolve_columns(headers, path=path, mapping=mapping, required=required)
    ncols = len(headers)
    lines = _Lines(raw, pos, header_line + 1, delimiter)
    names = [f"c{i}" for i in range(ncols)]
    canon = {r.index: r for r in res.signals.values()}
    as_string = {i for i in range(ncols) if i not in canon}
    quoted = raw.find(b'"', pos) >= 0  # a quoted value may hold a line break
    lines.quoted = quoted  # known: `simple` need not scan the buffer for quotes again

    while True:
        types = {names[i]: (pa.string() if i in as_string else pa.float64())
                 for i in range(ncols)}
        try:
            table = pacsv.read_csv(
                pa.BufferReader(pa.py_buffer(body)),
                read_options=pacsv.ReadOptions(column_names=names, block_size=CSV_BLOCK_BYTES),
                parse_options=pacsv.ParseOptions(delimiter=delimiter,
                                                 newlines_in_values=quoted),
                convert_options=pacsv.ConvertOptions(
                    column_types=types, null_values=[""], strings_can_be_null=True,
                    quoted_strings_can_be_null=True, decimal_point=decimal),
            )
        except pa.ArrowInvalid as err:
            msg = str(err)
            m = re.search(r"In CSV column #(\d+): CSV conversion error to double", msg)
            if m and int(m.group(1)) not in as_string:
                as_string.add(int(m.group(1)))  # parse it cell by cell below
                continue
            if "Empty CSV file" in msg:
                raise InputError(f"no data rows after the header (line {header_line})",
                                 path=path) from None
            raise _csv_error(path, msg, lines, ncols, header_line) from err
        break

    # the raw bytes are no longer needed unless error messages must count lines the hard
    # way (quotes or blank lines): let them go before the columns are converted
    if lines.simple:
        lines.raw = b""
    del raw, body
    n_rows = table.num_rows
    if n_rows == 0:
        raise InputError(f"no data rows after the header (line {header_line})", path=path)
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        col = table.column(r.index)
        if r.index in as_string:
            try:
                data[name] = strings_to_float(col, decimal)
            except BadCell as bad:
                hint = ""
                if decimal == "." and delimiter != "," and _COMMA_NUMBER.match(bad.text):
                    hint = " (a decimal comma? pass decimal=',' or set [csv] decimal)"
                raise InputError(f"text {_short(bad.text)} in a number column{hint}",
                                 path=path,
                                 where=f"{lines.where(bad.index)}, column {r.header!r}"
                                 ) from None
        else:
            import pyarrow.compute as pc

            values = col.to_numpy()
            if col.null_count == 0:
                present = np.ones(n_rows, dtype=bool)
            else:
                present = np.asarray(pc.is_valid(col).to_numpy(), dtype=bool)
            data[name] = (values, present)
    extra = {h: extra_column(table.column(i), decimal) for i, h in res.extras}
    for i in res.unnamed:
        filled = np.flatnonzero(~_is_empty(extra_column(table.column(i), decimal)))
        if filled.size:
            raise InputError(f"column {i + 1} has no header but holds values",
                             path=path, where=lines.where(int(filled[0])))
        notes.append(f"column {i + 1} has no header and no values: ignored")
    del table
    col = None
    pa.default_memory_pool().release_unused()  # Arrow's allocator keeps freed pages
    return assemble(path=path, source_format="csv", n_rows=n_rows, resolution=res, data=data,
                    extra=extra, notes=notes, locate=lines.where)


def _unquote(header: str) -> str:
    """A header cell with whitespace around its quotes (``' "time_s" '``) unquoted."""
    h = header.strip()
    if len(h) >= 2 and h[0] == h[-1] == '"':
        return h[1:-1].replace('""', '"')
    return header


def _is_empty(vals: np.ndarray) -> np.ndarray:
    """Cells of an extra column that are empty (NaN also counts: only for ignoring)."""
    if vals.dtype == object:
        return np.asarray([not v.strip() for v in vals], dtype=bool)
    return np.isnan(vals)


def _csv_error(path: str, msg: str, lines: _Lines, ncols: int, header_line: int) -> InputError:
    if "straddl" in msg:
        return InputError(f"a data line is longer than {CSV_BLOCK_BYTES >> 20} MiB: not a "
                          f"CSV log", path=path)
    if "Expected" in msg and "columns, got" in msg:
        bad = lines.bad_field_count(ncols)
        if bad is not None and bad[1] is None:
            return InputError(f"line is longer than {MAX_HEADER_LINE_BYTES >> 20} MiB, or holds "
                              f"a field the csv module cannot take: not a CSV log", path=path,
                              where=f"line {bad[0]}")
        if bad is not None:
            line, n = bad
            return InputError(f"{n} field{'s' if n != 1 else ''} but the header (line "
                              f"{header_line}) has {ncols}", path=path, where=f"line {line}")
    return InputError(f"cannot parse as CSV: {msg}", path=path)


__all__ = [
    "RawTable",
    "read_table",
    "read_csv",
    "detect_format",
    "check_file",
    "sniff_delimiter",
    "sniff_decimal",
    "resolve_columns",
    "assemble",
    "check_time",
    "Resolution",
    "Resolved",
    "strings_to_float",
    "extra_column",
    "SUFFIXES",
]
