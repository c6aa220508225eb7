"""The streaming CSV reader: a large CSV log in bounded memory, in two passes over the
file, for ``fswlog ingest``.

1. **plan** (:func:`plan_csv`): the head of the file gives the header, the dialect and
   the columns (the stages of :mod:`~fswlog.io.delimited`); then pyarrow's streaming CSV
   reader (``pyarrow.csv.open_csv``) parses the file itself batch by batch, and every check
   of the whole-file reader runs on each batch with its state carried across batches: the
   byte checks (NUL, quotes, UTF-8), the clock (strictly increasing across batch
   boundaries), the flags, the columns without a header, which signals have a value on
   every row (dense) and which are multi-rate, which unmapped columns are numbers, the
   magnitude folding with its counts, and the plausibility warnings
   (:class:`~fswlog.io.checks.StreamChecks`). What it finds is a :class:`CsvPlan`: all that
   precedes the data in an MCAP file (channels, provenance notes) is known before a row is
   written.
2. **rows** (:meth:`CsvPlan.blocks`): the batches again, as blocks of canonical rows (units
   converted, magnitudes folded) to write: read back from the anonymous temporary file
   pass 1 wrote them to (Arrow IPC; about 1.5 times the CSV on disk, page cache rather
   than memory), or, if that could not be written, parsed again from the file.

Memory is bounded by pyarrow's block (:data:`STREAM_BLOCK_BYTES`, with its read-ahead)
and one block of rows, not by the file. A file the plan does not take (:func:`plan_csv` returns
None) is read whole by :func:`~fswlog.io.delimited.read_csv`, which gives the same result
or names the place of an error: a small file (:data:`STREAM_MIN_BYTES`), a file with an
error (the whole-file reader names its line), quotes, blank lines, a text that is not
UTF-8 (or a forced encoding), classic Mac line ends, date-time clocks, a header not in
the first :data:`HEAD_BYTES`, a force that may be in kN (its median decides), or a
thermocouple with more than :data:`~fswlog.io.checks.MAX_DISTINCT_PERIODS` distinct
sample periods.
"""

from __future__ import annotations

import codecs
import gzip
import os
import tempfile
import warnings
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError, warn
from ..lazy import deferred
from ..limits import decompression_limit
from ..progress import task as progress_task
from ..signals import MAGNITUDE_SIGNALS, TWIN_REQUIRED
from .cells import BadCell, extra_column, strings_to_float, to_numpy, valid_mask
from .checks import StreamChecks
from .delimited import (
    SNIFF_BYTES,
    Dialect,
    Preamble,
    _sample_lines,
    _time_is_text,
    block_metadata,
    cut_last_field,
    find_header,
    header_fields,
    known_headers,
    sniff_dialect,
)
from .mapping import Mapping
from .resolve import Resolution, resolve_columns

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv
    import pyarrow.ipc as pa_ipc
else:  # imported on first use (fswlog.lazy)
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")
    pacsv = deferred("pyarrow.csv")
    pa_ipc = deferred("pyarrow.ipc")

#: Smallest file (on disk) read by streaming; a smaller one is read whole [bytes].
STREAM_MIN_BYTES = 8 << 20
#: Bytes at the start of the file the header and the dialect must be found in [bytes].
HEAD_BYTES = 4 << 20
#: Bytes kept from the end of the file, for a last line cut short [bytes].
TAIL_BYTES = 1 << 16
#: Bytes read from the file at a time [bytes].
READ_BYTES = 1 << 20
#: pyarrow's CSV block size here [bytes]: its reader reads up to 32 blocks ahead of the
#: batches taken, so the block bounds the memory (with 16 MiB blocks the read-ahead held
#: up to 512 MiB: the whole file of a 1-hour log). A data line longer than this is read
#: by the whole-file reader (its block is :data:`~fswlog.io.delimited.CSV_BLOCK_BYTES`).
STREAM_BLOCK_BYTES = 1 << 20


class _NotStreamable(Exception):
    """The file is read whole instead (the reason, for tests and debugging)."""


