"""Export a weld log to CSV or Parquet: every channel on the base clock (zero-order
hold), canonical column names, replay outputs included.

Floats are written in their shortest round-trip form, so a CSV that was ingested comes
back bit for bit. A multi-rate signal's rows before its first sample are empty cells.
"""

from __future__ import annotations

import os

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
import pyarrow.parquet as pq

from .dataset import WeldLog, check_not_input
from .errors import InputError
from .outputs import atomic_output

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


def table(log: WeldLog, *, hold: bool = True) -> tuple[pa.Table, dict[str, int]]:
    """The base-clock table as a pyarrow Table and the held-sample counts. With
    *hold* false, multi-rate signals keep their native samples only (empty cells in
    between, as in a source CSV) instead of the zero-order hold."""
    cols, held = log.on_base_clock()
    arrays: dict[str, pa.Array] = {}
    for name, v in cols.items():
        if v.dtype == object:
            arrays[name] = pa.array(list(v), type=pa.string())
        elif name in log.sparse:
            if hold:
                # rows before the signal's first sample: empty, not NaN
                first = log.sparse[name][0]
                mask = log.time_s < first[0] if len(first) else np.ones(len(v), dtype=bool)
            else:
                mask = ~native_rows(log, name)
                held.pop(name, None)
            arrays[name] = pa.array(v, mask=mask, type=pa.float64())
        else:
            arrays[name] = pa.array(v, type=pa.float64())
    return pa.table(arrays), held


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
            pcsv.write_csv(tbl, f, write_options=pcsv.WriteOptions(
                include_header=False, quoting_style="needed"))
        else:
            pq.write_table(tbl, f, compression="zstd")
    return held
