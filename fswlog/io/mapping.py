"""MAP.toml: how the columns of a foreign log map onto the canonical signals.

A mapping file is needed only for logs whose headers are not canonical names; the whole
file is documented in ``docs/mapping.md``::

    # MAP.toml for the German export of the test rig
    [columns]                      # canonical name = "source header" (or a list of them)
    time_s = ["Zeit", "Zeitstempel"]
    axial_force_n = "Kraft [kN]"   # the unit in the header is converted (kN -> N)
    temperature_c = "Temperatur"

    [units]                        # optional: canonical name = "unit of the source column"
    temperature_c = "K"            # overrides whatever the header says
    time_s = "iso8601"             # or a time format: epoch_ms, datenum, "%d.%m.%Y %H:%M:%S"

    [csv]                          # optional: instead of detecting them
    delimiter = ";"
    decimal = ","
    encoding = "cp1252"
    header_line = 5                # or skip_rows = 4

    [files."TC.csv"]               # optional: per added file
    offset_s = 0.42

A source header is matched exactly after stripping whitespace (and a UTF-8 byte-order
mark): either the whole header (``"Kraft [kN]"``) or its name without the unit
annotation (``"Kraft"``); of a list, the first alternative a file has. Every key is
checked when the file is loaded: an unknown section, key or canonical name, a unit that
does not fit the signal's quantity, or a source header claimed twice raises
:class:`~fswlog.errors.ParameterError` naming the file and the key. Whether each source
header exists is checked when a log is read (:func:`fswlog.io.read_table`): a required
signal whose header is missing is an :class:`~fswlog.errors.InputError` naming the MAP
file and the key; an optional one is simply not in that file.
"""

from __future__ import annotations

import codecs
import difflib
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, ParameterError
from ..params import read_toml_file
from ..signals import LOG_BY_NAME
from ..units import conversion
from .suffixes import FOLDER_MAP, MAP_SUFFIX, is_raw_log, log_stem
from .timestamps import TIME_FORMATS, is_time_format

#: Sections a MAP file may have.
SECTIONS: tuple[str, ...] = ("columns", "units", "csv", "files")
#: Keys of the ``[csv]`` section.
CSV_KEYS: tuple[str, ...] = ("delimiter", "decimal", "encoding", "header_line", "skip_rows")
#: Keys of a ``[files."NAME"]`` section.
FILE_KEYS: tuple[str, ...] = ("offset_s",)
#: Accepted CSV delimiters and decimal separators.
DELIMITERS: tuple[str, ...] = (",", ";", "\t", "|")
DECIMALS: tuple[str, ...] = (".", ",")
#: Spellings of the TAB delimiter accepted besides the character itself.
TAB_ALIASES: tuple[str, ...] = ("tab", "TAB", "\\t")


def normalize_delimiter(delimiter: str) -> str:
    """``"tab"``, ``"TAB"`` and a literal backslash-t mean TAB; anything else unchanged."""
    return "\t" if delimiter in TAB_ALIASES else delimiter