class _Scanner:
    """The decompressed bytes of the file as a file object for pyarrow, checked as they
    pass: no NUL byte, no quote in the body, valid UTF-8; the last bytes kept.

    Problems are recorded (``self.problem``) and end the stream, so an exception never
    has to cross pyarrow's reader thread."""

    def __init__(self, source: IO[bytes], raw: IO[bytes], first: bytes, limit: int,
                 head_bytes: int) -> None:
        self._source = source
        self._raw = raw  # the file on disk, for progress
        self._pending = first
        self._limit = limit
        self.total = head_bytes  # decompressed bytes so far
        self.problem: str | None = None
        self.tail = b""
        self._utf8: Any = None
        self.closed = False

    def check(self, data: bytes, *, body: bool = True) -> None:
        """Record a problem of *data*, a piece of the file (*body*: after the header)."""
        if self.problem is not None:
            return
        if b"\x00" in data:
            self.problem = "NUL byte"
        elif body and b'"' in data:
            self.problem = "quotes"
        elif self._utf8 is not None or not data.isascii():
            if self._utf8 is None:
                self._utf8 = codecs.getincrementaldecoder("utf-8")()
            try:
                self._utf8.decode(data)
            except UnicodeDecodeError:
                self.problem = "not UTF-8"

    def read(self, n: int = -1) -> bytes:
        if self.problem is not None:
            return b""
        if self._pending:
            data, self._pending = self._pending, b""
        else:
            try:
                data = self._source.read(READ_BYTES if n is None or n < 0 else max(n, 1))
            except (OSError, EOFError, zlib.error):
                self.problem = "read error"
                return b""
            self.total += len(data)
            if self.total > self._limit:
                self.problem = "decompression limit"
                return b""
            if not data and self._utf8 is not None:
                try:
                    self._utf8.decode(b"", final=True)
                except UnicodeDecodeError:
                    self.problem = "not UTF-8"
            self.check(data)
        if data:
            self.tail = (self.tail + data)[-TAIL_BYTES:]
        return b"" if self.problem is not None else data

    def tell_raw(self) -> int:
        return self._raw.tell()

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def close(self) -> None:
        self.closed = True


def _read_head(f: IO[bytes], n: int) -> bytes:
    out = bytearray()
    while len(out) < n:
        piece = f.read(n - len(out))
        if not piece:
            break
        out += piece
    return bytes(out)


def _csv_options(names: list[str], types: dict[str, pa.DataType], dialect: Dialect
                 ) -> tuple[pacsv.ReadOptions, pacsv.ParseOptions, pacsv.ConvertOptions]:
    """The options of :func:`~fswlog.io.delimited.parse_body` without quoted line breaks,
    and with blank lines kept (a blank line is then a row of one field: an error, and
    the file is read whole)."""
    return (pacsv.ReadOptions(column_names=names, block_size=STREAM_BLOCK_BYTES),
            pacsv.ParseOptions(delimiter=dialect.delimiter, newlines_in_values=False,
                               ignore_empty_lines=False),
            pacsv.ConvertOptions(column_types=types, null_values=[""],
                                 strings_can_be_null=True, quoted_strings_can_be_null=True,
                                 decimal_point=dialect.decimal))


