"""The in-memory weld log and its path into and out of MCAP.

A :class:`WeldLog` holds one weld on its *base clock* (the rows of the source log):

- ``signals``: canonical signals that have a value on every row (dense);
- ``sparse``: multi-rate signals with their native samples only (a thermocouple sent at
  10 Hz over WLAN, with dropouts, arrives as empty cells between its samples);
- ``extra``: source columns that map to no canonical signal (kept, never dropped);
- ``replay``: replay outputs, one value per row, when the log has been replayed;
- ``experiment`` and ``metadata``: the parameters and provenance that travel with it.

Wherever signals are put on the base clock (export, replay) the rule is zero-order hold —
the value a real-time system would have seen — and the number of held samples is
reported (:meth:`WeldLog.on_base_clock`).

MCAP layout (one message per sample per channel, protobuf, see :mod:`fswlog.schema`):
``/weld`` (dense signals, ``fswlog.WeldSample``), ``/weld/<signal>`` (one channel per
multi-rate signal, same schema), ``/weld/extra`` and ``/weld/extra_text`` (unmapped
columns), ``/replay`` (``fswlog.ReplaySample``). Metadata records ``experiment``,
``tool``, ``material``, ``twin``, ``controller`` (and ``plant``) hold the parameters as
TOML literals; ``provenance`` the source file; ``replay`` the replay's settings.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any

import numpy as np
from mcap.records import Attachment

from . import mcap, schema
from . import params as params_mod
from .errors import InputError, McapError, warn
from .io import CsvPlan, Mapping, RawTable, load_mapping, read_table
from .io.checks import TC_GAP_MIN_S, TC_GAP_PERIODS
from .io.mapping import find_mapping
from .io.suffixes import is_mcap, is_raw_log, log_stem
from .outputs import check_not_input  # noqa: F401 - re-exported: its former home
from .signals import LOG_BY_NAME, LOG_SIGNALS, REPLAY_BY_NAME, REPLAY_SIGNALS, TWIN_REQUIRED
from .version import __version__

if TYPE_CHECKING:
    import pandas as pd

BASE_TOPIC = "/weld"
EXTRA_TOPIC = "/weld/extra"
EXTRA_TEXT_TOPIC = "/weld/extra_text"
REPLAY_TOPIC = "/replay"
#: Rows per block when a log is written: every channel's samples of one block are written
#: before the next block's (see write_mcap).
WRITE_BLOCK_ROWS = 16384
#: Metadata records that hold parameters: one per experiment-file section.
PARAM_RECORDS = (*params_mod.SECTIONS, "plant")


@dataclass
class WeldLog:
    """One weld log on its base clock. Arrays are float64 in canonical units."""

    time_s: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    sparse: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    extra_text: dict[str, list[str]] = field(default_factory=dict)
    replay: dict[str, np.ndarray] | None = None
    experiment: params_mod.Experiment | None = None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    path: str | None = None
    truncated_at: int | None = None

    @property
    def n_rows(self) -> int:
        return int(len(self.time_s))

    def has(self, name: str) -> bool:
        """True if the log holds canonical signal *name* (dense or multi-rate)."""
        return name == "time_s" or name in self.signals or name in self.sparse

    def signal(self, name: str) -> tuple[np.ndarray, int]:
        """Signal *name* on the base clock and the number of rows whose value is held
        from an earlier sample (zero-order hold). NaN before a signal's first sample."""
        if name == "time_s":
            return self.time_s, 0
        if name in self.signals:
            return self.signals[name], 0
        if name in self.sparse:
            t, v = self.sparse[name]
            return zero_order_hold(self.time_s, t, v, max_hold_s=max_hold_s(t))
        raise KeyError(name)

    def on_base_clock(self, *, include_replay: bool = True,
                      include_extra: bool = True) -> tuple[dict[str, np.ndarray], dict[str, int]]:
        """Every channel on the base clock: canonical log signals in data-model order,
        then extra columns, then replay outputs. Returns (columns, held counts)."""
        out: dict[str, np.ndarray] = {"time_s": self.time_s}
        held: dict[str, int] = {}
        for s in LOG_SIGNALS[1:]:
            if self.has(s.name):
                out[s.name], h = self.signal(s.name)
                if h:
                    held[s.name] = h
        if include_extra:
            for k, values in self.extra.items():
                out[k] = values
            for k, texts in self.extra_text.items():
                out[k] = np.asarray(texts, dtype=object)
        if include_replay and self.replay:
            for s in REPLAY_SIGNALS[1:]:
                if s.name in self.replay:
                    out[s.name] = self.replay[s.name]
        return out, held

    def sample_period_s(self) -> float:
        """Nominal sample period: ``[experiment] sample_period_s`` or the median step."""
        if self.experiment is not None and self.experiment.experiment.sample_period_s:
            return float(self.experiment.experiment.sample_period_s)
        if self.n_rows < 2:
            raise InputError("needs at least two samples to know its sample period",
                             path=self.path)
        return float(np.median(np.diff(self.time_s)))


def max_hold_s(t: np.ndarray) -> float:
    """How long a multi-rate signal's sample is held on the base clock [s]: up to what
    ingest calls a dropout (:data:`fswlog.io.checks.TC_GAP_MIN_S`, or
    :data:`~fswlog.io.checks.TC_GAP_PERIODS` native periods if longer), so a held value
    never bridges a dropout or the part of a salvaged file that was lost."""
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return max(TC_GAP_MIN_S, TC_GAP_PERIODS * period)


def zero_order_hold(base_t: np.ndarray, t: np.ndarray, v: np.ndarray, *,
                    max_hold_s: float | None = None) -> tuple[np.ndarray, int]:
    """Put native samples (t, v) on the clock *base_t* by zero-order hold; a value is held
    at most *max_hold_s* [s] after its sample (later rows NaN), if given.

    Returns the values (NaN before the first sample) and the number of base rows that
    carry a held value (no native sample at exactly that time).
    """
    if len(t) == 0:
        return np.full(len(base_t), np.nan), 0
    idx = np.searchsorted(t, base_t, side="right") - 1
    ok = idx >= 0
    if max_hold_s is not None:
        ok &= base_t - t[np.clip(idx, 0, None)] <= max_hold_s
    out = np.where(ok, v[np.clip(idx, 0, None)], np.nan)
    idx = np.where(ok, idx, -1)
    exact = (idx >= 0) & (t[np.clip(idx, 0, None)] == base_t)
    held = int(np.count_nonzero((idx >= 0) & ~exact))
    return out, held


