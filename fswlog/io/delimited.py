"""The CSV reader: delimited text weld logs (``.csv``, ``.txt``, ``.tsv``, each also
``.gz``-compressed).

A file is read in stages, each a function of its own:

1. **bytes** (:func:`read_bytes`): the file, gunzipped when it is gzip data;
2. **text** (:func:`check_text`, :func:`normalize_line_ends`): UTF-8 is required (a
   UTF-8 byte-order mark is skipped); classic Mac line ends (CR only) become line breaks;
3. **header** (:func:`find_header`): blank lines and ``#`` comments, then the header line;
4. **dialect** (:func:`sniff_dialect`): the delimiter (``,`` ``;`` TAB ``|``) and the
   decimal separator, from the arguments, the MAP file's ``[csv]`` section, or detected;
5. **parse** (:func:`parse_body`): pyarrow's multi-threaded C++ CSV parser with
   correctly rounded float parsing (a value written with :func:`repr` reads back
   bit-identical); a column that is not all numbers is parsed cell by cell
   (:func:`number_columns`) to name the bad cell;
6. **units and checks**: :func:`~fswlog.io.resolve.resolve_columns` (after the dialect)
   and :func:`~fswlog.io.table.assemble`.

An empty cell is "no sample" and a literal ``nan``/``inf`` a sample that is not finite.
Errors name the 1-based physical line (comments, blank lines and quoted line breaks
counted).
"""

from __future__ import annotations

import csv
import gzip
import io
import re
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from ..errors import InputError
from ..limits import decompression_limit
from ..signals import TWIN_REQUIRED
from .cells import BadCell, cell_text, extra_column, strings_to_float
from .mapping import DELIMITERS, Mapping
from .resolve import Resolution, resolve_columns
from .table import RawTable, assemble

#: Longest comment or header line accepted [bytes].
MAX_HEADER_LINE_BYTES = 1 << 20
#: pyarrow's CSV block size; a data line longer than this is refused [bytes].
CSV_BLOCK_BYTES = 16 << 20
#: Data lines looked at to detect the delimiter and the decimal separator.
SNIFF_LINES = 200
#: Bytes of the body the dialect is detected from.
SNIFF_BYTES = 1 << 16

_COMMA_NUMBER = re.compile(r"^\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*$")
_DOT_NUMBER = re.compile(r"^\s*[+-]?(?:\d*\.\d+|\d+\.)(?:[eE][+-]?\d+)?\s*$")


@dataclass(frozen=True, slots=True)
class Preamble:
    """What precedes the data: comment lines and the header line."""

    header: str  #: the header line, without its line end
    header_line: int  #: its 1-based physical line number
    body_start: int  #: byte offset of the line after the header
    comments: tuple[str, ...]  #: the ``#`` comment lines before the header, as written


@dataclass(frozen=True, slots=True)
class Dialect:
    """How the data lines are written."""

    delimiter: str  #: one of :data:`~fswlog.io.mapping.DELIMITERS`
    decimal: str  #: ``"."`` or ``","``


# --- 1. bytes, 2. text ------------------------------------------------------------------------