@dataclass
class CsvPlan:
    """A CSV log checked by :func:`plan_csv`, ready to be read as blocks of rows.

    Attributes
    ----------
    path
        The file.
    n_rows
        Number of data rows.
    dense
        Canonical signals with a value on every row (data-model order of the resolution).
    sparse
        Canonical signals with empty cells -> their number of samples.
    extra, extra_text
        Unmapped columns whose cells are all numbers, and the others, by header.
    t_first_s, t_last_s
        The first and last time [s].
    notes, units, metadata, sources, detected
        As in :class:`~fswlog.io.table.RawTable`.
    """

    path: str
    n_rows: int
    dense: list[str]
    sparse: dict[str, int]
    extra: list[str]
    extra_text: list[str]
    t_first_s: float
    t_last_s: float
    notes: list[str]
    units: dict[str, str]
    metadata: dict[str, str]
    sources: dict[str, str]
    detected: dict[str, str]
    source_format: str = "csv"
    gz: bool = False
    body_start: int = 0
    dialect: Dialect = field(default_factory=lambda: Dialect(",", "."))
    resolution: Resolution | None = None
    types: dict[str, pa.DataType] = field(default_factory=dict)
    fold: frozenset[str] = frozenset()
    extra_index: dict[str, int] = field(default_factory=dict)
    spill: IO[bytes] | None = field(default=None, repr=False, compare=False)

    def blocks(self, rows: int) -> Iterator[Block]:
        """The rows in blocks of *rows* (the last one shorter): from the parsed copy pass 1
        kept (:data:`spill`, read once), else parsed again from the file.

        Raises
        ------
        InputError
            If the file changed since it was planned (it no longer parses, or holds
            another number of rows), or the copy cannot be read.
        """
        res = self.resolution
        assert res is not None
        pending: _Rows | None = None
        seen = 0
        size = os.path.getsize(self.path)
        with progress_task(f"parsing {os.path.basename(self.path)}", size) as bar:
            done = 0
            for batch in self._batches():
                rows_ = self._convert(batch, res)
                seen += rows_.n
                pending = rows_ if pending is None else pending.join(rows_)
                while pending.n >= rows:
                    block, pending = pending.split(rows)
                    yield self._block(block)
                pos = int(size * min(1.0, seen / max(self.n_rows, 1)))
                bar.update(pos - done)
                done = pos
        if pending is not None and pending.n:
            yield self._block(pending)
        if seen != self.n_rows:
            raise InputError(f"changed while it was read ({seen} rows, {self.n_rows} "
                             f"before)", path=self.path)

    def _batches(self) -> Iterator[pa.RecordBatch]:
        """The parsed batches of pass 1: from the spill file, else parsed again."""
        if self.spill is not None:
            spill, self.spill = self.spill, None
            with spill:
                try:
                    spill.seek(0)
                    yield from pa_ipc.open_stream(spill)
                except (pa.ArrowInvalid, OSError) as err:
                    raise InputError(f"cannot read the parsed copy of pass 1 back ({err})",
                                     path=self.path) from None
            return
        ro, po, co = _csv_options(list(self.types), self.types, self.dialect)
        with pa.input_stream(self.path, compression="gzip" if self.gz else None) as src:
            try:
                if self.body_start:
                    src.read(self.body_start)
                yield from pacsv.open_csv(src, read_options=ro, parse_options=po,
                                          convert_options=co)
            except (pa.ArrowInvalid, OSError) as err:
                raise InputError(f"changed while it was read ({err})", path=self.path
                                 ) from None

    def _convert(self, batch: pa.RecordBatch, res: Resolution) -> _Rows:
        cols: dict[str, np.ndarray] = {}
        present: dict[str, np.ndarray] = {}
        for name, r in res.signals.items():
            col = batch.column(r.index)
            raw = to_numpy(col)
            y = _canonical(name, raw, r, fold=name in self.fold)
            cols[name] = y
            if name in self.sparse:
                present[name] = valid_mask(col)
        extra = {h: strings_to_float(batch.column(self.extra_index[h]),
                                     self.dialect.decimal)[0] for h in self.extra}
        text = {h: pc.fill_null(batch.column(self.extra_index[h]), "").to_pylist()
                for h in self.extra_text}
        return _Rows(cols, present, extra, text)

    def _block(self, rows: _Rows) -> Block:
        t = rows.cols["time_s"]
        sparse = {}
        for name in self.sparse:
            p = rows.present[name]
            sparse[name] = (t[p], rows.cols[name][p])
        return Block(
            time_s=t, signals={n: rows.cols[n] for n in self.dense if n != "time_s"},
            sparse=sparse,
            extra=np.column_stack([rows.extra[h] for h in self.extra]) if self.extra else None,
            extra_text=dict(rows.text) if self.extra_text else None)


@dataclass(frozen=True, slots=True)
class Block:
    """Rows of a :class:`CsvPlan`, as :meth:`fswlog.dataset.LogWriter.write_block` takes
    them: ``time_s`` [s], the dense signals, the multi-rate samples (times [s], values),
    the unmapped numeric columns as one (rows, columns) array and the text columns."""

    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    sparse: dict[str, tuple[np.ndarray, np.ndarray]]
    extra: np.ndarray | None
    extra_text: dict[str, list[str]] | None


