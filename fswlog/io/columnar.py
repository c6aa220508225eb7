"""Column-oriented raw logs: Parquet (pyarrow), MATLAB ``.mat`` (scipy.io) and ASAM MF4
(asammdf, an optional extra: ``pip install 'fswlog[mf4]'``).

Each reader turns the file into named source columns, matches them with
:func:`~fswlog.io.resolve.resolve_columns` and hands them to
:func:`~fswlog.io.table.assemble`, so header units, MAP files, sign folding, the clock
checks and the plausibility warnings work exactly as for CSV. Places in these files are
0-based row indices (``"row index 11"``).

- Parquet: column names are the headers; a field metadata key ``unit`` wins over a unit
  written in the name. Nulls are "no sample"; NaN is a sample that is not finite.
  Integer, float, decimal and boolean columns are numbers; a string column is parsed like
  CSV cells.
- MAT (v4 to v7; v7.3/HDF5 is refused): every top-level vector is a column named by its
  variable; the fields of a struct are ``struct.field`` (or bare field names when the
  file holds nothing but that one struct). A MAT file has no empty cells, so every value
  is present (a NaN is present but not finite). Scalars, matrices and vectors of another
  length than ``time_s`` are listed in the notes.
- MF4/MDF: channel names are the headers and channel units their units. The group with
  the most samples is the base clock; its master channel is ``time_s`` unless a channel
  is mapped to it. Channels of slower groups are placed on the base row nearest to each
  of their samples (within half a base period) and are "no sample" elsewhere.
"""

from __future__ import annotations

import gc
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..lazy import deferred
from .cells import BadCell, cell_text, extra_column, strings_to_float, to_numpy
from .checks import check_time
from .mapping import Mapping
from .resolve import resolve_columns
from .table import RawTable, assemble
from .timestamps import (
    EPOCH_NS,
    Clock,
    datenum_clock,
    looks_like_datenum,
    parse_text_clock,
    timestamp_clock,
)

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
else:  # imported on first use (fswlog.lazy)
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")
    pq = deferred("pyarrow.parquet")


def _row(i: int) -> str:
    return f"row index {i}"


def _text_error(path: str, header: str, bad: BadCell) -> InputError:
    return InputError(f"text {cell_text(bad.text)} in a number column", path=path,
                      where=f"{_row(bad.index)}, column {header!r}")


def _unnamed_note(i: int) -> str:
    return f"column {i + 1} has no name: ignored"


# --- Parquet ------------------------------------------------------------------------------------


def _arrow_numbers(col: pa.ChunkedArray, header: str, path: str) -> tuple[np.ndarray,
                                                                         np.ndarray]:
    """A pyarrow column as (float64 values with NaN for null, present mask)."""
    t = col.type
    if pa.types.is_dictionary(t):
        col = col.cast(t.value_type)
        t = t.value_type
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        try:
            return strings_to_float(col)
        except BadCell as bad:
            raise _text_error(path, header, bad) from None
    if pa.types.is_null(t):
        n = len(col)
        return np.full(n, np.nan), np.zeros(n, dtype=bool)
    if not (pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_decimal(t)
            or pa.types.is_boolean(t)):
        raise InputError(f"column has type {t}; a number column is expected", path=path,
                         where=f"column {header!r}")
    values = to_numpy(pc.cast(col, pa.float64(), safe=False))
    present = np.asarray(to_numpy(pc.is_valid(col)), dtype=bool)
    return np.array(values, dtype=np.float64), present


def _arrow_extra(col: pa.ChunkedArray) -> np.ndarray:
    """An unmapped Parquet column: float64 for numbers, else an object array of str."""
    t = col.type
    if pa.types.is_dictionary(t):
        col = col.cast(t.value_type)
        t = t.value_type
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        return extra_column(col)
    if (pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_decimal(t)
            or pa.types.is_boolean(t) or pa.types.is_null(t)):
        return _arrow_numbers(col, "", "")[0]
    return np.asarray(["" if v is None else str(v) for v in col.to_pylist()], dtype=object)


