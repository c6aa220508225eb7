"""Collecting the files of a report run and running it: ``--window`` and ``--set``
checked once, folders expanded into weld logs, every file reported (on a process pool
with :func:`fswlog.parallel.map_files`) and the results gathered in input order."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import fields, replace
from functools import partial

from .. import params as params_mod
from .. import stats
from ..errors import ParameterError
from ..io.suffixes import FOLDER_RAW_SUFFIXES, folder_raw_stem, is_mcap
from ..parallel import Jobs, Progress, map_files
from ..plots import require_matplotlib
from .compute import report_file
from .records import (
    KINDS,
    CampaignReport,
    FileError,
    FileReport,
    OnResult,
    ReportOptions,
    Skipped,
    Source,
    Window,
)

# --- command-line values ---------------------------------------------------------------


def parse_window(text: str) -> Window:
    """Parse ``START:END`` in seconds; either side may be empty (``20:``, ``:80``, ``:``).

    Raises
    ------
    ParameterError
        No single colon, a side that is not a finite number, or END not after START.
    """
    s = str(text).strip()
    if s.count(":") != 1:
        raise ParameterError(f"--window {text!r}: expected START:END in seconds, e.g. "
                             "20:80, 20: or :80")
    a, b = s.split(":")

    def num(part: str, which: str) -> float | None:
        part = part.strip()
        if not part:
            return None
        try:
            v = float(part)
        except ValueError:
            raise ParameterError(f"--window {text!r}: {which} {part!r} is not a number of "
                                 "seconds") from None
        if not math.isfinite(v):
            raise ParameterError(f"--window {text!r}: {which} must be finite")
        return v

    start, end = num(a, "START"), num(b, "END")
    if start is not None and end is not None and not end > start:
        raise ParameterError(f"--window {text!r}: END {end:g} s is not after START "
                             f"{start:g} s")
    return start, end


def check_overrides(overrides: Iterable[str]) -> tuple[str, ...]:
    """Check the syntax and the section/key names of ``--set`` overrides once, before
    any file is read (values are validated against each file's experiment later)."""
    out = tuple(overrides)
    for text in out:
        section, key, _value = params_mod.parse_assignment(text)
        if section == "plant":
            continue
        if section not in params_mod.SECTIONS:
            raise ParameterError(f"--set {text!r}: unknown section {section!r}; known "
                                 f"sections are {', '.join(list(params_mod.SECTIONS))}, plant")
        keys = [f.name for f in fields(params_mod.SECTIONS[section])]
        if key not in keys:
            raise ParameterError(f"--set {text!r}: unknown key {key!r} in [{section}]; "
                                 f"known keys are {', '.join(keys)}")
    return out


# --- collecting files -------------------------------------------------------------------


def folder_logs(folder: str | os.PathLike[str]) -> list[str]:
    """The weld logs of one folder (not its subfolders), sorted by file name.

    Every ``*.mcap``, plus every raw log (``.csv``, ``.csv.gz``, ``.parquet``, ``.mat``,
    ``.mf4``) whose stem has no ``<stem>.mcap`` beside it (the MCAP is taken instead).
    Where ``<stem>.replay.mcap`` (what ``fswlog replay`` / ``campaign`` write) stands
    beside ``<stem>.mcap``, only the replayed file is taken.
    Hidden files (``.name``) and other files (``*.toml`` experiment files, READMEs) are
    left out. Extensions are matched case-insensitively.
    """
    d = os.fspath(folder)
    names = sorted(n for n in os.listdir(d)
                   if not n.startswith(".") and os.path.isfile(os.path.join(d, n)))
    mcaps = {n.lower() for n in names if is_mcap(n)}
    for n in list(mcaps):
        if n.endswith(".replay.mcap"):
            mcaps.add(n[: -len(".replay.mcap")] + ".mcap")
    out = []
    for n in names:
        low = n.lower()
        if is_mcap(n):
            if low.endswith(".replay.mcap") or low[:-5] + ".replay.mcap" not in {
                    m for m in (x.lower() for x in names)}:
                out.append(n)
            continue
        stem = folder_raw_stem(n)
        if stem is not None and f"{stem}.mcap".lower() not in mcaps:
            out.append(n)
    return [os.path.join(d, n) for n in out]


def collect_paths(paths: Iterable[str | os.PathLike[str]]) -> tuple[list[Source],
                                                                     list[FileError]]:
    """Expand PATHS into the files to report, in argument order (a folder yields
    :func:`folder_logs`); a file reached twice is reported once. A folder without weld
    logs is returned as an error. A named file that does not exist is kept: it fails
    when it is read, as one error among the others."""
    sources: list[Source] = []
    errors: list[FileError] = []
    seen: set[str] = set()
    for raw in paths:
        p = os.fspath(raw)
        if os.path.isdir(p):
            found = folder_logs(p)
            if not found:
                errors.append(FileError(p, f"{p}: folder holds no weld logs (*.mcap, "
                                           f"{', '.join('*' + e for e in FOLDER_RAW_SUFFIXES)})"))
            items = [Source(f, explicit=False) for f in found]
        else:
            items = [Source(p, explicit=True)]
        for s in items:
            key = os.path.realpath(s.path)
            if key not in seen:
                seen.add(key)
                sources.append(s)
    return sources, errors


def run(paths: Iterable[str | os.PathLike[str]], options: ReportOptions, *,
        progress: Progress | None = None,
        on_result: OnResult | None = None, jobs: Jobs = 1) -> CampaignReport:
    """Report every file of *paths* (see :func:`collect_paths`) with *options*; a file
    that fails is recorded in ``errors`` and the others are still reported.

    *progress* is called as ``progress(i, n, path)`` as file *i* of *n* finishes (see
    :data:`fswlog.parallel.Progress`; files run on *jobs*: a worker count, 0 = one per
    core, or a running :class:`fswlog.parallel.Workers` such as a Dask cluster), and
    *on_result* with each result in input order (first with each collection error).
    Results are in input order whatever *jobs* is.
    """
    if options.kind not in KINDS:
        raise ParameterError(f"unknown report kind {options.kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
    options = replace(options, overrides=check_overrides(options.overrides))
    if options.plot:
        require_matplotlib()  # fail before the work, not after it
    sources, errors = collect_paths(paths)
    out = CampaignReport(kind=options.kind, options=options, errors=list(errors))
    for e in errors:
        if on_result is not None:
            on_result(e)
    results = map_files(partial(report_file, options=options), sources, jobs, progress,
                        name=lambda src, _r: src.path,
                        on_result=None if on_result is None else lambda _s, r: on_result(r))
    for r in results:
        if isinstance(r, FileReport):
            out.files.append(r)
        elif isinstance(r, Skipped):
            out.skipped.append(r)
        else:
            out.errors.append(r)
    if options.kind == "rmspe" and out.files:
        out.summary = stats.campaign_summary([f.error_stats for f in out.files
                                              if f.error_stats is not None],
                                             labels=[f.id for f in out.files])
    return out


def rmspe(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), kelvin: bool = False, plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: Jobs = 1) -> CampaignReport:
    """RMSPE and error statistics of T̂ against the thermocouple, one row per file,
    with the campaign summary (pooled and mean of experiments)."""
    return run(paths, ReportOptions("rmspe", window, tuple(overrides), kelvin, plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


def steps(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: Jobs = 1) -> CampaignReport:
    """Step responses of T and T̂ to the n_set steps of the step-response welds."""
    return run(paths, ReportOptions("steps", window, tuple(overrides), plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


def control(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
            overrides: Sequence[str] = (), settle_s: float = 10.0, plot: bool = False,
            progress: Progress | None = None, on_result: OnResult | None = None,
            jobs: Jobs = 1) -> CampaignReport:
    """Control performance of the closed-loop welds (shadow replays labelled)."""
    if not (isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0):
        raise ParameterError(f"settle_s must be a finite number ≥ 0, got {settle_s!r}")
    return run(paths, ReportOptions("control", window, tuple(overrides),
                                    settle_s=float(settle_s), plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


__all__ = ["parse_window", "check_overrides", "folder_logs", "collect_paths", "run", "rmspe",
           "steps", "control"]