@dataclass
class _Rows:
    """Converted rows not yet written."""

    cols: dict[str, np.ndarray]
    present: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    text: dict[str, list[str]]

    @property
    def n(self) -> int:
        return len(self.cols["time_s"])

    def join(self, other: _Rows) -> _Rows:
        def cat(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
            return {k: np.concatenate((v, b[k])) for k, v in a.items()}

        return _Rows(cat(self.cols, other.cols), cat(self.present, other.present),
                     cat(self.extra, other.extra),
                     {k: v + other.text[k] for k, v in self.text.items()})

    def split(self, k: int) -> tuple[_Rows, _Rows]:
        def part(s: slice) -> _Rows:
            return _Rows({n: v[s] for n, v in self.cols.items()},
                         {n: v[s] for n, v in self.present.items()},
                         {n: v[s] for n, v in self.extra.items()},
                         {n: v[s] for n, v in self.text.items()})

        return part(slice(0, k)), part(slice(k, None))


def _canonical(name: str, raw: np.ndarray, r: Any, *, fold: bool) -> np.ndarray:
    """A column in the canonical unit as :func:`~fswlog.io.table.assemble` makes it:
    converted, non-finite values NaN, folded to magnitudes if *fold*."""
    y = r.conversion.apply(raw)
    finite = np.isfinite(y)
    if not finite.all():
        y = np.where(finite, y, np.nan)
    if fold:
        y = np.abs(y)
    return np.asarray(y, dtype=np.float64)


def plan_csv(path: str, *, mapping: Mapping | None = None, delimiter: str | None = None,
             decimal: str | None = None, encoding: str | None = None,
             required: Sequence[str] = TWIN_REQUIRED,
             min_bytes: int | None = None, spill: bool = True,
             spill_dir: str | None = None) -> CsvPlan | None:
    """Check a CSV log batch by batch (see the module) and plan its reading as blocks;
    None for a file to read whole with :func:`~fswlog.io.delimited.read_csv` (see the
    module for which). The warnings of the check are given only when a plan is returned
    (the whole-file reader gives its own). *path* is an existing file with a CSV ending
    and the arguments are validated (:func:`fswlog.io.read_table`); *min_bytes* is the
    smallest file streamed (default :data:`STREAM_MIN_BYTES`). With *spill*, pass 1 keeps
    the parsed batches in an anonymous temporary file in *spill_dir* (default: the
    system's; Arrow IPC, uncompressed, about 8 bytes per number: 1.5 times a CSV of
    numbers) so that pass 2 reads them back instead of parsing the text again; the file
    has no name (it is gone when closed, or when the process ends), and when it cannot be
    written pass 2 parses the file again."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            plan = _plan(path, mapping, delimiter, decimal, encoding, tuple(required),
                         STREAM_MIN_BYTES if min_bytes is None else min_bytes,
                         spill_dir if spill else _NO_SPILL)
        except _NotStreamable:
            return None
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return plan


#: *spill_dir* of :func:`_plan` for no spill file.
_NO_SPILL = "\0"


def _open_spill(spill_dir: str | None) -> IO[bytes] | None:
    """An anonymous temporary file for the parsed batches, or None."""
    if spill_dir == _NO_SPILL:
        return None
    try:
        return tempfile.TemporaryFile(dir=spill_dir)
    except OSError:
        return None


def _plan(path: str, mapping: Mapping | None, delimiter: str | None, decimal: str | None,
          encoding: str | None, required: tuple[str, ...], min_bytes: int,
          spill_dir: str | None) -> CsvPlan:
    size = os.path.getsize(path)
    if size < min_bytes:
        raise _NotStreamable("small file")
    if encoding is not None or (mapping is not None and mapping.encoding is not None):
        raise _NotStreamable("forced encoding")
    with open(path, "rb") as f:
        gz = f.read(2) == b"\x1f\x8b"
        f.seek(0)
        if not gz and path.lower().endswith(".gz"):
            raise _NotStreamable("not gzip")
        src: IO[bytes] = gzip.GzipFile(fileobj=f) if gz else f  # type: ignore[assignment]
        try:
            head = _read_head(src, HEAD_BYTES)
        except (OSError, EOFError, zlib.error) as err:
            raise _NotStreamable("read error") from err
        return _plan_body(path, f, src, head, gz, size, mapping, delimiter, decimal,
                          required, spill_dir)


def _plan_body(path: str, f: IO[bytes], src: IO[bytes], head: bytes, gz: bool, size: int,
               mapping: Mapping | None, delimiter: str | None, decimal: str | None,
               required: tuple[str, ...], spill_dir: str | None) -> CsvPlan:
    whole = len(head) < HEAD_BYTES
    if head.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\n" not in head:
        raise _NotStreamable("UTF-16 or CR line ends")
    try:
        pre = find_header(path, head, header_line=mapping.header_line if mapping else None,
                          known=known_headers(mapping))
        if not whole and pre.body_start + SNIFF_BYTES > len(head):
            raise _NotStreamable("header not in the head")
        dialect = sniff_dialect(path, pre.header, memoryview(head)[pre.body_start:],
                                delimiter=delimiter, decimal=decimal, mapping=mapping)
        headers = header_fields(pre.header, dialect.delimiter)
        res = resolve_columns(headers, path=path, mapping=mapping, required=required)
    except (InputError, UnicodeDecodeError) as err:
        raise _NotStreamable("preamble") from err
    ncols = len(headers)
    if ncols < 2 or "time_s" not in res.signals:
        raise _NotStreamable("one column")
    t_index = res.signals["time_s"].index
    body = memoryview(head)[pre.body_start:]
    if (mapping is not None and mapping.time_format is not None) or _time_is_text(
            body, dialect.delimiter, t_index) or not _sample_lines(body):
        raise _NotStreamable("date-time clock")
    canon = {r.index for r in res.signals.values()}
    names = [f"c{i}" for i in range(ncols)]
    types = {names[i]: (pa.float64() if i in canon else pa.string()) for i in range(ncols)}
    limit = decompression_limit(size) if gz else size + 1
    scan = _Scanner(src, f, bytes(body), limit, len(head))
    scan.check(head[:pre.body_start], body=False)
    scan.check(bytes(body))
    ro, po, co = _csv_options(names, types, dialect)
    stats = _Stats(path, res, dialect)
    spill = _open_spill(spill_dir)
    try:
        with progress_task(f"checking {os.path.basename(path)}", size) as bar:
            try:
                reader = pacsv.open_csv(pa.PythonFile(scan, mode="r"), read_options=ro,
                                        parse_options=po, convert_options=co)
                sink = _Spill(spill, reader.schema)
                done = 0
                for batch in reader:
                    stats.add(batch)
                    sink.write(batch)
                    pos = scan.tell_raw()
                    bar.update(pos - done)
                    done = pos
                spill = sink.close()
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError, _Reject) as err:
                raise _NotStreamable(f"parse: {err}") from err
    except BaseException:
        if spill is not None:
            spill.close()
        raise
    pa.default_memory_pool().release_unused()  # Arrow's allocator keeps freed pages
    try:
        if scan.problem is not None:
            raise _NotStreamable(scan.problem)
        if stats.n_rows == 0:
            raise _NotStreamable("no rows")
        plan = _finish(path, pre, dialect, res, stats, scan, gz, types, mapping)
    except BaseException:
        if spill is not None:
            spill.close()
        raise
    plan.spill = spill
    return plan


class _Spill:
    """The parsed batches of pass 1 written to *spill* as an Arrow IPC stream; a write
    that fails (a full disk) ends the spill (pass 2 then parses the file again)."""

    def __init__(self, spill: IO[bytes] | None, schema: pa.Schema) -> None:
        self._spill = spill
        self._writer: Any = None
        if spill is not None:
            try:
                self._writer = pa_ipc.new_stream(spill, schema)
            except OSError:
                self._drop()

    def _drop(self) -> None:
        if self._spill is not None:
            self._spill.close()
        self._spill, self._writer = None, None

    def write(self, batch: pa.RecordBatch) -> None:
        if self._writer is not None:
            try:
                self._writer.write_batch(batch)
            except OSError:
                self._drop()

    def close(self) -> IO[bytes] | None:
        """The spill file, complete, or None."""
        if self._writer is not None:
            try:
                self._writer.close()
                assert self._spill is not None
                self._spill.flush()
            except OSError:
                self._drop()
        return self._spill


class _Reject(Exception):
    """A check failed: the whole-file reader names the place."""


class _Stats:
    """What pass 1 learns, batch by batch."""

    def __init__(self, path: str, res: Resolution, dialect: Dialect) -> None:
        self.res, self.dialect = res, dialect
        self.n_rows = 0
        self.nulls = dict.fromkeys(res.signals, 0)
        self.negative = dict.fromkeys(res.signals, 0)
        self.signbit = dict.fromkeys(res.signals, False)
        self.finite = dict.fromkeys(res.signals, 0)
        self.text: set[int] = set()  # unmapped columns that are not all numbers
        self.t_last: float | None = None
        self.t_first = 0.0
        self.checks = StreamChecks(path, res)

    def add(self, batch: pa.RecordBatch) -> None:
        n = batch.num_rows
        if n == 0:
            return
        cols: dict[str, np.ndarray] = {}
        for name, r in self.res.signals.items():
            col = batch.column(r.index)
            raw = to_numpy(col)
            self.nulls[name] += col.null_count
            if name == "controller_active":
                ok = ~np.isnan(raw)  # nulls are NaN too
                if np.any(ok & (raw != 0.0) & (raw != 1.0)):
                    raise _Reject("flag")
            y = _canonical(name, raw, r, fold=False)
            finite = np.isfinite(y)
            self.finite[name] += int(np.count_nonzero(finite))
            if name in MAGNITUDE_SIGNALS:
                self.signbit[name] = self.signbit[name] or bool(np.signbit(y[finite]).any())
                self.negative[name] += int(np.count_nonzero(y < 0))
                y = np.abs(y)  # for the plausibility checks: the folded values
            cols[name] = y
        t = cols["time_s"]
        if col_nulls := self.nulls["time_s"]:
            raise _Reject(f"empty time ({col_nulls})")
        if not np.isfinite(t).all():
            raise _Reject("time not finite")
        if not (t[1:] > t[:-1]).all() or (self.t_last is not None and not t[0] > self.t_last):
            raise _Reject("time not increasing")
        if self.t_last is None:
            self.t_first = float(t[0])
        self.t_last = float(t[-1])
        for i, _h in self.res.extras:
            if i in self.text:
                continue
            try:
                strings_to_float(batch.column(i), self.dialect.decimal)
            except BadCell:
                self.text.add(i)
        for i in self.res.unnamed:
            vals = extra_column(batch.column(i), self.dialect.decimal)
            empty = (np.asarray([not v.strip() for v in vals], dtype=bool)
                     if vals.dtype == object else np.isnan(vals))
            if not empty.all():
                raise _Reject("unnamed column with values")
        self.checks.add(cols)
        self.n_rows += n


def _finish(path: str, pre: Preamble, dialect: Dialect, res: Resolution, stats: _Stats,
            scan: _Scanner, gz: bool, types: dict[str, pa.DataType],
            mapping: Mapping | None) -> CsvPlan:
    """The plan from what pass 1 found; the warnings of the whole-file reader, in its
    order."""
    tail = scan.tail
    if not tail.endswith(b"\n") and b"\n" not in tail and scan.total > len(tail):
        raise _NotStreamable("last line longer than the tail kept")
    notes: list[str] = ["gzip-compressed: decompressed"] if gz else []
    notes += [f"comment: {c}" for c in pre.comments]
    if pre.block:
        notes.append(f"metadata block before the header (lines {pre.block[0][0]}-"
                     f"{pre.block[-1][0]}): kept as provenance")
    if (dialect.delimiter, dialect.decimal) != (",", "."):
        notes.append(f"delimiter {dialect.delimiter!r}, decimal {dialect.decimal!r}")
    notes += [f"column {i + 1} has no header and no values: ignored" for i in res.unnamed]
    notes += list(res.notes)
    fold = set()
    for name, r in res.signals.items():
        if not r.conversion.is_identity:
            notes.append(f"{name}: {r.conversion.describe()}")
        if name in MAGNITUDE_SIGNALS and stats.signbit[name]:
            fold.add(name)
            if stats.negative[name]:
                notes.append(f"{name}: negative sign convention folded to magnitude "
                             f"({stats.negative[name]} of {stats.finite[name]} values "
                             f"negative)")
    first_line = pre.header_line + 1
    cut = cut_last_field(tail, dialect.delimiter)
    if cut is not None:
        warn(f"the last line ends without a line break in {cut!r}, a number cut short: "
             "the file is probably truncated (written while the logger crashed?)",
             path=path, where=f"line {first_line + stats.n_rows - 1}")
    if not stats.checks.finish():
        raise _NotStreamable("a warning needs the whole column")
    dense = [n for n in res.signals if stats.nulls[n] == 0]
    sparse = {n: stats.n_rows - stats.nulls[n] for n in res.signals if stats.nulls[n]}
    extras = [(i, h) for i, h in res.extras]
    return CsvPlan(
        path=path, n_rows=stats.n_rows, dense=dense, sparse=sparse,
        extra=[h for i, h in extras if i not in stats.text],
        extra_text=[h for i, h in extras if i in stats.text],
        t_first_s=stats.t_first, t_last_s=float(stats.t_last or 0.0), notes=notes,
        units={n: r.unit for n, r in res.signals.items()},
        metadata=block_metadata(pre.block),
        sources={n: r.header for n, r in res.signals.items()},
        detected={"encoding": "utf-8", "delimiter": dialect.delimiter,
                  "decimal": dialect.decimal, "header_line": str(pre.header_line)},
        gz=gz, body_start=pre.body_start, dialect=dialect, resolution=res, types=types,
        fold=frozenset(fold), extra_index={h: i for i, h in extras})


__all__ = ["plan_csv", "CsvPlan", "Block", "STREAM_MIN_BYTES", "STREAM_BLOCK_BYTES",
           "HEAD_BYTES", "TAIL_BYTES", "READ_BYTES"]