def read_parquet(path: str, *, mapping: Mapping | None = None,
                 required: Sequence[str] = ("time_s",), guess_time: bool = False) -> RawTable:
    """Read a Parquet weld log. See :func:`fswlog.io.read_table`."""
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise InputError(f"not a readable Parquet file: {err}", path=path) from err
    headers = [str(n) for n in schema.names]
    units: list[str | None] = []
    for f in schema:
        meta = f.metadata or {}
        unit = meta.get(b"unit")
        units.append(unit.decode("utf-8", errors="replace") if unit is not None else None)
    # the columns are resolved from the schema first: pyarrow cannot read a table with
    # duplicate column names, which resolve_columns names in one line
    res = resolve_columns(headers, path=path, mapping=mapping, required=required,
                          header_units=units, time_index=0 if guess_time else None)
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise InputError(f"not a readable Parquet file: {err}", path=path) from err
    clock = _arrow_clock(table.column(res.signals["time_s"].index), path,
                         mapping.time_format if mapping is not None else None)
    data = {name: _arrow_numbers(table.column(r.index), r.header, path)
            for name, r in res.signals.items() if not (name == "time_s" and clock)}
    extra = {h: _arrow_extra(table.column(i)) for i, h in res.extras}
    notes = [_unnamed_note(i) for i in res.unnamed]
    return assemble(path=path, source_format="parquet", n_rows=table.num_rows, resolution=res,
                    data=data, extra=extra, notes=notes, locate=_row, clock=clock)


def _arrow_clock(col: pa.ChunkedArray, path: str, fmt: str | None) -> Clock | None:
    """The clock of a Parquet time column that holds date-times: a ``timestamp``
    column, date-time text, or numbers in the MAP file's epoch or datenum format."""
    t = col.type
    if pa.types.is_timestamp(t):
        return timestamp_clock(col)
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        valid = col.drop_null()
        first = str(valid[0].as_py()) if len(valid) else ""
        if fmt is not None or (first and not _is_float_text(first)):
            return parse_text_clock(col, path=path, fmt=fmt, locate=_row)
        return None
    if fmt in EPOCH_NS and pa.types.is_integer(t):
        arr = col.combine_chunks()
        present = np.asarray(pc.is_valid(arr).to_numpy(zero_copy_only=False), dtype=bool)
        ints = np.asarray(arr.cast(pa.int64()).fill_null(0).to_numpy(zero_copy_only=False),
                          dtype=np.int64)
        return Clock(ints * np.int64(EPOCH_NS[fmt]), present, fmt)
    if fmt is not None:
        vals, present = _arrow_numbers(col, "time_s", path)
        return numeric_time(vals, present, fmt)
    return None


def _is_float_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def numeric_time(values: np.ndarray, present: np.ndarray, fmt: str) -> Clock:
    """A :class:`Clock` from numeric stamps in a MAP file's time format (epoch or
    datenum); epoch stamps are rounded to whole nanoseconds."""
    if fmt == "datenum":
        return datenum_clock(values, present)
    if fmt not in EPOCH_NS:
        raise InputError(f"time format {fmt!r} needs text stamps, but the time column "
                         f"holds numbers")
    v = np.where(present, values, 0.0)
    return Clock(np.round(v * EPOCH_NS[fmt]).astype(np.int64), present, fmt)


# --- MATLAB -------------------------------------------------------------------------------------


def _mat_candidates(mat: dict[str, Any]) -> tuple[list[tuple[str, Any]], list[str]]:
    """(name, value) of every variable and struct field, and notes on what was skipped."""
    top = {k: v for k, v in mat.items() if not k.startswith("__")}
    structs = [k for k, v in top.items() if isinstance(v, dict)]
    bare = len(structs) == 1 and len(top) == 1
    out: list[tuple[str, Any]] = []
    notes: list[str] = []
    for k, v in top.items():
        if isinstance(v, dict):
            for f, fv in v.items():
                name = f if bare else f"{k}.{f}"
                if isinstance(fv, dict):
                    notes.append(f"mat: nested struct {k}.{f} not read")
                else:
                    out.append((name, fv))
        else:
            out.append((k, v))
    return out, notes