# --- from a raw table ---------------------------------------------------------------


def file_digest(path: str) -> tuple[str, int]:
    """SHA-256 (hex) and size [bytes] of a file, read in 1 MiB blocks (hashlib releases
    the GIL, so this can run on a thread while the file is parsed)."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return h.hexdigest(), size


@dataclass(frozen=True, slots=True)
class Provenance:
    """Where a log came from; stored as the ``provenance`` metadata record.

    Attributes
    ----------
    source_file
        The source log's file name (no folder).
    source_size_bytes
        Its size [bytes].
    source_sha256
        Its SHA-256, hex.
    source_format
        ``"csv"``, ``"parquet"``, ``"mat"`` or ``"mf4"``.
    fswlog_version
        The fswlog that read it.
    notes
        The reader's notes (conversions, comments, dialect).
    source_units
        Canonical name -> the unit as found in the source.
    mapping_file, experiment_file
        File names of the MAP file and the experiment file used, if any.
    source_metadata
        Key/value provenance found in the source (a CSV's metadata block, TDMS
        properties).
    start_time
        The first sample's date-time (ISO 8601) when the source's clock is absolute.
    added_files
        One record per file merged onto this one (``--add``): name, size, SHA-256,
        format, offset [s].
    """

    source_file: str
    source_size_bytes: int
    source_sha256: str
    source_format: str
    fswlog_version: str = __version__
    notes: tuple[str, ...] = ()
    source_units: dict[str, str] = field(default_factory=dict)
    mapping_file: str | None = None
    experiment_file: str | None = None
    source_metadata: dict[str, str] = field(default_factory=dict)
    start_time: str | None = None
    added_files: tuple[dict[str, str], ...] = ()

    def to_metadata(self) -> dict[str, str]:
        """The metadata record (str -> str; empty fields left out)."""
        rec = {
            "source_file": self.source_file,
            "source_size_bytes": str(self.source_size_bytes),
            "source_sha256": self.source_sha256,
            "source_format": self.source_format,
            "fswlog_version": self.fswlog_version,
        }
        if self.notes:
            rec["notes"] = "\n".join(self.notes)
        if self.source_units:
            rec["source_units"] = json.dumps(self.source_units, ensure_ascii=False,
                                             sort_keys=True)
        if self.mapping_file:
            rec["mapping_file"] = self.mapping_file
        if self.experiment_file:
            rec["experiment_file"] = self.experiment_file
        if self.source_metadata:
            rec["source_metadata"] = json.dumps(self.source_metadata, ensure_ascii=False)
        if self.start_time:
            rec["start_time"] = self.start_time
        if self.added_files:
            rec["added_files"] = json.dumps(list(self.added_files), ensure_ascii=False)
        return rec


def file_provenance(path: str, *, fmt: str, notes: Sequence[str] = (),
                    units: dict[str, str] | None = None,
                    mapping_file: str | None = None, experiment_file: str | None = None,
                    digest: tuple[str, int] | None = None) -> Provenance:
    """The provenance of source file *path* (name, size, SHA-256, fswlog version, and the
    MAP and experiment files by name); *digest* is a :func:`file_digest` computed
    already."""
    sha, size = digest if digest is not None else file_digest(path)
    return Provenance(
        source_file=os.path.basename(path), source_size_bytes=size, source_sha256=sha,
        source_format=fmt, notes=tuple(notes), source_units=dict(units or {}),
        mapping_file=os.path.basename(mapping_file) if mapping_file else None,
        experiment_file=os.path.basename(experiment_file) if experiment_file else None)


@dataclass(frozen=True, slots=True)
class AddedFile:
    """A second file of one weld (``fswlog ingest MAIN --add TC.csv``), read.

    Attributes
    ----------
    table
        The file, read.
    offset_s
        Offset [s] added to its clock after alignment (``--offset``,
        ``[files."NAME"] offset_s``).
    """

    table: RawTable
    offset_s: float = 0.0


def read_raw(path: str | os.PathLike[str], *, mapping: Mapping | None = None,
             add: Sequence[str | os.PathLike[str]] = (),
             offsets_s: dict[str, float] | None = None, delimiter: str | None = None,
             decimal: str | None = None, encoding: str | None = None,
             required: tuple[str, ...] = TWIN_REQUIRED) -> tuple[RawTable, list[AddedFile]]:
    """Read a raw log and the other files of the same weld (*add*, one per sensor).

    One *mapping* serves every file: a mapped column missing from a file is simply not in
    it, and a *required* signal must be in at least one file. The offset of an added file
    is *offsets_s* [file name], else its ``[files."NAME"] offset_s``, else 0.

    Raises
    ------
    InputError
        If a file cannot be read, a required signal is in none of them, or *offsets_s*
        names a file that is not added.
    """
    p = os.fspath(path)
    if offsets_s and not add:
        raise InputError("an offset needs a file to shift: give it with --add", path=p)
    if not add:
        return read_table(p, mapping=mapping, delimiter=delimiter, decimal=decimal,
                          encoding=encoding, required=required), []
    main = read_table(p, mapping=mapping, delimiter=delimiter, decimal=decimal,
                      encoding=encoding, required=("time_s",))
    names = {os.path.basename(os.fspath(a)) for a in add}
    unknown = sorted(set(offsets_s or {}) - names)
    if unknown:
        raise InputError(f"offset given for {', '.join(unknown)}, which is not an added file "
                         f"({', '.join(sorted(names))})", path=p)
    offsets = dict(mapping.offsets_s) if mapping is not None else {}
    offsets.update(offsets_s or {})
    added = []
    for a in add:
        q = os.fspath(a)
        table = read_table(q, mapping=mapping, encoding=encoding, required=("time_s",))
        added.append(AddedFile(table, float(offsets.get(os.path.basename(q), 0.0))))
    have = set(main.columns).union(*(f.table.columns for f in added))
    missing = [r for r in required if r not in have]
    if missing:
        listed = ", ".join([p, *(os.fspath(a) for a in add)])
        raise InputError(f"missing required signal{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)} in every file ({listed}); map "
                         f"{'them' if len(missing) > 1 else 'it'} in [columns] of a MAP file",
                         path=p)
    return main, added


def _merge_added(log: WeldLog, main: RawTable, f: AddedFile) -> dict[str, str]:
    """Put the signals of added file *f* onto *log* as multi-rate signals at their native
    times (no resampling): aligned by absolute date-time when both files have one, else
    by seconds, then shifted by the file's offset. Returns its provenance record.

    Raises
    ------
    InputError
        If a signal is in both files.
    """
    t_add = f.table
    if main.clock is not None and t_add.clock is not None:
        t = t_add.clock.seconds_since(main.clock.start_ns)
        how = "absolute date-times"
    else:
        t = np.asarray(t_add.columns["time_s"], dtype=np.float64)
        how = "seconds"
    if f.offset_s:
        t = t + f.offset_s
    for s in LOG_SIGNALS[1:]:
        if s.name not in t_add.columns:
            continue
        if log.has(s.name):
            raise InputError(f"{s.name} is in both {main.path} and {t_add.path}; map it in "
                             f"one of them only", path=t_add.path)
        present = np.asarray(t_add.present[s.name], dtype=bool)
        v = np.asarray(t_add.columns[s.name], dtype=np.float64)
        log.sparse[s.name] = (t[present], v[present])
    sha, size = file_digest(t_add.path)
    rec = {"source_file": os.path.basename(t_add.path), "source_size_bytes": str(size),
           "source_sha256": sha, "source_format": t_add.source_format,
           "aligned_by": how, "offset_s": repr(f.offset_s),
           "signals": ", ".join(n for n in t_add.columns if n != "time_s")}
    if t_add.extra:
        rec["not_kept"] = ", ".join(t_add.extra)
    if t_add.start_time:
        rec["start_time"] = t_add.start_time
    return rec


def from_raw(raw: RawTable, experiment: params_mod.Experiment | None = None, *,
             digest: tuple[str, int] | None = None, mapping_file: str | None = None,
             experiment_file: str | None = None,
             added: Sequence[AddedFile] = ()) -> WeldLog:
    """Build a :class:`WeldLog` from a :class:`fswlog.io.RawTable` (and the other files
    of the weld, *added*, from :func:`read_raw`).

    A canonical signal with a value on every row is dense; one with empty cells, or from
    an added file, is multi-rate and keeps only its native samples. The ``provenance``
    record names the source (hashed unless *digest* is given), the added files, and the
    MAP and experiment files.
    """
    t = np.asarray(raw.columns["time_s"], dtype=np.float64)
    log = WeldLog(time_s=t, experiment=experiment, path=raw.path)
    for s in LOG_SIGNALS[1:]:
        if s.name not in raw.columns:
            continue
        v = np.asarray(raw.columns[s.name], dtype=np.float64)
        present = np.asarray(raw.present[s.name], dtype=bool)
        if present.all():
            log.signals[s.name] = v
        else:
            log.sparse[s.name] = (t[present], v[present])
    for name, col in raw.extra.items():
        if col.dtype == object:
            log.extra_text[name] = [str(x) for x in col]
        else:
            log.extra[name] = np.asarray(col, dtype=np.float64)
    records = tuple(_merge_added(log, raw, f) for f in added)
    notes = list(raw.notes)
    for f in added:
        notes += [f"{os.path.basename(f.table.path)}: {n}" for n in f.table.notes]
    prov = file_provenance(
        raw.path, fmt=raw.source_format, notes=notes, units=raw.units,
        mapping_file=mapping_file, experiment_file=experiment_file, digest=digest)
    prov = dataclasses.replace(prov, source_metadata=dict(raw.metadata),
                               start_time=raw.start_time, added_files=records)
    log.metadata["provenance"] = prov.to_metadata()
    return log


def plan_layout(plan: CsvPlan, experiment: params_mod.Experiment | None = None, *,
                digest: tuple[str, int] | None = None, mapping_file: str | None = None,
                experiment_file: str | None = None) -> McapLayout:
    """The MCAP layout of a log planned for streaming (:func:`fswlog.io.plan_table`):
    the channels and the records :func:`from_raw` and :func:`write_mcap` would make of the
    same log read whole, so its blocks (:meth:`~fswlog.io.streaming.CsvPlan.blocks`)
    written through :class:`LogWriter` give the same bytes."""
    prov = file_provenance(
        plan.path, fmt=plan.source_format, notes=plan.notes, units=plan.units,
        mapping_file=mapping_file, experiment_file=experiment_file, digest=digest)
    prov = dataclasses.replace(prov, source_metadata=dict(plan.metadata))
    records = {"provenance": prov.to_metadata()}
    if experiment is not None:
        records.update(params_mod.to_metadata(experiment))
    return McapLayout(
        origin_s=time_origin(plan.t_first_s, plan.t_last_s, path=plan.path),
        dense=tuple(s.name for s in LOG_SIGNALS[1:] if s.name in plan.dense),
        sparse=tuple(s.name for s in LOG_SIGNALS[1:] if s.name in plan.sparse),
        extra=tuple(plan.extra), extra_text=tuple(plan.extra_text), records=records)


# --- MCAP ----------------------------------------------------------------------------


#: Largest MCAP log time fswlog writes [ns]: the field is uint64, and many tools read it
#: as int64 (about 292 years).
MAX_LOG_TIME_NS = 2.0 ** 63


def _log_times(t: np.ndarray, origin: float) -> np.ndarray:
    return np.round((t - origin) * 1e9).astype(np.uint64)


def log_time_origin(log: WeldLog) -> float:
    """Time [s] that MCAP log time 0 stands for: 0, so that log time = time_s, unless a
    time is negative (then the earliest time) or too late for nanoseconds since 0 (then
    the first time: a clock in Unix milliseconds labelled s, say).

    Raises
    ------
    InputError
        When the log spans more than :data:`MAX_LOG_TIME_NS` nanoseconds.
    """
    times = [log.time_s] + [ts for ts, _ in log.sparse.values()]
    times = [t for t in times if len(t)]
    if not times:
        return 0.0
    return time_origin(min(float(t[0]) for t in times), max(float(t[-1]) for t in times),
                       path=log.path)


def time_origin(lo: float, hi: float, *, path: str | None = None) -> float:
    """:func:`log_time_origin` of a log whose earliest time is *lo* and latest *hi* [s].

    Raises
    ------
    InputError
        When the log spans more than :data:`MAX_LOG_TIME_NS` nanoseconds.
    """
    origin = min(0.0, lo)
    if (hi - origin) * 1e9 >= MAX_LOG_TIME_NS:
        origin = lo
        if (hi - lo) * 1e9 >= MAX_LOG_TIME_NS:
            raise InputError(f"time_s spans {hi - lo:.6g} s (t = {lo!r} s to {hi!r} s): more "
                             "than MCAP's nanosecond log times hold (about 292 years); is "
                             "the time column in seconds?", path=path,
                             where="column 'time_s'")
    return origin


@dataclass(frozen=True, slots=True)
class McapLayout:
    """What an fswlog MCAP file holds, known before its first row is written: the channels
    and the metadata records (:class:`LogWriter`).

    Attributes
    ----------
    origin_s
        Time that MCAP log time 0 stands for [s] (:func:`log_time_origin`).
    dense
        The ``/weld`` signals after ``time_s``, in data-model order.
    sparse
        The multi-rate signals, one ``/weld/<signal>`` channel each, in this order.
    extra, extra_text
        The unmapped numeric and text columns (``/weld/extra``, ``/weld/extra_text``).
    replay
        The ``/replay`` fields after ``time_s``, or None for no ``/replay``.
    records
        The metadata records (parameters, provenance), written sorted by name; a
        ``replay`` record is written after the data.
    replay_channel_metadata
        More metadata of the ``/replay`` channel.
    """

    origin_s: float
    dense: tuple[str, ...]
    sparse: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()
    extra_text: tuple[str, ...] = ()
    replay: tuple[str, ...] | None = None
    records: dict[str, dict[str, str]] = field(default_factory=dict)
    replay_channel_metadata: dict[str, str] = field(default_factory=dict)


class LogWriter:
    """An fswlog MCAP file written block by block: :meth:`write_block` per block of rows
    (:data:`WRITE_BLOCK_ROWS`, every channel's samples of a block before the next
    block's), then :meth:`finish`. :func:`write_mcap` (a whole :class:`WeldLog`) and the
    streaming ingest (:func:`fswlog.ingest.ingest`) both write through it, so the same rows
    give the same bytes.

    Record order: schemas and channels, then the metadata (parameters, provenance), then
    the data, then the ``replay`` record — so a reader meets everything it needs to
    interpret the data before the data (the streaming replay relies on it).
    """

    def __init__(self, stream: IO[bytes], layout: McapLayout, *,
                 message_indexes: bool = True, level: int = 1) -> None:
        self.layout = layout
        w = self._w = mcap.Writer(stream, library=f"fswlog {__version__}",
                                  message_indexes=message_indexes, level=level)
        fds = schema.file_descriptor_set()
        sid = w.add_schema(schema.WELD, fds)
        self._base_names = ["time_s", *layout.dense]
        units = {n: LOG_BY_NAME[n].unit for n in self._base_names}
        meta = {"fswlog.role": "base", "fields": ",".join(self._base_names),
                "units": json.dumps(units, ensure_ascii=False)}
        if layout.origin_s:
            meta["log_time_origin_s"] = repr(layout.origin_s)
        # Channels first; the data are then written in blocks of rows, every channel's
        # samples of a block before the next block, so a file cut short by a crash loses
        # only its tail (for every channel), and a streaming reader meets the channels
        # together.
        self._cid = w.add_channel(BASE_TOPIC, sid, metadata=meta)
        self._sparse_ids: dict[str, int] = {}
        for name in layout.sparse:
            self._sparse_ids[name] = w.add_channel(f"{BASE_TOPIC}/{name}", sid, metadata={
                "fswlog.role": "multi_rate", "fields": f"time_s,{name}",
                "units": json.dumps({name: LOG_BY_NAME[name].unit}, ensure_ascii=False)})
        self._ec = self._tc = self._rc = -1
        if layout.extra:
            esid = w.add_schema(schema.EXTRA, fds)
            self._ec = w.add_channel(EXTRA_TOPIC, esid, metadata={
                "fswlog.role": "extra",
                "columns": json.dumps(list(layout.extra), ensure_ascii=False)})
        if layout.extra_text:
            tsid = w.add_schema(schema.EXTRA_TEXT, fds)
            self._tc = w.add_channel(EXTRA_TEXT_TOPIC, tsid, metadata={
                "fswlog.role": "extra_text",
                "columns": json.dumps(list(layout.extra_text), ensure_ascii=False)})
            self._text_cls = schema.message_class(schema.EXTRA_TEXT)
        if layout.replay is not None:
            # the replay's schema and channel take the id after every other one, as in the
            # streaming replay (fswlog.replay), so both write the same ids
            rid = max(w.schema_ids() + w.channel_ids()) + 1
            rsid = w.add_schema(schema.REPLAY, fds, id=rid)
            rnames = ["time_s", *layout.replay]
            rmeta = {"fswlog.role": "replay", "fields": ",".join(rnames),
                     "units": json.dumps({n: REPLAY_BY_NAME[n].unit for n in rnames},
                                         ensure_ascii=False)}
            rmeta.update(layout.replay_channel_metadata)
            self._rc = w.add_channel(REPLAY_TOPIC, rsid, metadata=rmeta, id=rid)
        records = dict(layout.records)
        self._trailing = records.pop("replay", None)
        for name in sorted(records):
            w.add_metadata(name, records[name])

    def write_block(self, time_s: np.ndarray, signals: dict[str, np.ndarray], *,
                    sparse: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
                    extra: np.ndarray | None = None,
                    extra_text: MappingABC[str, Sequence[str]] | None = None,
                    replay: dict[str, np.ndarray] | None = None) -> None:
        """Write one block of rows: *time_s* [s] and the dense *signals* of each row, the
        multi-rate samples (times [s], values) of the block per signal in *sparse*, the
        unmapped numeric columns as one (rows, columns) array *extra*, the text columns
        *extra_text* and the *replay* fields, as the layout names them."""
        w, layout = self._w, self._layout_check(extra, extra_text, replay)
        lt = _log_times(time_s, layout.origin_s)
        w.write_columns(self._cid, lt, [("time_s", 1, time_s)] + [
            (n, LOG_BY_NAME[n].field_number, signals[n]) for n in self._base_names[1:]])
        for name, sc in self._sparse_ids.items():
            ts, vs = (sparse or {})[name]
            if len(ts):
                w.write_columns(sc, _log_times(ts, layout.origin_s),
                                [("time_s", 1, ts),
                                 (name, LOG_BY_NAME[name].field_number, vs)])
        if extra is not None:
            w.write_columns(self._ec, lt, [("time_s", 1, time_s), ("values", 2, extra)])
        if extra_text is not None:
            cols = [extra_text[n] for n in layout.extra_text]
            payloads = [self._text_cls(time_s=float(time_s[i]),
                                       values=[c[i] for c in cols]).SerializeToString(
                                           deterministic=True) for i in range(len(time_s))]
            w.write_messages(self._tc, [int(x) for x in lt], payloads)
        if replay is not None:
            w.write_columns(self._rc, lt, [("time_s", 1, time_s)] + [
                (n, REPLAY_BY_NAME[n].field_number, replay[n]) for n in layout.replay or ()])

    def _layout_check(self, extra: np.ndarray | None, extra_text: object,
                      replay: object) -> McapLayout:
        layout = self.layout
        if ((extra is None) != (not layout.extra)
                or (extra_text is None) != (not layout.extra_text)
                or (replay is None) != (layout.replay is None)):
            raise ValueError("the block does not hold the channels of the layout")
        return layout

    def finish(self, attachments: Sequence[tuple[str, bytes, str] | Attachment] = ()) -> None:
        """Write the ``replay`` record, the *attachments* and the summary."""
        w = self._w
        if self._trailing is not None:
            w.add_metadata("replay", self._trailing)
        for att in attachments:
            if isinstance(att, Attachment):
                w.add_attachment(att.name, att.data, media_type=att.media_type,
                                 log_time=att.log_time, create_time=att.create_time)
            else:
                w.add_attachment(att[0], att[1], media_type=att[2])
        w.finish()


def write_mcap(log: WeldLog, stream: IO[bytes], *,
               attachments: Sequence[tuple[str, bytes, str] | Attachment] = (),
               extra_metadata: dict[str, dict[str, str]] | None = None,
               replay_channel_metadata: dict[str, str] | None = None,
               message_indexes: bool = True, level: int = 1) -> None:
    """Write *log* to an open binary stream as MCAP (deterministic bytes), in blocks of
    :data:`WRITE_BLOCK_ROWS` rows through :class:`LogWriter`, its chunks compressed at
    zstd *level*; without *message_indexes* the per-chunk message indexes are left out
    (the replay output's layout, :data:`fswlog.replay.REPLAY_LAYOUT`)."""
    records = dict(log.metadata)
    if log.experiment is not None:
        records.update(params_mod.to_metadata(log.experiment))
    records.update(extra_metadata or {})
    replay = log.replay
    layout = McapLayout(
        origin_s=log_time_origin(log),
        dense=tuple(s.name for s in LOG_SIGNALS[1:] if s.name in log.signals),
        sparse=tuple(log.sparse), extra=tuple(log.extra), extra_text=tuple(log.extra_text),
        replay=(tuple(s.name for s in REPLAY_SIGNALS[1:] if s.name in replay)
                if replay else None),
        records=records, replay_channel_metadata=dict(replay_channel_metadata or {}))
    lw = LogWriter(stream, layout, message_indexes=message_indexes, level=level)
    table = (np.column_stack([log.extra[n] for n in layout.extra]) if layout.extra
             else None)
    n = log.n_rows
    for a in range(0, max(n, 1), WRITE_BLOCK_ROWS):
        b = min(n, a + WRITE_BLOCK_ROWS)
        ta = float(log.time_s[a]) if n else 0.0
        tb = float(log.time_s[b]) if b < n else np.inf
        sparse = {}
        for name, (ts, vs) in log.sparse.items():
            i0 = 0 if a == 0 else int(np.searchsorted(ts, ta, side="left"))
            i1 = len(ts) if b >= n else int(np.searchsorted(ts, tb, side="left"))
            i1 = max(i0, i1)
            sparse[name] = (ts[i0:i1], vs[i0:i1])
        lw.write_block(
            log.time_s[a:b], {k: log.signals[k][a:b] for k in layout.dense}, sparse=sparse,
            extra=None if table is None else table[a:b],
            extra_text=({k: log.extra_text[k][a:b] for k in layout.extra_text}
                        if layout.extra_text else None),
            replay=({k: replay[k][a:b] for k in layout.replay}
                    if replay and layout.replay is not None else None))
    lw.finish(attachments)


def read_mcap(path: str | os.PathLike[str], *,
              drop: dict[str, set[str]] | None = None) -> WeldLog:
    """Read an MCAP file fswlog wrote (or any file with its schemas) into a WeldLog.

    *drop* names fields per topic not to decode (``{"/replay": {"l1_sigma_hat_rpm"}}``),
    to keep memory small when only some signals are needed.

    A file from another tool keeps what is usable: channels fswlog does not read (other
    schemas or encodings, other topics, a channel whose schema does not fit its topic,
    unmapped columns whose names are missing) are reported in one
    :class:`~fswlog.errors.FswlogWarning` and left out.

    Raises
    ------
    McapError
        Corrupt, or not an fswlog weld log: no ``/weld`` channel of schema
        ``fswlog.WeldSample`` (protobuf) with a ``time_s`` field, a ``/weld`` payload that
        does not match its schema, or a ``time_s`` that is not finite and strictly
        increasing.
    """
    p = os.fspath(path)
    c = mcap.read(p, drop=drop)
    by_topic: dict[str, mcap.ChannelInfo] = {}
    for ch in sorted(c.channels.values(), key=lambda ch: ch.id):
        by_topic.setdefault(ch.topic, ch)
    base_info = by_topic.get(BASE_TOPIC)
    if base_info is None or base_info.schema_name != _WELD_SCHEMA or BASE_TOPIC not in c.columns:
        raise McapError(_no_base_channel(base_info, c), path=p)
    base = c.columns[BASE_TOPIC]
    if "time_s" not in base:
        raise McapError(f"channel {BASE_TOPIC} has no time_s field", path=p)
    _check_fields(p, BASE_TOPIC, base)
    _check_base_time(p, base["time_s"])
    skipped: list[str] = []  # one text per channel that is left out
    log = WeldLog(time_s=base["time_s"], path=p, truncated_at=c.truncated_at)
    for s in LOG_SIGNALS[1:]:
        if s.name in base:
            log.signals[s.name] = base[s.name]
    for topic, cols in c.columns.items():
        info = by_topic.get(topic)
        expected = expected_schema(topic)
        if topic == BASE_TOPIC or expected is None or info is None:
            continue
        if info.schema_name != expected:
            skipped.append(f"{topic} (schema {info.schema_name}, expected {expected})")
            continue
        if not topic.startswith(BASE_TOPIC + "/") or topic in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC):
            continue
        name = topic[len(BASE_TOPIC) + 1:]
        bad = bad_fields(cols)
        if "time_s" not in cols or name not in cols or bad:
            why = (f"field {bad[0]} does not match the schema" if bad else
                   f"no {'time_s' if 'time_s' not in cols else name} field")
            skipped.append(f"{topic} ({why})")
            continue
        ts = cols["time_s"]
        if not (np.all(np.isfinite(ts)) and np.all(ts[1:] > ts[:-1])):
            skipped.append(f"{topic} (time_s is not finite and strictly increasing)")
            continue
        log.sparse[name] = (ts, cols[name])
    for topic, info in by_topic.items():
        # a multi-rate signal without a single sample (a column of empty cells) is kept
        name = topic[len(BASE_TOPIC) + 1:]
        if (info.metadata.get("fswlog.role") == "multi_rate" and topic not in c.columns
                and name in LOG_BY_NAME and name not in log.sparse and c.truncated_at is None):
            log.sparse[name] = (np.empty(0), np.empty(0))
    chan_meta = {ch.topic: ch.metadata for ch in by_topic.values()}
    if EXTRA_TOPIC in c.columns and EXTRA_TOPIC not in _skipped_topics(skipped):
        names = _column_names(chan_meta[EXTRA_TOPIC])
        vals = c.columns[EXTRA_TOPIC].get("values")
        if names is None or vals is None or vals.ndim != 2 or vals.shape[1] != len(names):
            width = "none" if vals is None else (vals.shape[1] if vals.ndim == 2 else 1)
            skipped.append(f"{EXTRA_TOPIC} ({'no' if names is None else len(names)} column "
                           f"names in its metadata for {width} values per message)")
        else:
            for i, name in enumerate(names):
                log.extra[name] = vals[:, i]
    if EXTRA_TEXT_TOPIC in c.text_columns and EXTRA_TEXT_TOPIC not in _skipped_topics(skipped):
        names = _column_names(chan_meta[EXTRA_TEXT_TOPIC])
        rows = c.text_columns[EXTRA_TEXT_TOPIC]
        if names is None:
            skipped.append(f"{EXTRA_TEXT_TOPIC} (no column names in its metadata)")
        else:
            for i, name in enumerate(names):
                log.extra_text[name] = [r[i] if i < len(r) else "" for r in rows]
    if REPLAY_TOPIC in c.columns and REPLAY_TOPIC not in _skipped_topics(skipped):
        rep = c.columns[REPLAY_TOPIC]
        bad = bad_fields(rep)
        if bad:
            skipped.append(f"{REPLAY_TOPIC} (field {bad[0]} does not match the schema)")
        else:
            log.replay = {k: v for k, v in rep.items() if k not in ("log_time_ns", "time_s")}
    _align_rows(log, skipped)
    log.metadata = {k: v for k, v in c.metadata.items() if k not in PARAM_RECORDS}
    param_records = {k: v for k, v in c.metadata.items() if k in PARAM_RECORDS}
    if param_records:
        log.experiment = params_mod.from_metadata(param_records, path=p)
    log.metadata["_unknown_channels"] = {k: str(v) for k, v in c.unknown.items()}
    for topic, count in c.unknown.items():
        info = by_topic.get(topic)
        kind = (f"schema {info.schema_name or '(none)'}, {info.message_encoding or 'no'} "
                f"encoding" if info is not None else "no channel record")
        skipped.append(f"{topic} ({kind}, {count} message{'s' if count != 1 else ''})")
    for topic in c.columns:
        if topic not in by_topic or expected_schema(topic) is not None:
            continue
        skipped.append(f"{topic} (schema {by_topic[topic].schema_name}: not a topic fswlog "
                       "reads)")
    if skipped:
        warn(f"kept {', '.join(_kept_topics(log))}; left out {len(skipped)} channel"
             f"{'s' if len(skipped) != 1 else ''} fswlog does not read: "
             f"{'; '.join(skipped)}", path=p)
    return log


_WELD_SCHEMA = "fswlog.WeldSample"


def expected_schema(topic: str) -> str | None:
    """The schema a topic fswlog reads must have, or None for a topic it does not read."""
    if topic == EXTRA_TOPIC:
        return "fswlog.ExtraSample"
    if topic == EXTRA_TEXT_TOPIC:
        return "fswlog.ExtraTextSample"
    if topic == REPLAY_TOPIC:
        return "fswlog.ReplaySample"
    if topic == BASE_TOPIC or (topic.startswith(BASE_TOPIC + "/")
                               and topic[len(BASE_TOPIC) + 1:] in LOG_BY_NAME):
        return _WELD_SCHEMA
    return None


class StrictScan(mcap.ScanHooks):
    """The common part of fswlog's streaming readers (a streamed export, a streamed
    ``report rmspe``): channels, log-time order and ``time_s`` checked as
    :func:`read_mcap` checks them, and the first reason the file is not a plain fswlog
    file kept in :attr:`odd`, which also stops the scan (the caller then reads the file
    whole, and that read reports the problem).

    Attributes
    ----------
    odd
        Why the file cannot be streamed, or None.
    topics
        The channels met, by topic.
    """

    def __init__(self) -> None:
        self.odd: str | None = None
        self.topics: dict[str, mcap.ChannelInfo] = {}
        self.last_lt: dict[str, int] = {}
        self.last_t: dict[str, float] = {}

    def fail(self, why: str) -> None:
        """Keep *why* (if it is the first reason) and stop the scan."""
        if self.odd is None:
            self.odd = why
        self.stop()

    def check_channel(self, info: mcap.ChannelInfo) -> bool:
        """Register *info*; False (and :meth:`fail`) for a second channel on its topic, a
        topic fswlog does not read, another schema or a non-protobuf encoding."""
        topic = info.topic
        if topic in self.topics:
            self.fail(f"two channels on {topic}")
            return False
        self.topics[topic] = info
        expected = expected_schema(topic)
        if expected is None or info.schema_name != expected:
            self.fail(f"channel {topic} is not one fswlog reads")
            return False
        if info.message_encoding != "protobuf" or info.schema_encoding != "protobuf":
            self.fail(f"channel {topic} is not protobuf")
            return False
        return True

    def in_order(self, topic: str, lt: np.ndarray) -> bool:
        """Log times *lt* [ns] of *topic* continue in order (:func:`read_mcap` sorts them;
        a streamed reader needs them sorted)."""
        if not lt.size:
            return True
        prev = self.last_lt.get(topic)
        if (prev is not None and int(lt[0]) < prev) or np.any(lt[1:] < lt[:-1]):
            self.fail(f"{topic} is not in log-time order")
            return False
        self.last_lt[topic] = int(lt[-1])
        return True

    def increasing(self, topic: str, t: np.ndarray) -> bool:
        """``time_s`` *t* [s] of *topic* is finite and strictly increasing, also across
        blocks."""
        prev = self.last_t.get(topic)
        ok = bool(np.all(np.isfinite(t)) and np.all(t[1:] > t[:-1])
                  and (prev is None or not t.size or t[0] > prev))
        if not ok:
            self.fail(f"time_s of {topic} is not finite and strictly increasing")
            return False
        if t.size:
            self.last_t[topic] = float(t[-1])
        return True


def _skipped_topics(skipped: list[str]) -> set[str]:
    return {s.split(" ", 1)[0] for s in skipped}


def _no_base_channel(info: mcap.ChannelInfo | None, c: mcap.McapContents) -> str:
    found = ", ".join(sorted({ch.topic for ch in c.channels.values()})) or "none"
    if info is None:
        return (f"has no {BASE_TOPIC} channel: not an fswlog weld log (channels found: "
                f"{found})")
    if info.schema_name != _WELD_SCHEMA:
        return (f"channel {BASE_TOPIC} has schema {info.schema_name or '(none)'!r}, not "
                f"{_WELD_SCHEMA}: not an fswlog weld log (channels found: {found})")
    if info.message_encoding != "protobuf" or info.schema_encoding != "protobuf":
        return (f"channel {BASE_TOPIC} has message encoding {info.message_encoding!r} and "
                f"schema encoding {info.schema_encoding!r}; {_WELD_SCHEMA} is protobuf")
    return f"channel {BASE_TOPIC} holds no message"


def bad_fields(cols: dict[str, np.ndarray]) -> list[str]:
    """Fields of one decoded channel that are not one double per message (a payload that
    does not match its schema, e.g. a packed field where a double belongs)."""
    return [k for k, v in cols.items()
            if k not in ("log_time_ns", "values") and (v.ndim != 1 or v.dtype != np.float64)]


def _check_fields(path: str, topic: str, cols: dict[str, np.ndarray]) -> None:
    bad = bad_fields(cols)
    if bad:
        v = cols[bad[0]]
        per = v.shape[1] if v.ndim == 2 else "not 1"
        raise McapError(f"channel {topic}: field {bad[0]} holds {per} values per message "
                        "instead of one double: the payload does not match its schema",
                        path=path)


def _check_base_time(path: str, t: np.ndarray) -> None:
    if len(t) == 0:
        raise McapError(f"channel {BASE_TOPIC} holds no message", path=path)
    finite = np.isfinite(t)
    if not finite.all():
        i = int(np.argmin(finite))
        raise McapError(f"time_s is not a finite number ({float(t[i])!r})", path=path,
                        where=f"channel {BASE_TOPIC}, message {i + 1}")
    ok = t[1:] > t[:-1]
    if not ok.all():
        j = int(np.argmin(ok)) + 1
        raise McapError(f"time_s is not strictly increasing: t = {float(t[j])!r} s after "
                        f"t = {float(t[j - 1])!r} s", path=path,
                        where=f"channel {BASE_TOPIC}, message {j + 1}")


def _column_names(meta: dict[str, str]) -> list[str] | None:
    """The ``columns`` list of an extra channel's metadata (None if missing or bad)."""
    try:
        names = json.loads(meta.get("columns", ""))
    except (ValueError, RecursionError):
        return None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        return None
    return names


def _align_rows(log: WeldLog, skipped: list[str]) -> None:
    """Give every per-row channel the rows of /weld. A channel with fewer messages (a
    salvaged file: its chunks end at other rows than /weld's) keeps them, its later rows
    empty (NaN or ""), never held, with a warning naming what is lost; one with more is
    cut to /weld's rows in a truncated file, else left out."""
    n = log.n_rows
    replay = log.replay or {}
    for topic, rows in ((EXTRA_TOPIC, {len(v) for v in log.extra.values()}),
                        (EXTRA_TEXT_TOPIC, {len(v) for v in log.extra_text.values()}),
                        (REPLAY_TOPIC, {len(v) for v in replay.values()})):
        if not rows or rows == {n}:
            continue
        if max(rows) > n and log.truncated_at is None:
            skipped.append(f"{topic} ({max(rows)} messages for {n} rows of {BASE_TOPIC})")
            keep = False
        else:
            keep = True
            short = min(rows)
            if short < n:
                end = f" (to t = {float(log.time_s[short - 1]):.9g} s)" if short else ""
                warn(f"{topic} holds {short} of the {n} rows of {BASE_TOPIC}{end}: its later "
                     "rows are empty (lost, not held)", path=log.path)
        if topic == EXTRA_TEXT_TOPIC:
            log.extra_text = {k: v[:n] + [""] * (n - min(n, len(v)))
                              for k, v in log.extra_text.items()} if keep else {}
        elif topic == EXTRA_TOPIC:
            log.extra = {k: _pad_rows(v, n) for k, v in log.extra.items()} if keep else {}
        else:
            log.replay = {k: _pad_rows(v, n) for k, v in replay.items()} if keep else {}
    if log.replay is not None and not log.replay:
        log.replay = None


def _pad_rows(v: np.ndarray, n: int) -> np.ndarray:
    """*v* cut or padded with NaN to *n* rows."""
    return np.concatenate([v, np.full(n - len(v), np.nan)]) if len(v) < n else v[:n]


def _kept_topics(log: WeldLog) -> list[str]:
    kept = [BASE_TOPIC] + [f"{BASE_TOPIC}/{k}" for k in log.sparse]
    if log.extra:
        kept.append(EXTRA_TOPIC)
    if log.extra_text:
        kept.append(EXTRA_TEXT_TOPIC)
    if log.replay:
        kept.append(REPLAY_TOPIC)
    return kept


def load(path: str | os.PathLike[str], *, meta: str | None = None,
         mapping: str | os.PathLike[str] | None = None,
         overrides: list[str] | tuple[str, ...] = (),
         drop: dict[str, set[str]] | None = None,
         add: Sequence[str | os.PathLike[str]] = (),
         offsets_s: dict[str, float] | None = None) -> WeldLog:
    """Load a weld log from MCAP or a raw file (CSV, Parquet, MAT, MF4, TDMS).

    For a raw file, the experiment file is *meta*, else a ``.toml`` next to it with the
    same stem (``exp01.csv.gz`` → ``exp01.toml``), else the defaults; the MAP file is
    *mapping*, else :func:`~fswlog.io.mapping.find_mapping` (``exp01.map.toml``, else
    ``fswlog.map.toml`` in the folder), else none; *add* are other files of the same weld
    (:func:`read_raw`).
    For MCAP, *meta* replaces the stored parameters. *overrides* (``section.key=value``)
    apply last.
    """
    p = os.fspath(path)
    exp = params_mod.load(meta) if meta else None
    if is_mcap(p):
        log = read_mcap(p, drop=drop)
        if exp is not None:
            log.experiment = exp
    else:
        if exp is None:
            side = sidecar_toml(p)
            if side:
                exp = params_mod.load(side)
        map_file = os.fspath(mapping) if mapping else find_mapping(p)
        mp = load_mapping(map_file) if map_file else None
        raw, added = read_raw(p, mapping=mp, add=add, offsets_s=offsets_s)
        log = from_raw(raw, exp, mapping_file=map_file, added=added)
    if log.experiment is None:
        log.experiment = params_mod.Experiment()
    if overrides:
        log.experiment = params_mod.with_overrides(log.experiment, list(overrides))
    return log


def sidecar_toml(path: str) -> str | None:
    """The experiment file next to a raw log: same stem, ``.toml``
    (``exp01.csv.gz`` → ``exp01.toml``; endings from :mod:`fswlog.io.suffixes`), or
    None when there is none."""
    d, name = os.path.split(path)
    stem = log_stem(name) if is_raw_log(name) else name
    cand = os.path.join(d, stem + ".toml")
    return cand if os.path.isfile(cand) else None


#: Signals that are 0/1 flags: exported and read as 8-bit integer columns.
FLAG_SIGNALS: frozenset[str] = frozenset(
    s.name for s in (*LOG_SIGNALS, *REPLAY_SIGNALS) if s.quantity == "flag")


def flag_column(values: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A flag's values as int8 and the mask of its missing (non-finite) rows; None if a
    finite value is not 0 or 1 (the column then stays float64, nothing is lost)."""
    v = np.asarray(values, dtype=float)
    missing = ~np.isfinite(v)
    ok = v[~missing]
    if not np.all((ok == 0.0) | (ok == 1.0)):
        return None
    return np.where(missing, 0, v).astype(np.int8), missing


def to_dataframe(log: WeldLog) -> pd.DataFrame:
    """The log on its base clock as a pandas DataFrame (canonical column names).

    Column dtypes are those of ``fswlog export``'s Parquet: float64 for signals, the
    flags of :data:`FLAG_SIGNALS` as nullable ``Int8`` (0/1, missing rows NA), text
    columns as object."""
    import pandas as pd  # heavy, and only for this

    cols, _held = log.on_base_clock()
    data: dict[str, Any] = {}
    for name, v in cols.items():
        flag = flag_column(v) if name in FLAG_SIGNALS else None
        data[name] = v if flag is None else pd.arrays.IntegerArray(*flag)
    return pd.DataFrame(data)


def read(path: str | os.PathLike[str], **kwargs: Any) -> tuple[pd.DataFrame, dict[str, Any]]:
    """``fswlog.read``: (DataFrame on the base clock, metadata dict)."""
    log = load(path, **kwargs)
    meta: dict[str, Any] = {k: v for k, v in log.metadata.items() if not k.startswith("_")}
    if log.experiment is not None:
        meta["parameters"] = params_mod.to_dict(log.experiment)
    return to_dataframe(log), meta
