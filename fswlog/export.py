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
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from . import mcap
from . import params as params_mod
from .dataset import (
    BASE_TOPIC,
    EXTRA_TEXT_TOPIC,
    EXTRA_TOPIC,
    FLAG_SIGNALS,
    PARAM_RECORDS,
    REPLAY_TOPIC,
    StrictScan,
    WeldLog,
    _column_names,
    bad_fields,
    check_not_input,
    flag_column,
    load,
    max_hold_s,
    zero_order_hold,
)
from .errors import FswlogError, InputError, McapError
from .io.cells import from_numpy
from .io.suffixes import is_mcap
from .io.timestamps import looks_like_datetime
from .lazy import deferred
from .mcap import ChannelInfo, ScanHooks
from .mcap.decode import Block
from .outputs import atomic_output
from .signals import LOG_BY_NAME, LOG_SIGNALS, REPLAY_BY_NAME, REPLAY_SIGNALS
from .version import __version__

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq
else:  # imported on first use (fswlog.lazy): pq for Parquet, pcsv for CSV only
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")
    pcsv = deferred("pyarrow.csv")
    pq = deferred("pyarrow.parquet")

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
                arr = from_numpy(ints, pa.int8(), missing if mask is None else missing | mask)
            else:
                arr = from_numpy(v, pa.float64(), mask)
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
    return _times_as_text(tbl) if _needs_time_text(tbl) else tbl


def _needs_time_text(tbl: pa.Table) -> bool:
    """True if the first time cell of *tbl* would be read back as a date-time clock."""
    if tbl.num_rows == 0 or "time_s" not in tbl.column_names:
        return False
    col = tbl.column(tbl.column_names.index("time_s"))
    if not pa.types.is_floating(col.type):
        return False
    first = pc.cast(col.slice(0, 1), pa.string())[0].as_py()
    return first is not None and looks_like_datetime(first)


def _times_as_text(tbl: pa.Table) -> pa.Table:
    """*tbl* with its time column as the shortest round-trip text of each time."""
    i = tbl.column_names.index("time_s")
    texts = pa.array([repr(float(x)) for x in tbl.column(i).to_numpy()], type=pa.string())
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


# --- an MCAP file, block by block ----------------------------------------------------

#: Rows per batch of a streamed export (a Parquet row group each).
BATCH_ROWS = 131072
_ROW_TOPICS = (BASE_TOPIC, REPLAY_TOPIC, EXTRA_TOPIC, EXTRA_TEXT_TOPIC)