def _mat_vector(value: Any) -> np.ndarray | None:
    """A MAT value as a 1-D numeric or object (text) array, or None if it is no vector."""
    if isinstance(value, list):
        if all(isinstance(x, str) for x in value):
            return np.asarray(value, dtype=object)
        return None
    a = np.asarray(value)
    if a.ndim != 1:
        return None
    if a.dtype.kind in "biuf":
        return a
    if a.dtype.kind in "OU" and all(isinstance(x, str) for x in a):
        return a.astype(object)
    return None


def _mat_kind(value: Any) -> str:
    """What a MAT value that is no column is, for the note that skips it."""
    a = np.asarray(value) if not isinstance(value, list) else None
    if a is None:
        return f"cell array of {len(value)}"
    if a.dtype.kind == "U":
        return "text"
    return "x".join(map(str, a.shape)) or "scalar"


def read_mat(path: str, *, mapping: Mapping | None = None,
             required: Sequence[str] = ("time_s",)) -> RawTable:
    """Read a MATLAB .mat weld log. See :func:`fswlog.io.read_table`."""
    import scipy.io  # heavy (half a second): only for .mat files

    try:
        mat = scipy.io.loadmat(path, simplify_cells=True)
    except NotImplementedError as err:  # scipy's answer to v7.3 (HDF5) files
        raise InputError("MATLAB v7.3 (HDF5) files are not supported; save with "
                         "save(..., '-v7')", path=path) from err
    except Exception as err:  # scipy raises many types on corrupt files
        raise InputError(f"not a readable MATLAB file: {err}", path=path) from err
    candidates, notes = _mat_candidates(mat)
    vectors: list[tuple[str, np.ndarray]] = []
    for name, value in candidates:
        vec = _mat_vector(value)
        if vec is None:
            notes.append(f"mat: variable {name!r} ({_mat_kind(value)}) is not a column: "
                         f"not read")
        else:
            vectors.append((name, vec))
    headers = [n for n, _ in vectors]
    res = resolve_columns(headers, path=path, mapping=mapping, required=required)
    n_rows = len(vectors[res.signals["time_s"].index][1])
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        vec = vectors[r.index][1]
        if len(vec) != n_rows:
            raise InputError(f"variable has {len(vec)} values but time_s has {n_rows}",
                             path=path, where=f"variable {r.header!r}")
        if vec.dtype == object:
            try:
                data[name] = strings_to_float(pa.array(list(vec), type=pa.string()))
            except BadCell as bad:
                raise _text_error(path, r.header, bad) from None
        else:
            data[name] = (vec.astype(np.float64), np.ones(n_rows, dtype=bool))
    extra: dict[str, np.ndarray] = {}
    for i, h in res.extras:
        vec = vectors[i][1]
        if len(vec) != n_rows:
            notes.append(f"mat: variable {h!r} has {len(vec)} values, not {n_rows}: not read")
        elif vec.dtype == object:
            extra[h] = extra_column(pa.array(list(vec), type=pa.string()))
        else:
            extra[h] = vec.astype(np.float64)
    fmt = mapping.time_format if mapping is not None else None
    t_vals, t_pres = data["time_s"]
    clock = None
    if fmt is not None:
        clock = numeric_time(t_vals, t_pres, fmt)
    elif looks_like_datenum(t_vals):
        clock = datenum_clock(t_vals, t_pres)
    return assemble(path=path, source_format="mat", n_rows=n_rows, resolution=res, data=data,
                    extra=extra, notes=notes, locate=_row, clock=clock)


# --- MF4 ------------------------------------------------------------------------------------------


def _import_mdf() -> Any:
    try:
        from asammdf import MDF
    except ImportError as err:
        raise InputError("reading MF4 needs the optional dependency asammdf: "
                         "pip install 'fswlog[mf4]'") from err
    return MDF


