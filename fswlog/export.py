"""Export a weld log to CSV or Parquet: every channel on the base clock (zero-order
hold), canonical column names, replay outputs included.

Floats are written in their shortest round-trip form, so a CSV that was ingested comes
back bit for bit. A multi-rate signal's rows before its first sample are empty cells.
Flags (:data:`fswlog.dataset.FLAG_SIGNALS`) are 8-bit integer columns (0/1) in both
formats, the dtypes :func:`fswlog.read` returns. A Parquet file carries each column's
unit in its field metadata (``unit``, which fswlog's Parquet reader reads back) and, in
the schema metadata, the units, the experiment parameters and the log's provenance
(:func:`schema_metadata`).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pcsv
import pyarrow.parquet as pq

from . import params as params_mod
from .dataset import FLAG_SIGNALS, WeldLog, check_not_input, flag_column
from .errors import InputError
from .io.timestamps import looks_like_datetime
from .outputs import atomic_output
from .signals import LOG_BY_NAME, REPLAY_BY_NAME
from .version import __version__

#: Schema-metadata keys of an exported Parquet file (values are JSON).
METADATA_KEYS = ("fswlog.version", "fswlog.units", "fswlog.parameters", "fswlog.provenance")

#: Output file ending -> export format.
FORMATS: dict[str, str] = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


def export_format(path: str) -> str:
    """``"csv"`` or ``"parquet"`` from the output file's extension."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise InputError(f"unknown export format {ext or '(none)'!r}; use .csv or .parquet",
                         path=path)
    return FORMATS[ext]


def native_rows(log: WeldLog, name: str) -> np.ndarray:
    """Bool per base row: True where multi-rate signal *name* has a native sample."""
    t = log.sparse[name][0]
    idx = np.searchsorted(t, log.time_s, side="left")
    ok = idx < len(t)
    hit = np.zeros(log.n_rows, dtype=bool)
    hit[ok] = t[idx[ok]] == log.time_s[ok]
    return hit


def column_unit(name: str) -> str | None:
    """The unit of canonical column *name* (``"1"`` for flags), None for an extra
    column of the source log."""
    sig = LOG_BY_NAME.get(name) or REPLAY_BY_NAME.get(name)
    return None if sig is None else sig.unit


def schema_metadata(log: WeldLog, names: list[str]) -> dict[str, str]:
    """The Parquet schema metadata (JSON values): ``fswlog.version``, ``fswlog.units``
    (column → unit, canonical columns), ``fswlog.parameters`` (the experiment file as
    sections, or null) and ``fswlog.provenance`` (the log's other metadata records —
    source file, its hash, fswlog version, replay — as :func:`fswlog.read` returns
    them)."""
    units = {n: u for n in names if (u := column_unit(n)) is not None}
    params = None if log.experiment is None else params_mod.to_dict(log.experiment)
    prov = {k: v for k, v in log.metadata.items()
            if not k.startswith("_") and k != "parameters"}
    values: list[object] = [__version__, units, params, prov]
    return {k: json.dumps(v, ensure_ascii=False) for k, v in zip(METADATA_KEYS, values,
                                                                  strict=True)}


def table(log: WeldLog, *, hold: bool = True) -> tuple[pa.Table, dict[str, int]]:
    """The base-clock table as a pyarrow Table and the held-sample counts. With
    *hold* false, multi-rate signals keep their native samples only (empty cells in
    between, as in a source CSV) instead of the zero-order hold. Flags are int8
    columns (missing rows null); each canonical field carries its ``unit`` in its
    metadata."""
    cols, held = log.on_base_clock()
    fields: list[pa.Field] = []
    arrays: list[pa.Array] = []
    for name, v in cols.items():
        if v.dtype == object:
            arr = pa.array(list(v), type=pa.string())
        else:
            mask: np.ndarray | None = None
            if name in log.sparse:
                if hold:
                    # rows before the signal's first sample: empty, not NaN
                    first = log.sparse[name][0]
                    mask = log.time_s < first[0] if len(first) else np.ones(len(v), dtype=bool)
                else:
                    mask = ~native_rows(log, name)
                    held.pop(name, None)
            flag = flag_column(v) if name in FLAG_SIGNALS else None
            if flag is not None:
                ints, missing = flag
                arr = pa.array(ints, mask=missing if mask is None else missing | mask,
                               type=pa.int8())
            else:
                arr = pa.array(v, mask=mask, type=pa.float64())
        unit = column_unit(name)
        fields.append(pa.field(name, arr.type,
                               metadata=None if unit is None else {"unit": unit}))
        arrays.append(arr)
    schema = pa.schema(fields, metadata=schema_metadata(log, list(cols)))
    return pa.Table.from_arrays(arrays, schema=schema), held


def _csv_times(tbl: pa.Table) -> pa.Table:
    """The table for CSV with a time column that reads back as seconds: pyarrow writes
    an integral double without a decimal point, and a first time cell of 10–19 digits
    (Unix seconds, e.g. ``1700000000``) would be read as an epoch date-time clock; then
    every time is written as its shortest round-trip text (``1700000000.0``, quoted)."""
    if tbl.num_rows == 0 or "time_s" not in tbl.column_names:
        return tbl
    i = tbl.column_names.index("time_s")
    col = tbl.column(i)
    if not pa.types.is_floating(col.type):
        return tbl
    first = pc.cast(col.slice(0, 1), pa.string())[0].as_py()
    if first is None or not looks_like_datetime(first):
        return tbl
    texts = pa.array([repr(float(x)) for x in col.to_numpy()], type=pa.string())
    return tbl.set_column(i, tbl.schema.field(i).with_type(pa.string()), texts)


def _csv_field(name: str) -> str:
    if any(c in name for c in ',"\n\r'):
        return '"' + name.replace('"', '""') + '"'
    return name


def export(log: WeldLog, path: str | os.PathLike[str], *, force: bool = False,
           hold: bool = True) -> dict[str, int]:
    """Write *log* to *path* (``.csv`` or ``.parquet``) atomically.

    Returns the number of held (zero-order-hold) rows per multi-rate signal (none with
    *hold* false: native samples only).
    """
    p = os.fspath(path)
    fmt = export_format(p)
    check_not_input(p, [log.path])
    tbl, held = table(log, hold=hold)
    with atomic_output(p, force=force) as f:
        if fmt == "csv":
            f.write((",".join(_csv_field(n) for n in tbl.column_names) + "\n").encode("utf-8"))
            pcsv.write_csv(_csv_times(tbl), f, write_options=pcsv.WriteOptions(
                include_header=False, quoting_style="needed"))
        else:
            pq.write_table(tbl, f, compression="zstd")
    return held