def read_bytes(path: str) -> tuple[bytes, list[str]]:
    """The file's bytes, decompressed if they are gzip data, and a note if they were.

    Raises
    ------
    InputError
        If the file cannot be read, its gzip data are corrupt or hold 0 bytes, or it is
        named ``.gz`` but is not gzip data.
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except PermissionError as err:
        raise InputError("cannot read: permission denied", path=path) from err
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", path=path) from err
    notes: list[str] = []
    if raw[:2] == b"\x1f\x8b":
        raw = _gunzip(path, raw)
        notes.append("gzip-compressed: decompressed")
        if not raw:
            raise InputError("is empty (gzip holding 0 bytes)", path=path)
    elif path.lower().endswith(".gz"):
        raise InputError("is named .gz but is not gzip data", path=path)
    return raw, notes


def _gunzip(path: str, raw: bytes) -> bytes:
    """gzip data decompressed as a bounded stream: at most
    :func:`fswlog.limits.decompression_limit` of the file size.

    Raises
    ------
    InputError
        Corrupt gzip data, or more than the limit (a decompression bomb).
    """
    limit = decompression_limit(len(raw))
    out = bytearray()
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(raw)) as g:
            while piece := g.read(1 << 24):
                out += piece
                if len(out) > limit:
                    raise InputError(f"gzip data decompress to more than {limit} bytes from a "
                                     f"{len(raw)}-byte file: a decompression bomb, or a log "
                                     "too large to read", path=path)
    except (OSError, EOFError, zlib.error) as err:
        raise InputError(f"corrupt gzip data: {err}", path=path) from err
    return bytes(out)


def check_text(path: str, raw: bytes) -> None:
    """Refuse UTF-16, binary data (a NUL byte) and bytes that are not UTF-8.

    Raises
    ------
    InputError
        Naming the line and the byte offset of the first offending byte.
    """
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


def normalize_line_ends(raw: bytes) -> tuple[bytes, str | None]:
    """*raw* with classic Mac line ends (CR only, as some spreadsheet exports still
    write them) turned into line breaks, and a note if that was done."""
    if b"\n" not in raw and b"\r" in raw.rstrip(b"\r"):
        return (raw.replace(b"\r", b"\n"),
                "line ends are CR only (classic Mac): read as line breaks")
    return raw, None


# --- 3. header --------------------------------------------------------------------------------


def find_header(path: str, raw: bytes) -> Preamble:
    """Skip a UTF-8 byte-order mark, blank lines and ``#`` comment lines; the next line
    is the header.

    Raises
    ------
    InputError
        If a line before the header is longer than :data:`MAX_HEADER_LINE_BYTES`, or the
        file holds no header line.
    """
    pos = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    line_no = 0
    comments: list[str] = []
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
            comments.append(text)
            continue
        return Preamble(header=text, header_line=line_no, body_start=pos,
                        comments=tuple(comments))
    raise InputError("no header line: the file holds only comments or blank lines",
                     path=path)


def split_line(line: str, delimiter: str) -> list[str]:
    """The fields of one line (quotes honoured, as the csv module reads them)."""
    try:
        return next(csv.reader([line], delimiter=delimiter), [])
    except csv.Error:  # e.g. a lone carriage return inside the line
        return line.split(delimiter)


def header_fields(header: str, delimiter: str) -> list[str]:
    """The header's fields; a field with whitespace around its quotes is unquoted."""
    return [_unquote(h) for h in split_line(header, delimiter)]


def _unquote(header: str) -> str:
    """A header cell with whitespace around its quotes (``' "time_s" '``) unquoted."""
    h = header.strip()
    if len(h) >= 2 and h[0] == h[-1] == '"':
        return h[1:-1].replace('""', '"')
    return header


# --- 4. dialect -------------------------------------------------------------------------------


def sniff_delimiter(header: str, sample: Sequence[str]) -> str:
    """The one of ``,`` ``;`` TAB ``|`` that splits the header into the most fields (at
    least two), preferring one that splits every sample line into as many; ``,`` if
    none splits the header."""
    best: tuple[bool, int] | None = None
    delimiter = ","
    lines = [s for s in sample if s.strip()]
    for d in DELIMITERS:
        n = len(split_line(header, d))
        if n < 2:
            continue
        score = (all(len(split_line(s, d)) == n for s in lines), n)
        if best is None or score > best:
            best, delimiter = score, d
    return delimiter


def sniff_decimal(delimiter: str, sample: Sequence[str]) -> str:
    """``","`` if the delimiter is not ``,`` and the sample lines hold more numbers like
    ``8,3`` than like ``8.3``; else ``"."``."""
    if delimiter == ",":
        return "."
    cells = [c for s in sample if s.strip() for c in split_line(s, delimiter)]
    commas = sum(1 for c in cells if _COMMA_NUMBER.match(c))
    dots = sum(1 for c in cells if _DOT_NUMBER.match(c))
    return "," if commas > dots else "."


def _sample_lines(body: memoryview) -> list[str]:
    """The first :data:`SNIFF_LINES` complete data lines of *body* (from its first
    :data:`SNIFF_BYTES` bytes)."""
    sample = bytes(body[:SNIFF_BYTES]).decode("utf-8", errors="replace").splitlines()
    if len(body) > SNIFF_BYTES:
        sample = sample[:-1]  # cut short
    return sample[:SNIFF_LINES]


def sniff_dialect(path: str, header: str, body: memoryview, *, delimiter: str | None,
                  decimal: str | None, mapping: Mapping | None) -> Dialect:
    """The dialect: *delimiter* and *decimal* where given, else the MAP file's ``[csv]``
    section, else detected from the header and the first data lines.

    Raises
    ------
    InputError
        If delimiter and decimal separator are the same character.
    """
    if delimiter is None and mapping is not None:
        delimiter = mapping.delimiter
    if decimal is None and mapping is not None:
        decimal = mapping.decimal
    if delimiter is None or decimal is None:
        sample = _sample_lines(body)
        if delimiter is None:
            delimiter = sniff_delimiter(header, sample)
        if decimal is None:
            decimal = sniff_decimal(delimiter, sample)
    if delimiter == decimal:
        raise InputError(f"delimiter and decimal separator are both {delimiter!r}", path=path)
    return Dialect(delimiter, decimal)