def _mdf_samples(samples: np.ndarray) -> np.ndarray:
    """Channel samples as float64, or an object array of str for anything else."""
    a = np.asarray(samples)
    if a.ndim == 1 and a.dtype.kind in "biuf":
        return a.astype(np.float64)
    out = []
    for v in a:
        if isinstance(v, bytes):
            out.append(v.decode("utf-8", errors="replace").rstrip("\x00"))
        else:
            out.append(str(v))
    return np.asarray(out, dtype=object)


def _open_mdf(MDF: Any, path: str) -> Any:
    """``MDF(path)``, or an :class:`InputError` for a file asammdf cannot open.

    When asammdf fails half way (a truncated file from a logger that crashed), the
    half-built object's ``__del__`` raises too, and Python would print that traceback
    on stderr; it is dropped here, while the object is freed (with the ResourceWarning
    for the temporary file asammdf opened and can no longer close)."""
    message = None
    previous = sys.unraisablehook

    def hook(unraisable: sys.UnraisableHookArgs) -> None:
        if "asammdf" not in (getattr(unraisable.object, "__module__", None) or ""):
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        try:
            return MDF(path)
        except Exception as err:  # asammdf raises many types on corrupt files
            message = f"not a readable MF4/MDF file: {err}"
        with warnings.catch_warnings():  # its temporary file is closed by being freed
            warnings.simplefilter("ignore", ResourceWarning)
            gc.collect()  # the traceback is gone: free the half-built object now
    finally:
        sys.unraisablehook = previous
    raise InputError(message, path=path)


