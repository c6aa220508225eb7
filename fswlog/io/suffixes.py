"""File-name endings: the one table of what fswlog reads, by format.

Every module that recognises a weld log by its name (the readers' format dispatch,
``campaign``, ``replay``, ``report``, ``view`` and the sidecar-file lookup) uses this
table, so adding a format here adds it everywhere.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

#: Raw-log endings per source format (lower case; ``.gz`` is read transparently).
RAW_SUFFIXES: dict[str, tuple[str, ...]] = {
    "csv": (".csv", ".txt", ".tsv", ".csv.gz", ".txt.gz", ".tsv.gz"),
    "parquet": (".parquet", ".pq"),
    "mat": (".mat",),
    "mf4": (".mf4", ".mdf"),
    "tdms": (".tdms",),
}
#: Raw-log endings a folder of weld logs is searched for (``report``, ``campaign``): not
#: the text endings ``.txt`` / ``.tsv``, which a folder's notes share, nor the rarer
#: aliases ``.pq`` / ``.mdf``; a file named on the command line may have any raw ending.
FOLDER_RAW_SUFFIXES: tuple[str, ...] = (".csv.gz", ".csv", ".parquet", ".mat", ".mf4", ".tdms")
#: Ending of the MAP file that belongs to one raw log (``exp01.csv`` -> ``exp01.map.toml``).
MAP_SUFFIX = ".map.toml"
#: The MAP file that serves every raw log of its folder.
FOLDER_MAP = "fswlog.map.toml"
#: MCAP endings, the replayed one first (it is the longer match).
MCAP_SUFFIXES: tuple[str, ...] = (".replay.mcap", ".mcap")


def _longest_first(suffixes: Iterable[str]) -> tuple[str, ...]:
    return tuple(sorted(suffixes, key=len, reverse=True))


#: Every raw-log ending, longest first (so ``.csv.gz`` wins over ``.gz``-less matches).
ALL_RAW: tuple[str, ...] = _longest_first(s for suf in RAW_SUFFIXES.values() for s in suf)
#: Every ending fswlog reads, longest first.
ALL_LOGS: tuple[str, ...] = _longest_first(ALL_RAW + MCAP_SUFFIXES)


def raw_format(path: str | os.PathLike[str]) -> str | None:
    """The source format (a key of :data:`RAW_SUFFIXES`) of *path* by its name, or
    ``None`` when it is not a raw log fswlog reads."""
    low = os.path.basename(os.fspath(path)).lower()
    for fmt, suffixes in RAW_SUFFIXES.items():
        if low.endswith(suffixes):
            return fmt
    return None


def is_raw_log(path: str | os.PathLike[str]) -> bool:
    """True when *path* names a raw log (CSV, Parquet, MAT, MF4) by its ending."""
    return raw_format(path) is not None


def is_mcap(path: str | os.PathLike[str]) -> bool:
    """True when *path* names an MCAP file by its ending."""
    return os.fspath(path).lower().endswith(".mcap")


def log_suffix(path: str | os.PathLike[str]) -> str:
    """The weld-log ending of *path* as written (``"exp01.CSV.gz"`` → ``".CSV.gz"``);
    for an unknown ending the last extension (``os.path.splitext``)."""
    name = os.path.basename(os.fspath(path))
    low = name.lower()
    for ext in ALL_LOGS:
        if low.endswith(ext):
            return name[len(name) - len(ext):]
    return os.path.splitext(name)[1]


def log_stem(path: str | os.PathLike[str]) -> str:
    """The file name of *path* without its weld-log ending
    (``exp01.csv.gz`` → ``exp01``, ``exp01.replay.mcap`` → ``exp01``)."""
    name = os.path.basename(os.fspath(path))
    suffix = log_suffix(name)
    return name[: len(name) - len(suffix)] if suffix else name


def folder_raw_stem(name: str) -> str | None:
    """The stem of file *name* if it ends in one of :data:`FOLDER_RAW_SUFFIXES` (case
    insensitive; the stem not empty), else None (``"A.CSV.gz"`` → ``"A"``)."""
    low = name.lower()
    for ext in FOLDER_RAW_SUFFIXES:
        if low.endswith(ext) and len(name) > len(ext):
            return name[: -len(ext)]
    return None