@dataclass(frozen=True)
class Mapping:
    """A loaded MAP file.

    Attributes
    ----------
    columns
        Canonical name -> source header, or a tuple of alternative source headers.
    units
        Canonical name -> unit of the source column (overrides the header's unit).
    delimiter, decimal
        CSV dialect, ``None`` to detect it.
    path
        The MAP file, named in errors; ``None`` for a mapping built in code.
    time_format
        How ``time_s`` is written when it is not seconds: a name of
        :data:`~fswlog.io.timestamps.TIME_FORMATS` or a strftime pattern; None to detect.
    encoding
        Text encoding of CSV files (a Python codec name); None to detect.
    header_line
        1-based line of the CSV header; None to detect.
    offsets_s
        File name -> offset [s] added to that file's clock when it is merged onto the
        main file (``[files."NAME"] offset_s``).
    """

    columns: dict[str, str | tuple[str, ...]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    delimiter: str | None = None
    decimal: str | None = None
    path: str | None = None
    time_format: str | None = None
    encoding: str | None = None
    header_line: int | None = None
    offsets_s: dict[str, float] = field(default_factory=dict)

    def sources(self, name: str) -> tuple[str, ...]:
        """The source headers that may feed canonical signal *name*, in order."""
        src = self.columns.get(name)
        if src is None:
            return ()
        return (src,) if isinstance(src, str) else src


def _suggest(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def mapping_from_dict(
    data: dict[str, Any], *, path: str | os.PathLike[str] | None = None
) -> Mapping:
    """Build and validate a :class:`Mapping` from parsed TOML.

    Raises
    ------
    ParameterError
        On an unknown section or key, a wrong type, an unknown unit, a bad CSV dialect,
        or a source header mapped to two signals.
    """
    p = os.fspath(path) if path is not None else None

    def fail(msg: str, where: str | None) -> ParameterError:
        return ParameterError(msg, path=p, where=where)

    for section, body in data.items():
        if section not in SECTIONS:
            raise fail(
                f"unknown section{_suggest(section, SECTIONS)}; "
                f"a MAP file has {', '.join('[' + s + ']' for s in SECTIONS)}",
                f"[{section}]",
            )
        if not isinstance(body, dict):
            raise fail(f"must be a table [{section}], not a {type(body).__name__}",
                       section)

    columns: dict[str, str | tuple[str, ...]] = {}
    claimed: dict[str, str] = {}
    for name, source in data.get("columns", {}).items():
        where = f"[columns] {name}"
        if name not in LOG_BY_NAME:
            raise fail(f"unknown canonical signal{_suggest(name, LOG_BY_NAME)}", where)
        alternatives = source if isinstance(source, list) else [source]
        if not alternatives or not all(isinstance(a, str) and a.strip() for a in alternatives):
            raise fail('must be the source header as a non-empty string, e.g. "Kraft [kN]", '
                       'or a list of them', where)
        keys: list[str] = []
        for alt in alternatives:
            key = alt.replace("\ufeff", "").strip()
            if key in claimed:
                raise fail(f"source header {key!r} is already mapped to {claimed[key]}", where)
            claimed[key] = name
            keys.append(key)
        columns[name] = keys[0] if isinstance(source, str) else tuple(keys)

    units: dict[str, str] = {}
    time_format: str | None = None
    for name, unit in data.get("units", {}).items():
        where = f"[units] {name}"
        if name not in LOG_BY_NAME:
            raise fail(f"unknown canonical signal{_suggest(name, LOG_BY_NAME)}", where)
        if not isinstance(unit, str):
            raise fail('must be a unit string, e.g. "kN"', where)
        if name == "time_s" and is_time_format(unit.strip()):
            time_format = unit.strip()
            continue
        signal = LOG_BY_NAME[name]
        try:
            conversion(signal.quantity, unit)
        except InputError as err:
            raise fail(f"{err.message}; {name} is a {signal.quantity.replace('_', ' ')} "
                       f"[{signal.unit}]", where) from err
        units[name] = unit.strip()

    csv = data.get("csv", {})
    for key in csv:
        if key not in CSV_KEYS:
            raise fail(f"unknown key{_suggest(key, CSV_KEYS)}; [csv] has "
                       f"{', '.join(CSV_KEYS)}", f"[csv] {key}")
    delimiter = csv.get("delimiter")
    if isinstance(delimiter, str):
        delimiter = normalize_delimiter(delimiter)
    if delimiter is not None and delimiter not in DELIMITERS:
        raise fail(f"delimiter must be one of {', '.join(map(repr, DELIMITERS))}, "
                   f"not {delimiter!r}", "[csv] delimiter")
    decimal = csv.get("decimal")
    if decimal is not None and decimal not in DECIMALS:
        raise fail(f"decimal must be '.' or ',', not {decimal!r}", "[csv] decimal")
    if delimiter is not None and delimiter == decimal:
        raise fail(f"delimiter and decimal are both {delimiter!r}", "[csv]")
    encoding = csv.get("encoding")
    if encoding is not None:
        if not isinstance(encoding, str) or not is_codec(encoding):
            raise fail(f"unknown text encoding {encoding!r} (e.g. \"utf-8\", \"cp1252\", "
                       f"\"utf-16\")", "[csv] encoding")
    header_line = _positive_int(csv, "header_line", 1, fail)
    skip_rows = _positive_int(csv, "skip_rows", 0, fail)
    if header_line is not None and skip_rows is not None:
        raise fail("give header_line or skip_rows, not both", "[csv]")
    if skip_rows is not None:
        header_line = skip_rows + 1

    offsets: dict[str, float] = {}
    for name, body in data.get("files", {}).items():
        where = f"[files.{name!r}]"
        if not isinstance(body, dict):
            raise fail(f'must be a table [files."{name}"], not a {type(body).__name__}', where)
        for key, value in body.items():
            if key not in FILE_KEYS:
                raise fail(f"unknown key{_suggest(key, FILE_KEYS)}; a [files.\"NAME\"] "
                           f"section has {', '.join(FILE_KEYS)}", f"{where} {key}")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise fail("must be a number of seconds, e.g. 0.42", f"{where} {key}")
            offsets[name] = float(value)

    return Mapping(columns=columns, units=units, delimiter=delimiter, decimal=decimal, path=p,
                   time_format=time_format, encoding=encoding, header_line=header_line,
                   offsets_s=offsets)


def is_codec(name: str) -> bool:
    """True if *name* is a text encoding Python knows."""
    try:
        codecs.lookup(name)
    except LookupError:
        return False
    return True


def _positive_int(csv: dict[str, Any], key: str, least: int,
                  fail: Callable[[str, str | None], ParameterError]) -> int | None:
    value = csv.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise fail(f"must be a whole number of at least {least}", f"[csv] {key}")
    return value


def find_mapping(path: str | os.PathLike[str]) -> str | None:
    """The MAP file that applies to raw log *path* when none is given: ``<stem>.map.toml``
    next to it (``exp01.csv.gz`` -> ``exp01.map.toml``), else ``fswlog.map.toml`` in its
    folder, else None."""
    p = os.fspath(path)
    d, name = os.path.split(p)
    stem = log_stem(name) if is_raw_log(name) else name
    for cand in (os.path.join(d, stem + MAP_SUFFIX), os.path.join(d, FOLDER_MAP)):
        if os.path.isfile(cand):
            return cand
    return None


def load_mapping(path: str | os.PathLike[str]) -> Mapping:
    """Read and validate a MAP.toml file.

    Raises
    ------
    ParameterError
        If the file cannot be read, is not UTF-8 TOML, or fails validation.
    """
    p = os.fspath(path)
    data = read_toml_file(p, kind="MAP file", missing="MAP file does not exist",
                          cannot_read="cannot read MAP file", encoding="utf-8-sig")
    return mapping_from_dict(data, path=p)


__all__ = ["Mapping", "load_mapping", "find_mapping", "mapping_from_dict", "normalize_delimiter",
           "is_codec",
           "SECTIONS", "CSV_KEYS", "FILE_KEYS", "TIME_FORMATS", "DELIMITERS", "DECIMALS"]