def read_mf4(path: str, *, mapping: Mapping | None = None,
             required: Sequence[str] = ("time_s",)) -> RawTable:
    """Read an ASAM MDF (MF4) weld log. See :func:`fswlog.io.read_table`."""
    MDF = _import_mdf()
    with open(path, "rb") as f:
        magic = f.read(8)
    if magic not in (b"MDF     ", b"UnFinMF "):
        raise InputError("not an MF4/MDF file: no MDF identification block", path=path)
    mdf = _open_mdf(MDF, path)
    try:
        groups: list[tuple[str, np.ndarray, list[tuple[str, str, np.ndarray]]]] = []
        for gi, grp in enumerate(mdf.groups):
            master_index = mdf.masters_db.get(gi)
            master_name = (grp.channels[master_index].name
                           if master_index is not None else "time")
            stamps = np.asarray(mdf.get_master(gi), dtype=np.float64)
            chans = []
            for ci, ch in enumerate(grp.channels):
                if ci == master_index:
                    continue
                sig = mdf.get(group=gi, index=ci, raw=False)
                chans.append((sig.name or ch.name, sig.unit or "", np.asarray(sig.samples)))
            groups.append((master_name, stamps, chans))
    except InputError:
        raise
    except Exception as err:  # as above
        raise InputError(f"cannot read MF4 channels: {err}", path=path) from err
    finally:
        mdf.close()

    if not groups or max(len(g[1]) for g in groups) == 0:
        raise InputError("MF4 file holds no samples", path=path)
    base = max(range(len(groups)), key=lambda g: (len(groups[g][1]), -g))
    base_t = groups[base][1]
    n_rows = len(base_t)

    names = [c[0] for g in groups for c in g[2]]
    dupes = {n for n in names if names.count(n) > 1}
    headers = [groups[base][0]]
    units: list[str | None] = ["s"]
    cols: list[tuple[int, np.ndarray]] = [(base, base_t)]
    for gi, (_, _, chans) in enumerate(groups):
        for name, unit, samples in chans:
            headers.append(f"{name}#{gi}" if name in dupes else name)
            units.append(unit or None)
            cols.append((gi, samples))
    notes = [f"mf4: base clock from group {base} ({n_rows} samples)"]
    if dupes:
        notes.append(f"mf4: channel names in several groups renamed name#group: "
                     f"{', '.join(sorted(dupes))}")

    res = resolve_columns(headers, path=path, mapping=mapping, required=required,
                          header_units=units, time_index=0)
    t_index = res.signals["time_s"].index
    if cols[t_index][0] != base:
        raise InputError(f"time_s must come from the base clock (group {base})", path=path,
                         where=f"channel {headers[t_index]!r}")
    t_raw = _mdf_samples(cols[t_index][1])
    if t_raw.dtype == object:
        raise InputError("time channel holds text", path=path,
                         where=f"channel {headers[t_index]!r}")
    if len(groups) > 1:  # placing slower groups needs a strictly increasing base clock
        check_time(path, base_t, np.ones(n_rows, dtype=bool), base_t, _row,
                   f"master channel {groups[base][0]!r} of group {base}")
    half = float(np.median(np.diff(base_t))) / 2 if n_rows > 1 else np.inf

    def place(i: int) -> tuple[np.ndarray, np.ndarray]:
        gi, samples = cols[i]
        vals = _mdf_samples(samples)
        if gi == base:
            return vals, np.ones(n_rows, dtype=bool)
        stamps = groups[gi][1]
        if n_rows == 1:
            idx = np.zeros(len(stamps), dtype=np.intp)
        else:  # nearest base row
            pos = np.clip(np.searchsorted(base_t, stamps), 1, n_rows - 1)
            idx = np.where(stamps - base_t[pos - 1] <= base_t[pos] - stamps, pos - 1, pos)
        off = np.abs(base_t[idx] - stamps) > half
        where = f"channel {headers[i]!r}"
        if off.any():
            k = int(np.argmax(off))
            raise InputError(f"sample at t = {float(stamps[k])!r} s (group {gi}) is not on "
                             f"the base clock of group {base}", path=path,
                             where=f"sample {k}, {where}")
        if len(np.unique(idx)) != len(idx):
            raise InputError(f"group {gi} is sampled faster than the base clock (group "
                             f"{base})", path=path, where=where)
        pres = np.zeros(n_rows, dtype=bool)
        pres[idx] = True
        if vals.dtype == object:
            full = np.full(n_rows, "", dtype=object)
        else:
            full = np.full(n_rows, np.nan)
        full[idx] = vals
        return full, pres

    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        vals, pres = (t_raw, np.ones(n_rows, dtype=bool)) if r.index == t_index else place(
            r.index)
        if vals.dtype == object:
            raise InputError("channel holds text, not numbers", path=path,
                             where=f"channel {r.header!r}")
        data[name] = (vals, pres)
    extra = {h: place(i)[0] for i, h in res.extras}
    if len(groups) > 1:
        notes.append(f"mf4: {len(groups) - 1} other group(s) placed on the base clock")
    return assemble(path=path, source_format="mf4", n_rows=n_rows, resolution=res, data=data,
                    extra=extra, notes=notes, locate=_row)


# --- TDMS ---------------------------------------------------------------------------------------


def _import_tdms() -> Any:
    try:
        from nptdms import TdmsFile
    except ImportError as err:
        raise InputError("reading TDMS needs the optional dependency npTDMS: "
                         "pip install 'fswlog[tdms]'") from err
    return TdmsFile


#: Header of the clock made from a TDMS channel's waveform properties.
WAVEFORM_CLOCK = "wf_start_time+wf_increment"


def _waveform_clock(channel: Any, n: int) -> Clock | None:
    """The clock of a TDMS waveform channel: ``wf_start_time`` (absolute, or 0) plus k
    times ``wf_increment`` [s], in whole nanoseconds; None without ``wf_increment``."""
    props = channel.properties
    inc = props.get("wf_increment")
    if inc is None:
        return None
    inc_ns = int(round(float(inc) * 1e9))
    start = props.get("wf_start_time")
    start_ns = 0 if start is None else int(np.datetime64(start, "ns").astype(np.int64))
    fmt = "wf_start_time" if start is not None else "wf_increment"
    ns = np.int64(start_ns) + np.arange(n, dtype=np.int64) * np.int64(inc_ns)
    return Clock(ns, np.ones(n, dtype=bool), fmt)


