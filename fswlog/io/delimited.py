"""The CSV reader: delimited text weld logs (``.csv``, ``.txt``, ``.tsv``, each also
``.gz``-compressed).

A file is read in stages, each a function of its own:

1. **bytes** (:func:`read_bytes`): the file, gunzipped when it is gzip data;
2. **text** (:func:`decode_text`, :func:`normalize_line_ends`): the encoding (given, or
   a byte-order mark: UTF-8 or UTF-16; else UTF-8; else cp1252 with a note) turned into
   UTF-8; classic Mac line ends (CR only) become line breaks;
3. **header** (:func:`find_header`): blank lines, ``#`` comments and a metadata block
   (``Anlage:<TAB>KUKA ...`` lines, kept as key/value provenance), then the header line;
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

import codecs
import csv
import gzip
import io
import os
import re
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, warn
from ..lazy import deferred
from ..limits import decompression_limit
from ..progress import task as progress_task
from ..signals import LOG_BY_NAME, TWIN_REQUIRED
from ..units import parse_header
from .cells import BadCell, cell_text, extra_column, strings_to_float, to_numpy
from .mapping import DELIMITERS, Mapping
from .resolve import Resolution, resolve_columns
from .table import RawTable, assemble
from .timestamps import looks_like_datetime, parse_text_clock

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv
else:  # imported on first use (fswlog.lazy)
    pa = deferred("pyarrow")
    pc = deferred("pyarrow.compute")
    pacsv = deferred("pyarrow.csv")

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
    block: tuple[tuple[int, str], ...] = ()  #: (line, text) of the metadata block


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


#: The encoding text that is not UTF-8 is read in (German and English Windows tools).
FALLBACK_ENCODING = "cp1252"
_BOMS: tuple[tuple[bytes, str], ...] = ((b"\xef\xbb\xbf", "utf-8-sig"),
                                        (b"\xff\xfe", "utf-16"), (b"\xfe\xff", "utf-16"))


def _decode_error(path: str, raw: bytes, start: int, what: str) -> InputError:
    line = raw.count(b"\n", 0, start) + 1
    return InputError(f"{what}: invalid byte 0x{raw[start]:02x} at byte offset {start}",
                      path=path, where=f"line {line}")


def decode_text(path: str, raw: bytes,
                encoding: str | None = None) -> tuple[bytes, str, str | None]:
    """*raw* as UTF-8 bytes (line numbers unchanged), the encoding it was read in, and a
    note when that was not UTF-8.

    *encoding* forces one; else a byte-order mark decides (UTF-8, or UTF-16 as Excel's
    "Unicode text" export writes it), else UTF-8, else :data:`FALLBACK_ENCODING`.

    Raises
    ------
    InputError
        For binary data (a NUL byte in 8-bit text), or bytes the encoding cannot decode,
        naming the line and the byte offset.
    """
    if encoding is None:
        encoding = next((enc for bom, enc in _BOMS if raw.startswith(bom)), None)
        if encoding == "utf-8-sig":
            encoding = None  # the header stage skips a UTF-8 byte-order mark
    if encoding is not None:
        try:
            text = raw.decode(encoding)
        except UnicodeDecodeError as err:
            if encoding == "utf-16":
                raise InputError(f"broken UTF-16 text: {err.reason} at byte offset "
                                 f"{err.start}", path=path) from None
            raise _decode_error(path, raw, err.start, f"not {encoding} text") from None
        note = None if codecs.lookup(encoding).name == "utf-8" else (
            f"text encoding {encoding}" + (" (byte-order mark)" if raw[:2] in (
                b"\xff\xfe", b"\xfe\xff") else ""))
        return text.lstrip("\ufeff").encode("utf-8"), encoding, note
    nul = raw.find(b"\x00")
    if nul >= 0:
        line = raw.count(b"\n", 0, nul) + 1
        raise InputError(f"binary data, not a text CSV: NUL byte at byte offset {nul}",
                         path=path, where=f"line {line}")
    if raw.isascii():
        return raw, "utf-8", None
    try:
        raw.decode("utf-8")
        return raw, "utf-8", None
    except UnicodeDecodeError as err:
        first_bad = err.start
    try:
        text = raw.decode(FALLBACK_ENCODING)
    except UnicodeDecodeError as err:
        raise _decode_error(path, raw, err.start,
                            f"neither UTF-8 nor {FALLBACK_ENCODING} text (binary data?)"
                            ) from None
    line = raw.count(b"\n", 0, first_bad) + 1
    return text.encode("utf-8"), FALLBACK_ENCODING, (
        f"not UTF-8 (byte 0x{raw[first_bad]:02x} on line {line}): read as "
        f"{FALLBACK_ENCODING}; pass --encoding or set [csv] encoding if that is wrong")


def normalize_line_ends(raw: bytes) -> tuple[bytes, str | None]:
    """*raw* with classic Mac line ends (CR only, as some spreadsheet exports still
    write them) turned into line breaks, and a note if that was done."""
    if b"\n" not in raw and b"\r" in raw.rstrip(b"\r"):
        return (raw.replace(b"\r", b"\n"),
                "line ends are CR only (classic Mac): read as line breaks")
    return raw, None


# --- 3. header --------------------------------------------------------------------------------


def _text_lines(path: str, raw: bytes) -> Iterator[tuple[int, int, str]]:
    """(1-based line number, byte offset after the line, text) of each line, a UTF-8
    byte-order mark skipped.

    Raises
    ------
    InputError
        For a line longer than :data:`MAX_HEADER_LINE_BYTES`.
    """
    pos = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    line_no = 0
    while pos < len(raw):
        line_no += 1
        nl = raw.find(b"\n", pos, pos + MAX_HEADER_LINE_BYTES + 1)
        if nl < 0 and len(raw) - pos > MAX_HEADER_LINE_BYTES:
            raise InputError(f"line is longer than {MAX_HEADER_LINE_BYTES >> 20} MiB without "
                             f"a line break: not a CSV log", path=path, where=f"line {line_no}")
        end = len(raw) if nl < 0 else nl + 1
        yield line_no, end, raw[pos:end].decode("utf-8").rstrip("\r\n")
        pos = end


def find_header(path: str, raw: bytes, *, header_line: int | None = None,
                known: frozenset[str] = frozenset()) -> Preamble:
    """Skip a UTF-8 byte-order mark, blank lines, ``#`` comment lines and a metadata
    block; the next line is the header.

    A metadata block (``Anlage:<TAB>KUKA KR500``, ``Datum:<TAB>12.03.2024``, as PLC and
    DAQ exports write before the table) is detected as the lines before the header that
    :func:`table_start` finds (it prefers the line naming the *known* headers).
    *header_line* (1-based, ``[csv] header_line``) sets the header line instead; the
    lines before it are then the block.

    Raises
    ------
    InputError
        If a line before the header is longer than :data:`MAX_HEADER_LINE_BYTES`, the
        file holds no header line, or *header_line* is past the end or blank.
    """
    comments: list[str] = []
    block: list[tuple[int, str]] = []
    if header_line is not None:
        for line_no, end, text in _text_lines(path, raw):
            if line_no < header_line:
                if text.strip():
                    block.append((line_no, text))
                continue
            if not text.strip():
                raise InputError("the header line ([csv] header_line) is blank", path=path,
                                 where=f"line {line_no}")
            return Preamble(header=text, header_line=line_no, body_start=end, comments=(),
                            block=tuple(block))
        raise InputError(f"the header line ([csv] header_line = {header_line}) is past the "
                         f"end of the file", path=path)
    candidates: list[tuple[int, int, str]] = []
    size = 0
    for line_no, end, text in _text_lines(path, raw):
        if not text.strip():
            continue
        if not candidates and text.lstrip().startswith("#"):
            comments.append(text)
            continue
        candidates.append((line_no, end, text))
        size += len(text)
        if len(candidates) >= SNIFF_LINES or size >= SNIFF_BYTES:
            break
    if not candidates:
        raise InputError("no header line: the file holds only comments or blank lines",
                         path=path)
    k = table_start([c[2] for c in candidates], known)
    block = [(n, t) for n, _, t in candidates[:k]]
    line_no, end, text = candidates[k]
    return Preamble(header=text, header_line=line_no, body_start=end,
                    comments=tuple(comments), block=tuple(block))


def _is_number(cell: str) -> bool:
    try:
        float(cell.replace(",", "."))
    except ValueError:
        return False
    return True


def _is_data(fields: Sequence[str]) -> bool:
    """True for the fields of a data line: every non-empty one a number or a date-time."""
    cells = [f for f in fields if f.strip()]
    return bool(cells) and all(_is_number(f) or looks_like_datetime(f) for f in cells)


def _known_count(fields: Sequence[str], known: frozenset[str]) -> int:
    n = 0
    for f in fields:
        h = f.replace("\ufeff", "").strip().strip('"').strip()
        if h in known or parse_header(h)[0] in known:
            n += 1
    return n


def table_start(lines: Sequence[str], known: frozenset[str] = frozenset()) -> int:
    """Index of the header among the first non-blank lines of a file.

    The data lines (the second half of *lines*) give the delimiter and the number of
    fields. The header is the line before the first data line (fields all numbers or
    date-times) that names the most *known* headers (canonical names, mapped source
    headers); when none names one, the first line if it has the data lines' number of
    fields, else the line just before the first data line. 0 when the lines do not
    look like a table."""
    if len(lines) < 3:
        return 0
    tail = lines[len(lines) // 2:]
    best: tuple[bool, int, str] | None = None
    for d in DELIMITERS:
        counts = {len(split_line(t, d)) for t in tail}
        if len(counts) == 1 and (n := counts.pop()) >= 2:
            score = (all(_is_data(split_line(t, d)) for t in tail), n, d)
            if best is None or score[:2] > best[:2]:
                best = score
    if best is None:
        return 0
    _, n, d = best
    fields = [split_line(t, d) for t in lines]
    first_data = next((i for i, f in enumerate(fields) if len(f) == n and _is_data(f)), 0)
    if first_data == 0:
        return 0
    if known:
        scores = [_known_count(f, known) for f in fields[:first_data]]
        top = max(scores)
        if top > 0:
            return scores.index(top)
    if len(fields[0]) == n:
        return 0
    before = fields[first_data - 1]
    if len(before) == n and not lines[first_data - 1].lstrip().startswith("#"):
        return first_data - 1
    return 0


def block_metadata(block: Sequence[tuple[int, str]]) -> dict[str, str]:
    """Key/value pairs of a metadata block: ``key:<TAB>value``, ``key;value``,
    ``key: value`` (a trailing colon of the key dropped); a line of another shape is kept
    under ``"line N"``."""
    out: dict[str, str] = {}
    for line_no, text in block:
        t = text.strip().lstrip("#").strip()
        m = re.match(r"^([^\t;,:=]+?)\s*(?::\s*[\t;,]?|[\t;,=])\s*(.*)$", t)
        if m and m.group(1).strip():
            key = m.group(1).strip()
            value = re.sub(r"[\t;,]+$", "", m.group(2)).strip()
            value = re.sub(r"\s*\t\s*", " ", value)
        else:
            key, value = f"line {line_no}", t
        if key in out:
            key = f"{key} (line {line_no})"
        out[key] = value
    return out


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
    """Parse the data lines with pyarrow's streaming CSV reader (``pyarrow.csv.open_csv``,
    batch by batch, with a progress bar): columns in *as_string* as text, the others as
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
        source = pa.BufferReader(body)
        try:
            reader = pacsv.open_csv(
                source,
                read_options=pacsv.ReadOptions(column_names=names, block_size=CSV_BLOCK_BYTES),
                parse_options=pacsv.ParseOptions(delimiter=dialect.delimiter,
                                                 newlines_in_values=lines.quoted),
                convert_options=pacsv.ConvertOptions(
                    column_types=types, null_values=[""], strings_can_be_null=True,
                    quoted_strings_can_be_null=True, decimal_point=dialect.decimal),
            )
            batches = []
            with progress_task(f"parsing {os.path.basename(path)}", body.size) as bar:
                done = 0
                for batch in reader:
                    batches.append(batch)
                    bar.update(source.tell() - done)
                    done = source.tell()
            return pa.Table.from_batches(batches, schema=reader.schema)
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
                   dialect: Dialect, lines: _Lines, skip: Sequence[str] = ()
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Canonical name -> (float64 values, present mask) of each resolved column (but the
    signals in *skip*: a date-time clock).

    Raises
    ------
    InputError
        Naming the line and column of the first cell that is not a number.
    """
    n_rows = table.num_rows
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, r in res.signals.items():
        if name in skip:
            continue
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
            values = to_numpy(col)
            if col.null_count == 0:
                present = np.ones(n_rows, dtype=bool)
            else:
                present = np.asarray(to_numpy(pc.is_valid(col)), dtype=bool)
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
    encoding: str | None = None,
    required: Sequence[str] = TWIN_REQUIRED,
    guess_time: bool = False,
) -> RawTable:
    """Read a (possibly gzip-compressed) CSV weld log. See :func:`fswlog.io.read_table`,
    which also validates *delimiter*, *decimal* and *encoding*."""
    raw, notes = read_bytes(path)
    if encoding is None and mapping is not None:
        encoding = mapping.encoding
    raw, enc, enc_note = decode_text(path, raw, encoding)
    if enc_note:
        notes.append(enc_note)
    raw, crlf_note = normalize_line_ends(raw)
    if crlf_note:
        notes.append(crlf_note)
    pre = find_header(path, raw, header_line=mapping.header_line if mapping else None,
                      known=known_headers(mapping))
    notes += [f"comment: {c}" for c in pre.comments]
    metadata = block_metadata(pre.block)
    if pre.block:
        notes.append(f"metadata block before the header (lines {pre.block[0][0]}-"
                     f"{pre.block[-1][0]}): kept as provenance")
    dialect = sniff_dialect(path, pre.header, memoryview(raw)[pre.body_start:],
                            delimiter=delimiter, decimal=decimal, mapping=mapping)
    if (dialect.delimiter, dialect.decimal) != (",", "."):
        notes.append(f"delimiter {dialect.delimiter!r}, decimal {dialect.decimal!r}")

    headers = header_fields(pre.header, dialect.delimiter)
    res = resolve_columns(headers, path=path, mapping=mapping, required=required,
                          time_index=0 if guess_time else None)
    ncols = len(headers)
    quoted = raw.find(b'"', pre.body_start) >= 0  # a quoted value may hold a line break
    lines = _Lines(raw, pre.body_start, pre.header_line + 1, dialect.delimiter, quoted)
    canon = {r.index for r in res.signals.values()}
    as_string = {i for i in range(ncols) if i not in canon}
    time_format = mapping.time_format if mapping is not None else None
    t_index = res.signals["time_s"].index if "time_s" in res.signals else None
    if t_index is not None and (time_format is not None or _time_is_text(
            memoryview(raw)[pre.body_start:], dialect.delimiter, t_index)):
        as_string.add(t_index)
    table = parse_body(path, raw, pre, dialect, ncols, as_string, lines)
    check_multiline_cells(path, table, lines, dialect.delimiter)

    cut = cut_last_field(raw, dialect.delimiter)
    # the raw bytes are no longer needed unless error messages must count lines the hard
    # way (quotes or blank lines): let them go before the columns are converted
    if lines.simple:
        lines.raw = b""
    del raw
    n_rows = table.num_rows
    if n_rows == 0:
        raise InputError(f"no data rows after the header (line {pre.header_line})", path=path)
    if cut is not None:
        warn(f"the last line ends without a line break in {cut!r}, a number cut short: "
             "the file is probably truncated (written while the logger crashed?)",
             path=path, where=lines.where(n_rows - 1))
    clock = None
    if t_index is not None and t_index in as_string and (
            time_format is not None or _first_is_datetime(table.column(t_index))):
        clock = parse_text_clock(table.column(t_index), path=path, fmt=time_format,
                                 locate=lines.where)
    data = number_columns(path, table, res, as_string, dialect, lines,
                          skip=("time_s",) if clock is not None else ())
    extra = {h: extra_column(table.column(i), dialect.decimal) for i, h in res.extras}
    notes += check_unnamed(path, table, res, dialect.decimal, lines)
    del table
    pa.default_memory_pool().release_unused()  # Arrow's allocator keeps freed pages
    table_out = assemble(path=path, source_format="csv", n_rows=n_rows, resolution=res,
                         data=data, extra=extra, notes=notes, locate=lines.where,
                         metadata=metadata, clock=clock)
    table_out.detected.update(encoding=enc, delimiter=dialect.delimiter,
                              decimal=dialect.decimal, header_line=str(pre.header_line))
    return table_out


#: A number cut short: digits (or none) ending in a decimal mark, an exponent or a sign.
_CUT_NUMBER = re.compile(rb"[-+]?[0-9]*([.,][0-9]*)?([eE][-+]?)?")


def cut_last_field(raw: bytes, delimiter: str) -> str | None:
    """The last field of *raw* if the text ends without a line break in what looks like a
    number cut short (``157.``, ``1.5e``, ``-``), else None."""
    if not raw or raw.endswith(b"\n"):
        return None
    field = raw[raw.rfind(b"\n") + 1:].rsplit(delimiter.encode(), 1)[-1].strip()
    if field[-1:] in (b".", b",", b"e", b"E", b"-", b"+") and _CUT_NUMBER.fullmatch(field):
        return field.decode("ascii")
    return None


def known_headers(mapping: Mapping | None) -> frozenset[str]:
    """The headers a header line is recognised by: canonical names and mapped sources."""
    names = set(LOG_BY_NAME)
    if mapping is not None:
        for name in mapping.columns:
            names.update(mapping.sources(name))
    return frozenset(names)


def _time_is_text(body: memoryview, delimiter: str, index: int) -> bool:
    """True if the first data line's time cell is date-time text or an epoch integer
    (:func:`~fswlog.io.timestamps.looks_like_datetime`)."""
    for line in _sample_lines(body)[:1]:
        fields = split_line(line, delimiter)
        return index < len(fields) and looks_like_datetime(fields[index])
    return False


def _first_is_datetime(col: pa.ChunkedArray) -> bool:
    valid = col.drop_null()
    return len(valid) > 0 and looks_like_datetime(str(valid[0].as_py()))


__all__ = [
    "read_csv",
    "read_bytes",
    "decode_text",
    "table_start",
    "block_metadata",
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
    "cut_last_field",
    "Preamble",
    "Dialect",
    "MAX_HEADER_LINE_BYTES",
    "CSV_BLOCK_BYTES",
    "SNIFF_LINES",
]