class _Survey(StrictScan):
    """Pass 1 of a streamed export: every channel checked as
    :func:`fswlog.dataset.read_mcap` reads it (``odd``: why the file is read whole
    instead), the multi-rate signals kept, the fields and the flags' values noted."""

    def __init__(self) -> None:
        super().__init__()
        self.meta: dict[str, dict[str, str]] = {}
        self.rows: dict[str, int] = {}
        self.fields: dict[str, tuple[str, ...]] = {}
        self.sparse: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self.not_flag: set[str] = set()  # flag fields with a finite value other than 0/1
        self.names: dict[str, list[str]] = {}

    def channel(self, info: ChannelInfo) -> None:
        if not self.check_channel(info):
            return
        topic = info.topic
        if topic in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC):
            names = _column_names(info.metadata)
            if names is None or len(set(names)) != len(names):
                return self.fail(f"column names of {topic}")
            self.names[topic] = names
        elif topic != BASE_TOPIC and topic != REPLAY_TOPIC:
            name = topic[len(BASE_TOPIC) + 1:]
            if info.metadata.get("fswlog.role") == "multi_rate":
                self.sparse.setdefault(name, ([], []))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self.meta[name] = values

    def block(self, topic: str, columns: Block) -> None:
        if topic not in self.topics or bad_fields(columns):
            return self.fail(f"a field of {topic} does not match its schema")
        if not self.in_order(topic, columns["log_time_ns"]):
            return
        n = len(columns["log_time_ns"])
        self.rows[topic] = self.rows.get(topic, 0) + n
        names = tuple(columns)
        if self.fields.setdefault(topic, names) != names:
            return self.fail(f"a field is missing from some {topic} messages")
        if topic == BASE_TOPIC:
            if "time_s" not in columns:
                return self.fail("/weld has no time_s")
            if not self.increasing(topic, columns["time_s"]):
                return
        elif topic == EXTRA_TOPIC:
            vals = columns.get("values")
            if vals is None or vals.ndim != 2 or vals.shape[1] != len(self.names[topic]):
                return self.fail("/weld/extra values do not fit its column names")
        elif topic != REPLAY_TOPIC:
            name = topic[len(BASE_TOPIC) + 1:]
            if "time_s" not in columns or name not in columns:
                return self.fail(f"{topic} lacks a field")
            if not self.increasing(topic, columns["time_s"]):
                return
            ts, vs = self.sparse.setdefault(name, ([], []))
            ts.append(np.array(columns["time_s"], dtype=float))
            vs.append(np.array(columns[name], dtype=float))
            names = (name,)
        for k in names:
            if k in FLAG_SIGNALS and k not in self.not_flag:
                v = columns[k]
                ok = v[np.isfinite(v)]
                if not np.all((ok == 0.0) | (ok == 1.0)):
                    self.not_flag.add(k)

    def text(self, topic: str, log_time_ns: int, values: list[str]) -> None:
        if self.in_order(topic, np.array([log_time_ns], dtype=np.uint64)):
            self.rows[topic] = self.rows.get(topic, 0) + 1


class _Rows(ScanHooks):
    """Pass 2: /weld, /replay and the unmapped columns joined row by row, handed on in
    batches of :data:`BATCH_ROWS` rows."""

    def __init__(self, topics: set[str], emit: Callable[[dict[str, Any]], None]) -> None:
        self.queues: dict[str, deque[dict[str, Any]]] = {t: deque() for t in topics}
        self.have = dict.fromkeys(topics, 0)
        self.emit = emit
        self.done = 0
        self.text_rows: list[list[str]] = []

    def block(self, topic: str, columns: Block) -> None:
        if topic in self.queues and len(columns["log_time_ns"]):
            n = len(columns["log_time_ns"])
            self.queues[topic].append({k: np.array(v) for k, v in columns.items()
                                       if k != "log_time_ns"} | {"_n": n})
            self.have[topic] += n
            self._advance(final=False)

    def text(self, topic: str, log_time_ns: int, values: list[str]) -> None:
        if topic in self.queues:
            self.text_rows.append(values)
            if len(self.text_rows) >= 4096:
                self._flush_text()

    def _flush_text(self) -> None:
        if self.text_rows:
            n = len(self.text_rows)
            self.queues[EXTRA_TEXT_TOPIC].append({"rows": self.text_rows, "_n": n})
            self.have[EXTRA_TEXT_TOPIC] += n
            self.text_rows = []
            self._advance(final=False)

    def _advance(self, *, final: bool) -> None:
        while True:
            ready = min(self.have.values()) - self.done
            if ready <= 0 or (ready < BATCH_ROWS and not final):
                return
            m = min(ready, BATCH_ROWS)
            self.emit({t: self._take(t, m) for t in self.queues})
            self.done += m

    def _take(self, topic: str, m: int) -> dict[str, Any]:
        q = self.queues[topic]
        parts: list[dict[str, Any]] = []
        need = m
        while need:
            head = q[0]
            k = min(need, head["_n"])
            if k == head["_n"]:
                parts.append(q.popleft())
            else:
                parts.append({f: v[:k] for f, v in head.items() if f != "_n"} | {"_n": k})
                q[0] = {f: v[k:] for f, v in head.items() if f != "_n"} | {"_n": head["_n"] - k}
            need -= k
        out: dict[str, Any] = {}
        for f in parts[0]:
            if f == "_n":
                continue
            if f == "rows":
                out[f] = [r for p in parts for r in p[f]]
            else:
                out[f] = np.concatenate([p[f] for p in parts]) if len(parts) > 1 else parts[0][f]
        return out

    def finish(self) -> None:
        self._flush_text()
        self._advance(final=True)