def read_tdms(path: str, *, mapping: Mapping | None = None,
              required: Sequence[str] = ("time_s",)) -> RawTable:
    """Read a LabVIEW TDMS weld log (npTDMS, an optional extra). See
    :func:`fswlog.io.read_table`.

    Channels are named ``"Group/Channel"``; their ``unit_string`` property is their unit.
    Every channel as long as the longest one is a column; shorter ones are listed in the
    notes. ``time_s`` is a (mapped or ``time_s``-named) time channel — numbers in seconds
    or date-times — else the waveform properties ``wf_start_time`` and ``wf_increment``
    of the first full-length channel. File properties are kept as metadata.
    """
    TdmsFile = _import_tdms()
    try:
        tdms = TdmsFile.read(path)
        chans = [(f"{g.name}/{c.name}", c, c[:]) for g in tdms.groups() for c in g.channels()]
        file_props = dict(tdms.properties)
    except Exception as err:  # npTDMS raises many types on corrupt files
        raise InputError(f"not a readable TDMS file: {err}", path=path) from err
    if not chans or max(len(d) for _, _, d in chans) == 0:
        raise InputError("TDMS file holds no samples", path=path)
    n_rows = max(len(d) for _, _, d in chans)
    notes = [f"tdms: channel {h!r} has {len(d)} values, not {n_rows}: not read"
             for h, _, d in chans if len(d) != n_rows]
    cols = [(h, c, d) for h, c, d in chans if len(d) == n_rows]
    headers = [h for h, _, _ in cols]
    units: list[str | None] = [str(c.properties.get("unit_string") or "") or None
                               for _, c, _ in cols]
    wf = _waveform_clock(cols[0][1], n_rows)
    if wf is not None:
        headers.append(WAVEFORM_CLOCK)
        units.append("s")
    res = resolve_columns(headers, path=path, mapping=mapping, required=required,
                          header_units=units,
                          time_index=len(headers) - 1 if wf is not None else None)
    t_index = res.signals["time_s"].index
    clock: Clock | None = None
    fmt = mapping.time_format if mapping is not None else None
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        if r.index == len(cols):  # the waveform clock
            clock = wf
            continue
        d = np.asarray(cols[r.index][2])
        if name == "time_s" and d.dtype.kind == "M":
            clock = Clock(d.astype("datetime64[ns]").astype(np.int64),
                          np.ones(n_rows, dtype=bool), "tdms timestamp")
            continue
        if d.dtype.kind not in "biuf":
            raise InputError("channel holds text, not numbers", path=path,
                             where=f"channel {r.header!r}")
        values = d.astype(np.float64)
        if name == "time_s" and fmt is not None:
            clock = numeric_time(values, np.ones(n_rows, dtype=bool), fmt)
            continue
        data[name] = (values, np.ones(n_rows, dtype=bool))
    if r_t := res.signals.get("time_s"):
        notes.append(f"tdms: time_s from {r_t.header!r}" if t_index < len(cols) else
                     "tdms: time_s from the waveform properties wf_start_time, wf_increment")
    extra: dict[str, np.ndarray] = {}
    for i, h in res.extras:
        if i == len(cols):
            continue
        d = np.asarray(cols[i][2])
        extra[h] = (d.astype(np.float64) if d.dtype.kind in "biuf"
                    else np.asarray([str(x) for x in d], dtype=object))
    if clock is not None and clock.format == "wf_increment":
        # no absolute start: seconds since the first sample, and no start time
        data["time_s"] = ((clock.ns - clock.ns[0]).astype(np.float64) / 1e9, clock.present)
        clock = None
    metadata = {str(k): str(v) for k, v in file_props.items()}
    return assemble(path=path, source_format="tdms", n_rows=n_rows, resolution=res, data=data,
                    extra=extra, notes=notes, locate=_row, metadata=metadata, clock=clock)


__all__ = ["read_parquet", "read_mat", "read_mf4", "read_tdms", "numeric_time"]
