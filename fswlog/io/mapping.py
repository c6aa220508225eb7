"""MAP.toml: how the columns of a foreign log map onto the canonical signals.

A mapping file is needed only for logs whose headers are not canonical names::

    # MAP.toml for the German export of the test rig
    [columns]                      # canonical name = "source header"
    time_s = "Zeit [s]"
    axial_force_n = "Kraft [kN]"   # the unit in the header is converted (kN -> N)
    temperature_c = "Temperatur"

    [units]                        # optional: canonical name = "unit of the source column"
    temperature_c = "K"            # overrides whatever the header says

    [csv]                          # optional: the CSV dialect, instead of detecting it
    delimiter = ";"
    decimal = ","

A source header is matched exactly after stripping whitespace (and a UTF-8 byte-order
mark): either the whole header (``"Kraft [kN]"``) or its name without the unit
annotation (``"Kraft"``). Every key is checked when the file is loaded: an unknown
section, key or canonical name, a unit that does not fit the signal's quantity, or a
source header claimed twice raises :class:`~fswlog.errors.ParameterError` naming the
file and the key. Whether each source header exists is checked when a log is read
(:func:`fswlog.io.read_table`), as an :class:`~fswlog.errors.InputError` naming
the MAP file and the key.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, ParameterError
from ..params import read_toml_file
from ..signals import LOG_BY_NAME
from ..units import conversion

#: Sections a MAP file may have.
SECTIONS: tuple[str, ...] = ("columns", "units", "csv")
#: Keys of the ``[csv]`` section.
CSV_KEYS: tuple[str, ...] = ("delimiter", "decimal")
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
        Canonical name -> source header.
    units
        Canonical name -> unit of the source column (overrides the header's unit).
    delimiter, decimal
        CSV dialect, ``None`` to detect it.
    path
        The MAP file, named in errors; ``None`` for a mapping built in code.
    """

    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    delimiter: str | None = None
    decimal: str | None = None
    path: str | None = None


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

    columns: dict[str, str] = {}
    claimed: dict[str, str] = {}
    for name, source in data.get("columns", {}).items():
        where = f"[columns] {name}"
        if name not in LOG_BY_NAME:
            raise fail(f"unknown canonical signal{_suggest(name, LOG_BY_NAME)}", where)
        if not isinstance(source, str) or not source.strip():
            raise fail('must be the source header as a non-empty string, e.g. "Kraft [kN]"',
                       where)
        key = source.replace("\ufeff", "").strip()
        if key in claimed:
            raise fail(f"source header {key!r} is already mapped to {claimed[key]}", where)
        claimed[key] = name
        columns[name] = key

    units: dict[str, str] = {}
    for name, unit in data.get("units", {}).items():
        where = f"[units] {name}"
        if name not in LOG_BY_NAME:
            raise fail(f"unknown canonical signal{_suggest(name, LOG_BY_NAME)}", where)
        if not isinstance(unit, str):
            raise fail('must be a unit string, e.g. "kN"', where)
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

    return Mapping(columns=columns, units=units, delimiter=delimiter, decimal=decimal, path=p)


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


__all__ = ["Mapping", "load_mapping", "mapping_from_dict", "normalize_delimiter", "SECTIONS",
           "DELIMITERS", "DECIMALS"]
