"""Raw weld logs in: :func:`read_table` reads CSV, Parquet, MATLAB ``.mat`` or MF4 into
the one table model, :class:`RawTable`, choosing the reader by the file's ending
(:mod:`fswlog.io.suffixes`).

Modules, in the order a file passes them:

- :mod:`~fswlog.io.suffixes`: the one table of file endings;
- :mod:`~fswlog.io.delimited` (CSV) and :mod:`~fswlog.io.columnar` (Parquet, MAT, MF4):
  the readers, which parse the source columns (:mod:`~fswlog.io.cells` for text cells);
- :mod:`~fswlog.io.mapping`: MAP.toml, for logs whose headers are not canonical names;
- :mod:`~fswlog.io.resolve`: source columns matched to canonical signals, with units;
- :mod:`~fswlog.io.table`: :class:`RawTable` and :func:`assemble`, which converts units,
  folds magnitudes and runs :mod:`~fswlog.io.checks` (clock, flags, plausibility).

Errors are :class:`~fswlog.errors.InputError` naming the file and the place: the 1-based
physical line number for CSV, the 0-based row index for the binary formats.
"""

from __future__ import annotations

import os
import stat

from ..errors import InputError
from ..signals import LOG_BY_NAME, TWIN_REQUIRED
from .cells import BadCell, extra_column, strings_to_float
from .checks import check_time
from .columnar import read_mat, read_mf4, read_parquet, read_tdms
from .delimited import read_csv, sniff_decimal, sniff_delimiter
from .mapping import (
    DECIMALS,
    DELIMITERS,
    Mapping,
    is_codec,
    load_mapping,
    mapping_from_dict,
    normalize_delimiter,
)
from .resolve import Resolution, Resolved, resolve_columns
from .streaming import CsvPlan, plan_csv
from .suffixes import RAW_SUFFIXES, raw_format
from .table import RawTable, assemble


def detect_format(path: str | os.PathLike[str]) -> str:
    """The source format of *path* (a key of
    :data:`~fswlog.io.suffixes.RAW_SUFFIXES`) from its ending (case-insensitive).

    Raises
    ------
    InputError
        For an ending fswlog does not read.
    """
    p = os.fspath(path)
    fmt = raw_format(p)
    if fmt is not None:
        return fmt
    low = os.path.basename(p).lower()
    ext = "".join(s for s in [os.path.splitext(low)[1]] if s) or "(none)"
    known = ", ".join(s for suf in RAW_SUFFIXES.values() for s in suf)
    raise InputError(f"unknown file type {ext} (fswlog reads {known})", path=p)


def check_name(path: str | bytes | os.PathLike[str] | os.PathLike[bytes]) -> str:
    """*path* as text, refusing a file name that is not UTF-8 (MCAP stores names as UTF-8).

    Raises
    ------
    InputError
        Naming the first byte that is not UTF-8.
    """
    raw = os.fsencode(path)
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"the file name is not UTF-8 text (byte 0x{raw[err.start]:02x}): "
                         "rename the file", path=os.fsdecode(raw)) from None
    return os.fsdecode(raw)