# --- 5. parse ---------------------------------------------------------------------------------


class _Lines:
    """Row index -> 1-based physical line number of a CSV body (computed on demand)."""

    def __init__(self, raw: bytes, start: int, first_line: int, delimiter: str,
                 quoted: bool) -> None:
        self.raw = raw
        self.start = start  # byte offset of the first data line
        self.first_line = first_line
        self.delimiter = delimiter
        self.quoted = quoted  # the body holds a quote
        self.error_line = first_line  # set by records() when the csv module gives up
        self._simple: bool | None = None

    @property
    def simple(self) -> bool:
        """No quotes and no blank lines: row k is physical line first_line + k."""
        if self._simple is None:
            b, s = self.raw, self.start
            self._simple = not (self.quoted or b.find(b"\n\n", s) >= 0
                                or b.find(b"\n\r\n", s) >= 0
                                or b.startswith((b"\n", b"\r\n"), s))
        return self._simple

    def records(self) -> Iterator[tuple[list[str], int]]:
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


def parse_body(path: str, raw: bytes, preamble: Preamble, dialect: Dialect, ncols: int,
               as_string: set[int], lines: _Lines) -> pa.Table:
    """Parse the data lines with pyarrow: columns in *as_string* as text, the others as
    float64. A float column that fails to parse is added to *as_string* and the parse
    repeated, so :func:`number_columns` can name the bad cell.

    Raises
    ------
    InputError
        On no data rows, a line with another number of fields than the header, or a
        line longer than pyarrow's block.
    """
    names = [f"c{i}" for i in range(ncols)]
    body = pa.py_buffer(memoryview(raw)[preamble.body_start:])  # no copy
    while True:
        types = {names[i]: (pa.string() if i in as_string else pa.float64())
                 for i in range(ncols)}
        try:
            return pacsv.read_csv(
                pa.BufferReader(body),
                read_options=pacsv.ReadOptions(column_names=names, block_size=CSV_BLOCK_BYTES),
                parse_options=pacsv.ParseOptions(delimiter=dialect.delimiter,
                                                 newlines_in_values=lines.quoted),
                convert_options=pacsv.ConvertOptions(
                    column_types=types, null_values=[""], strings_can_be_null=True,
                    quoted_strings_can_be_null=True, decimal_point=dialect.decimal),
            )
        except pa.ArrowInvalid as err:
            msg = str(err)
            m = re.search(r"In CSV column #(\d+): CSV conversion error to double", msg)
            if m and int(m.group(1)) not in as_string:
                as_string.add(int(m.group(1)))  # parse it cell by cell
                continue
            if "Empty CSV file" in msg:
                raise InputError(f"no data rows after the header (line "
                                 f"{preamble.header_line})", path=path) from None
            raise _parse_error(path, msg, lines, ncols, preamble.header_line) from err


def check_multiline_cells(path: str, table: pa.Table, lines: _Lines,
                          delimiter: str) -> None:
    """A quoted cell that spans lines is an error when the lines it holds look like rows
    (they hold the delimiter: a stray ``"`` such as ``"tool changed`` swallowed them, so
    they would be lost). A closed multi-line text cell without the delimiter loses no
    row and is read as it is.

    Raises
    ------
    InputError
        Naming the line where the cell starts.
    """
    if not lines.quoted:
        return
    for i, col in enumerate(table.columns):
        if not pa.types.is_string(col.type):
            continue
        swallowed = pc.and_(pc.fill_null(pc.match_substring(col, "\n"), False),
                            pc.fill_null(pc.match_substring(col, delimiter), False))
        row = pc.index(swallowed, True).as_py()
        if row < 0:
            continue
        start = lines.first_line
        try:
            for k, (_rec, end) in enumerate(lines.records()):
                if k == row:
                    break
                start = end + 1
        except csv.Error:
            pass
        raise InputError(f"column {i + 1}: a quoted cell runs over the end of its line (a "
                         "stray '\"'?): the rows up to its closing quote would be lost",
                         path=path, where=f"line {start}")


def _parse_error(path: str, msg: str, lines: _Lines, ncols: int,
                 header_line: int) -> InputError:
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