def export_mcap(path: str | os.PathLike[str], output: str | os.PathLike[str], *,
                force: bool = False, hold: bool = True) -> tuple[int, dict[str, int]] | None:
    """Export an MCAP weld log block by block (memory does not grow with the log): the
    same rows, columns, values and metadata as :func:`export` of
    :func:`fswlog.dataset.load` of it (a Parquet file in row groups of
    :data:`BATCH_ROWS` rows). Returns (rows, held counts), or None — nothing written —
    when the file is not the plain case (a channel :func:`~fswlog.dataset.read_mcap`
    would leave out or warn about, a truncated file, any warning): export it whole."""
    src, p = os.fspath(path), os.fspath(output)
    sv = _Survey()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            contents = mcap.scan(src, sv)
    except (FswlogError, OSError):
        return None
    if caught or sv.odd or contents is None or contents.truncated_at is not None \
            or contents.unknown:
        return None
    n = sv.rows.get(BASE_TOPIC, 0)
    if n == 0 or any(sv.rows.get(t, n) != n for t in _ROW_TOPICS[1:]):
        return None
    fmt = export_format(p)
    check_not_input(p, [src])
    param_records = {k: v for k, v in sv.meta.items() if k in PARAM_RECORDS}
    exp = (params_mod.from_metadata(param_records, path=src) if param_records
           else params_mod.Experiment())
    meta_log = WeldLog(time_s=np.empty(0), experiment=exp,
                       metadata={k: v for k, v in sv.meta.items()
                                 if k not in PARAM_RECORDS})
    sparse = {k: (np.concatenate(ts) if ts else np.empty(0),
                  np.concatenate(vs) if vs else np.empty(0))
              for k, (ts, vs) in sv.sparse.items() if k in LOG_BY_NAME}
    weld_fields = set(sv.fields.get(BASE_TOPIC, ()))
    replay_fields = set(sv.fields.get(REPLAY_TOPIC, ())) - {"log_time_ns", "time_s"}
    plan: list[tuple[str, str, str]] = [("time_s", BASE_TOPIC, "time_s")]
    for sig in LOG_SIGNALS[1:]:
        if sig.name in sparse:
            plan.append((sig.name, "sparse", sig.name))
        elif sig.name in weld_fields:
            plan.append((sig.name, BASE_TOPIC, sig.name))
    for i, name in enumerate(sv.names.get(EXTRA_TOPIC, []) if EXTRA_TOPIC in sv.rows else []):
        plan.append((name, EXTRA_TOPIC, str(i)))
    for i, name in enumerate(sv.names.get(EXTRA_TEXT_TOPIC, [])
                             if EXTRA_TEXT_TOPIC in sv.rows else []):
        plan.append((name, EXTRA_TEXT_TOPIC, str(i)))
    if REPLAY_TOPIC in sv.rows:
        for sig in REPLAY_SIGNALS[1:]:
            if sig.name in replay_fields:
                plan.append((sig.name, REPLAY_TOPIC, sig.name))
    names = [c[0] for c in plan]
    if (len(set(names)) != len(names) or set(sparse) & weld_fields
            or any(w in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC) and column_unit(name) is not None
                   for name, w, _k in plan)):
        return None  # an unmapped column named like a signal, a signal twice: whole
    flags = {name for name, where, _k in plan
             if name in FLAG_SIGNALS and name not in sv.not_flag}
    fields: list[pa.Field] = []
    for name, where, _key in plan:
        typ = (pa.string() if where == EXTRA_TEXT_TOPIC else
               pa.int8() if name in flags else pa.float64())
        unit = column_unit(name)
        fields.append(pa.field(name, typ, metadata=None if unit is None else {"unit": unit}))
    schema = pa.schema(fields, metadata=schema_metadata(meta_log, names))
    held: dict[str, int] = {}
    limits = {k: max_hold_s(t) for k, (t, _v) in sparse.items()}
    topics = {t for t in _ROW_TOPICS if t in sv.rows}

    def batch(rows: dict[str, Any]) -> pa.RecordBatch:
        t = rows[BASE_TOPIC]["time_s"]
        arrays: list[pa.Array] = []
        for (name, where, key), fld in zip(plan, fields, strict=True):
            mask: np.ndarray | None = None
            if where == EXTRA_TEXT_TOPIC:
                i = int(key)
                arrays.append(pa.array([r[i] if i < len(r) else "" for r in
                                        rows[where]["rows"]], type=pa.string()))
                continue
            if where == "sparse":
                ts, vs = sparse[name]
                v, h = zero_order_hold(t, ts, vs, max_hold_s=limits[name])
                if hold:
                    if h:
                        held[name] = held.get(name, 0) + h
                    mask = t < ts[0] if len(ts) else np.ones(len(t), dtype=bool)
                else:
                    idx = np.searchsorted(ts, t, side="left")
                    ok = idx < len(ts)
                    hit = np.zeros(len(t), dtype=bool)
                    hit[ok] = ts[idx[ok]] == t[ok]
                    mask = ~hit
            elif where == EXTRA_TOPIC:
                v = rows[where]["values"][:, int(key)]
            else:
                v = rows[where][key]
            if fld.type == pa.int8():
                miss = ~np.isfinite(v)
                ints = np.where(miss, 0, v).astype(np.int8)
                arrays.append(from_numpy(ints, pa.int8(), miss if mask is None else miss | mask))
            else:
                arrays.append(from_numpy(v, pa.float64(), mask))
        return pa.RecordBatch.from_arrays(arrays, schema=schema)

    with atomic_output(p, force=force) as f:
        state: dict[str, Any] = {}

        def emit(rows: dict[str, Any]) -> None:
            tbl = pa.Table.from_batches([batch(rows)], schema=schema)
            if fmt == "csv":
                if "text" not in state:
                    state["text"] = _needs_time_text(tbl)
                    f.write((",".join(_csv_field(n) for n in names) + "\n").encode("utf-8"))
                pcsv.write_csv(_times_as_text(tbl) if state["text"] else tbl, f,
                               write_options=pcsv.WriteOptions(include_header=False,
                                                               quoting_style="needed"))
            else:
                if "writer" not in state:
                    # dictionary pages only for flags and text: trying them on each row
                    # group of noisy floats costs several times the encoding
                    state["writer"] = pq.ParquetWriter(
                        f, schema, compression="zstd",
                        use_dictionary=[fl.name for fl in fields
                                        if fl.type != pa.float64()])
                state["writer"].write_table(tbl, row_group_size=BATCH_ROWS)

        join = _Rows(topics, emit)
        with warnings.catch_warnings(record=True) as caught2:
            warnings.simplefilter("always")
            second = mcap.scan(src, join, topics=topics)
        join.finish()
        if caught2 or second is None or join.done != n:
            raise McapError("changed while it was exported", path=src)
        if "writer" in state:
            state["writer"].close()
    return n, {name: held[name] for name in names if name in held}


def export_path(path: str | os.PathLike[str], output: str | os.PathLike[str], *,
                force: bool = False, hold: bool = True, mapping: str | None = None,
                add: Sequence[str | os.PathLike[str]] = (),
                offsets_s: dict[str, float] | None = None) -> tuple[int, dict[str, int]]:
    """``fswlog export``: an MCAP file block by block (:func:`export_mcap`), anything
    else — a raw log, ``--add``, a file that is not the plain case — loaded whole
    (:func:`fswlog.dataset.load`) and :func:`export` ed. Returns (rows, held counts)."""
    if is_mcap(os.fspath(path)) and not add and not offsets_s:
        done = export_mcap(path, output, force=force, hold=hold)
        if done is not None:
            return done
    log = load(path, mapping=mapping, add=add, offsets_s=offsets_s)
    return log.n_rows, export(log, output, force=force, hold=hold)