def check_file(path: str) -> os.stat_result:
    """Refuse a file name that is not UTF-8, a missing path, a directory, a special file,
    an empty or unreadable file.

    Raises
    ------
    InputError
        Saying which of these it is.
    """
    check_name(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except OSError as err:
        raise InputError(f"cannot access: {err.strerror or err}", path=path) from err
    if stat.S_ISDIR(st.st_mode):
        raise InputError("is a directory, not a data file", path=path)
    if not stat.S_ISREG(st.st_mode):
        raise InputError("is not a regular file", path=path)
    if st.st_size == 0:
        raise InputError("is empty (0 bytes)", path=path)
    try:
        with open(path, "rb"):
            pass
    except PermissionError as err:
        raise InputError("cannot read: permission denied", path=path) from err
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", path=path) from err
    return st


def _checked(path: str | os.PathLike[str], mapping: Mapping | str | os.PathLike[str] | None,
             delimiter: str | None, decimal: str | None, encoding: str | None,
             required: tuple[str, ...]) -> tuple[str, Mapping | None, str | None, str,
                                                 tuple[str, ...]]:
    """The arguments of :func:`read_table` checked: (path, mapping, delimiter, format,
    required signals with ``time_s``)."""
    p = check_name(path)
    for name in required:
        if name not in LOG_BY_NAME:
            raise ValueError(f"required signal {name!r} is not a canonical log signal")
    if delimiter is not None:
        delimiter = normalize_delimiter(delimiter)
    if delimiter is not None and delimiter not in DELIMITERS:
        raise InputError(f"delimiter must be one of {', '.join(map(repr, DELIMITERS))}, "
                         f"not {delimiter!r}", path=p)
    if decimal is not None and decimal not in DECIMALS:
        raise InputError(f"decimal must be '.' or ',', not {decimal!r}", path=p)
    if encoding is not None and not is_codec(encoding):
        raise InputError(f"unknown text encoding {encoding!r} (e.g. utf-8, cp1252, utf-16)",
                         path=p)
    if mapping is not None and not isinstance(mapping, Mapping):
        mapping = load_mapping(mapping)
    if os.path.isdir(p):
        raise InputError("is a directory, not a data file", path=p)
    fmt = detect_format(p)
    check_file(p)
    req = tuple(dict.fromkeys(("time_s", *required)))
    return p, mapping, delimiter, fmt, req


def plan_table(
    path: str | os.PathLike[str],
    *,
    mapping: Mapping | str | os.PathLike[str] | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    encoding: str | None = None,
    required: tuple[str, ...] = TWIN_REQUIRED,
    spill_dir: str | None = None,
) -> CsvPlan | None:
    """A raw log planned for reading in blocks (:func:`~fswlog.io.streaming.plan_csv`,
    bounded memory), or None when it is to be read whole with :func:`read_table` (not a
    CSV log, a small one, or one the streaming reader does not take). The arguments are
    those of :func:`read_table`, checked the same way; *spill_dir* is where pass 1 keeps
    its parsed copy (an anonymous file; default: the system's temporary folder).

    Raises
    ------
    InputError
        As :func:`read_table` for bad arguments or a file that cannot be read.
    """
    p, mp, delimiter, fmt, req = _checked(path, mapping, delimiter, decimal, encoding,
                                          required)
    if fmt != "csv":
        return None
    return plan_csv(p, mapping=mp, delimiter=delimiter, decimal=decimal, encoding=encoding,
                    required=req, spill_dir=spill_dir)


def read_table(
    path: str | os.PathLike[str],
    *,
    mapping: Mapping | str | os.PathLike[str] | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    encoding: str | None = None,
    required: tuple[str, ...] = TWIN_REQUIRED,
    guess_time: bool = False,
) -> RawTable:
    """Read a raw weld log (CSV, Parquet, MATLAB .mat, MF4 or TDMS) into a
    :class:`RawTable`.

    Parameters
    ----------
    path
        The log; its format comes from the extension (``.csv``, ``.txt``, ``.tsv``, any
        of them ``.gz``-compressed, ``.parquet``, ``.mat``, ``.mf4``/``.mdf``).
    mapping
        A :class:`~fswlog.io.mapping.Mapping` (or the path of a MAP.toml) for logs whose
        headers are not canonical names.
    delimiter, decimal
        CSV dialect; overrides the mapping's ``[csv]`` section and detection. The
        delimiter is one of ``,`` ``;`` TAB (also ``"tab"``, ``"\\t"``) ``|``; the decimal
        ``.`` or ``,``. Ignored (with a note) for the binary formats.
    encoding
        CSV text encoding (a Python codec name); overrides ``[csv] encoding`` and
        detection (:func:`~fswlog.io.delimited.decode_text`).
    required
        Canonical signals that must be present; ``time_s`` is always required.
    guess_time
        Take the first column as ``time_s`` when no column is ``time_s`` (CSV, Parquet;
        for previews: :func:`~fswlog.io.preview.inspect_raw`).

    Raises
    ------
    InputError
        If the file cannot be read, a value cannot be parsed, a required signal is
        missing, a unit is unknown or the clock is not strictly increasing.
    ParameterError
        If *mapping* is a path to an invalid MAP file.
    """
    p, mapping, delimiter, fmt, req = _checked(path, mapping, delimiter, decimal, encoding,
                                               required)
    if fmt == "csv":
        return read_csv(p, mapping=mapping, delimiter=delimiter, decimal=decimal,
                        encoding=encoding, required=req, guess_time=guess_time)
    if fmt == "parquet":
        table = read_parquet(p, mapping=mapping, required=req, guess_time=guess_time)
        if delimiter is not None or decimal is not None or encoding is not None:
            table.notes.insert(0, f"delimiter/decimal/encoding options ignored for {fmt}")
        return table
    reader = {"parquet": read_parquet, "mat": read_mat, "mf4": read_mf4,
              "tdms": read_tdms}[fmt]
    table = reader(p, mapping=mapping, required=req)
    if delimiter is not None or decimal is not None or encoding is not None:
        table.notes.insert(0, f"delimiter/decimal/encoding options ignored for {fmt}")
    return table


__all__ = [
    "read_table",
    "plan_table",
    "CsvPlan",
    "detect_format",
    "check_file",
    "RawTable",
    "assemble",
    "Resolution",
    "Resolved",
    "resolve_columns",
    "check_time",
    "BadCell",
    "strings_to_float",
    "extra_column",
    "read_csv",
    "read_parquet",
    "read_mat",
    "read_mf4",
    "read_tdms",
    "sniff_delimiter",
    "sniff_decimal",
    "Mapping",
    "load_mapping",
    "mapping_from_dict",
]