def number_columns(path: str, table: pa.Table, res: Resolution, as_string: set[int],
                   dialect: Dialect, lines: _Lines) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Canonical name -> (float64 values, present mask) of each resolved column.

    Raises
    ------
    InputError
        Naming the line and column of the first cell that is not a number.
    """
    n_rows = table.num_rows
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        col = table.column(r.index)
        if r.index in as_string:
            try:
                data[name] = strings_to_float(col, dialect.decimal)
            except BadCell as bad:
                hint = ""
                if (dialect.decimal == "." and dialect.delimiter != ","
                        and _COMMA_NUMBER.match(bad.text)):
                    hint = " (a decimal comma? pass decimal=',' or set [csv] decimal)"
                raise InputError(f"text {cell_text(bad.text)} in a number column{hint}",
                                 path=path,
                                 where=f"{lines.where(bad.index)}, column {r.header!r}"
                                 ) from None
        else:
            values = col.to_numpy()
            if col.null_count == 0:
                present = np.ones(n_rows, dtype=bool)
            else:
                present = np.asarray(pc.is_valid(col).to_numpy(), dtype=bool)
            data[name] = (values, present)
    return data


def _is_empty(vals: np.ndarray) -> np.ndarray:
    """Cells of an extra column that are empty (NaN also counts: only for ignoring)."""
    if vals.dtype == object:
        return np.asarray([not v.strip() for v in vals], dtype=bool)
    return np.isnan(vals)


def check_unnamed(path: str, table: pa.Table, res: Resolution, decimal: str,
                  lines: _Lines) -> list[str]:
    """Notes on columns without a header and without values (a trailing delimiter).

    Raises
    ------
    InputError
        For a column without a header that holds values.
    """
    notes = []
    for i in res.unnamed:
        filled = np.flatnonzero(~_is_empty(extra_column(table.column(i), decimal)))
        if filled.size:
            raise InputError(f"column {i + 1} has no header but holds values",
                             path=path, where=lines.where(int(filled[0])))
        notes.append(f"column {i + 1} has no header and no values: ignored")
    return notes


# --- the reader -------------------------------------------------------------------------------


def read_csv(
    path: str,
    *,
    mapping: Mapping | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    required: Sequence[str] = TWIN_REQUIRED,
) -> RawTable:
    """Read a (possibly gzip-compressed) CSV weld log. See :func:`fswlog.io.read_table`,
    which also validates *delimiter* and *decimal*."""
    raw, notes = read_bytes(path)
    check_text(path, raw)
    raw, crlf_note = normalize_line_ends(raw)
    if crlf_note:
        notes.append(crlf_note)
    pre = find_header(path, raw)
    notes += [f"comment: {c}" for c in pre.comments]
    dialect = sniff_dialect(path, pre.header, memoryview(raw)[pre.body_start:],
                            delimiter=delimiter, decimal=decimal, mapping=mapping)
    if (dialect.delimiter, dialect.decimal) != (",", "."):
        notes.append(f"delimiter {dialect.delimiter!r}, decimal {dialect.decimal!r}")

    headers = header_fields(pre.header, dialect.delimiter)
    res = resolve_columns(headers, path=path, mapping=mapping, required=required)
    ncols = len(headers)
    quoted = raw.find(b'"', pre.body_start) >= 0  # a quoted value may hold a line break
    lines = _Lines(raw, pre.body_start, pre.header_line + 1, dialect.delimiter, quoted)
    canon = {r.index for r in res.signals.values()}
    as_string = {i for i in range(ncols) if i not in canon}
    table = parse_body(path, raw, pre, dialect, ncols, as_string, lines)
    check_multiline_cells(path, table, lines, dialect.delimiter)

    # the raw bytes are no longer needed unless error messages must count lines the hard
    # way (quotes or blank lines): let them go before the columns are converted
    if lines.simple:
        lines.raw = b""
    del raw
    n_rows = table.num_rows
    if n_rows == 0:
        raise InputError(f"no data rows after the header (line {pre.header_line})", path=path)
    data = number_columns(path, table, res, as_string, dialect, lines)
    extra = {h: extra_column(table.column(i), dialect.decimal) for i, h in res.extras}
    notes += check_unnamed(path, table, res, dialect.decimal, lines)
    del table
    pa.default_memory_pool().release_unused()  # Arrow's allocator keeps freed pages
    return assemble(path=path, source_format="csv", n_rows=n_rows, resolution=res, data=data,
                    extra=extra, notes=notes, locate=lines.where)


__all__ = [
    "read_csv",
    "read_bytes",
    "check_text",
    "normalize_line_ends",
    "find_header",
    "header_fields",
    "split_line",
    "sniff_delimiter",
    "sniff_decimal",
    "sniff_dialect",
    "parse_body",
    "number_columns",
    "check_unnamed",
    "Preamble",
    "Dialect",
    "MAX_HEADER_LINE_BYTES",
    "CSV_BLOCK_BYTES",
    "SNIFF_LINES",
]
