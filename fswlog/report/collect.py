"""Collecting the files of a report run and running it: ``--window`` and ``--set``
checked once, folders expanded into weld logs, every file reported (on a process pool
with :func:`fswlog.parallel.map_files`) and the results gathered in input order."""

from __future__ import annotations

import gzip
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import fields, replace
from functools import partial

from .. import params as params_mod
from .. import stats
from ..errors import ParameterError
from ..io import load_mapping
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


#: The first header cells of every report table written as CSV (``--format csv``).
REPORT_CSV_HEADER = "row_type,id,path,"


def own_output(path: str | os.PathLike[str]) -> str | None:
    """Why the file *path* is one of fswlog's own outputs and not a weld log, or None:
    a CSV whose header is a report table's (``rmspe.csv`` of ``fswlog campaign``, any
    ``fswlog report --format csv``). Other outputs (``.json``, ``.md``, ``.rrd``) are no
    raw-log endings, and ``.replay.mcap`` files are handled by :func:`folder_scan`."""
    p = os.fspath(path)
    low = os.path.basename(p).lower()
    if not (low.endswith(".csv") or low.endswith(".csv.gz")):
        return None
    try:
        with (gzip.open(p, "rb") if low.endswith(".gz") else open(p, "rb")) as f:
            head = f.readline(len(REPORT_CSV_HEADER) + 3)
    except (OSError, EOFError):
        return None  # reading it fails later, as the weld log's error
    if head.lstrip(b"\xef\xbb\xbf").startswith(REPORT_CSV_HEADER.encode()):
        return "an fswlog report table (header row_type,id,path,…), not a weld log"
    return None


def folder_scan(folder: str | os.PathLike[str]) -> tuple[list[str], list[Skipped]]:
    """The weld logs of one folder (not its subfolders), sorted by file name, and the
    files left out because they are fswlog's own outputs (:func:`own_output`).

    Every ``*.mcap``, plus every raw log (``.csv``, ``.csv.gz``, ``.parquet``, ``.mat``,
    ``.mf4``, ``.tdms``) whose stem has no ``<stem>.mcap`` beside it (the MCAP is taken
    instead). Where ``<stem>.replay.mcap`` (what ``fswlog replay`` / ``campaign`` write)
    stands beside ``<stem>.mcap``, only the replayed file is taken.
    Hidden files (``.name``) and other files (``*.toml`` experiment files, READMEs) are
    left out silently. Extensions are matched case-insensitively.
    """
    d = os.fspath(folder)
    names = sorted(n for n in os.listdir(d)
                   if not n.startswith(".") and os.path.isfile(os.path.join(d, n)))
    lower = {x.lower() for x in names}
    mcaps = {n.lower() for n in names if is_mcap(n)}
    for n in list(mcaps):
        if n.endswith(".replay.mcap"):
            mcaps.add(n[: -len(".replay.mcap")] + ".mcap")
    out: list[str] = []
    skipped: list[Skipped] = []
    for n in names:
        low = n.lower()
        if is_mcap(n):
            if low.endswith(".replay.mcap") or low[:-5] + ".replay.mcap" not in lower:
                out.append(n)
            continue
        stem = folder_raw_stem(n)
        if stem is not None and f"{stem}.mcap".lower() not in mcaps:
            why = own_output(os.path.join(d, n))
            if why is None:
                out.append(n)
            else:
                skipped.append(Skipped(os.path.join(d, n), why))
    return [os.path.join(d, n) for n in out], skipped


def folder_logs(folder: str | os.PathLike[str]) -> list[str]:
    """The weld logs of one folder: :func:`folder_scan` without the skipped files."""
    return folder_scan(folder)[0]


def collect(paths: Iterable[str | os.PathLike[str]]) -> tuple[list[Source], list[FileError],
                                                               list[Skipped]]:
    """Expand PATHS into the files to report, in argument order (a folder yields
    :func:`folder_scan`'s logs, and its skipped outputs); a file reached twice is
    reported once. A folder without weld logs is returned as an error. A named file
    that does not exist is kept: it fails when it is read, as one error among the
    others."""
    sources: list[Source] = []
    errors: list[FileError] = []
    skipped: list[Skipped] = []
    seen: set[str] = set()
    for raw in paths:
        p = os.fspath(raw)
        if os.path.isdir(p):
            found, left_out = folder_scan(p)
            skipped += left_out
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
    return sources, errors, skipped


def collect_paths(paths: Iterable[str | os.PathLike[str]]) -> tuple[list[Source],
                                                                     list[FileError]]:
    """:func:`collect` without the skipped files."""
    sources, errors, _skipped = collect(paths)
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
    if options.mapping:  # a bad MAP file: one error, not one per file
        load_mapping(options.mapping)
    if options.plot:
        require_matplotlib()  # fail before the work, not after it
    sources, errors, skipped = collect(paths)
    out = CampaignReport(kind=options.kind, options=options, errors=list(errors),
                         skipped=list(skipped))
    first: list[FileError | Skipped] = [*skipped, *errors]
    for e in first:
        if on_result is not None:
            on_result(e)
    results = map_files(partial(report_file, options=options), sources, jobs, progress,
                        name=lambda src, _r: src.path,
                        on_result=None if on_result is None else lambda _s, r: on_result(r))
    return assemble(out, results)


def assemble(report: CampaignReport,
             results: Iterable[FileReport | FileError | Skipped]) -> CampaignReport:
    """*report* (its kind and options set; collection errors and skipped files already
    in it) with the per-file *results* of :func:`~fswlog.report.compute.report_file`, in
    input order: files, skipped, errors, the variant labels and (rmspe) the campaign
    summary. :func:`run` ends in it; a caller that reported its files itself (a
    campaign, on the workers that replayed them) calls it too."""
    for r in results:
        if isinstance(r, FileReport):
            report.files.append(r)
        elif isinstance(r, Skipped):
            report.skipped.append(r)
        else:
            report.errors.append(r)
    report.notes += label_variants(report.files)
    if report.kind == "rmspe" and report.files:
        report.summary = stats.campaign_summary([f.error_stats for f in report.files
                                                 if f.error_stats is not None],
                                                labels=[f.id for f in report.files])
    return report


def label_variants(files: Sequence[FileReport]) -> list[str]:
    """Label the files of one weld (the same id) and say that the summary counts it more
    than once.

    Files of one id whose parameters differ (replays with different ``--set`` values)
    get the id plus the differing parameters, ``exp03 [twin.K_i=800]``; files of one id
    with the same parameters keep it. Returns one note per weld reported more than once.
    """
    groups: dict[str, list[FileReport]] = {}
    for f in files:
        groups.setdefault(f.id, []).append(f)
    notes = []
    for wid, group in groups.items():
        if len(group) < 2:
            continue
        keys = sorted({k for f in group for k in f.parameters
                       if any(g.parameters.get(k) != f.parameters.get(k) for g in group)})
        for f in group:
            if keys:
                f.id = f"{wid} [{' '.join(_assignment(k, f.parameters.get(k)) for k in keys)}]"
        what = (f"{len(group)} variants of one weld (differing in {', '.join(keys)})" if keys
                else f"one weld with the same parameters in {len(group)} files "
                     f"({', '.join(os.path.basename(f.path) for f in group)})")
        pooled = " POOLED and MEAN count it" if any(f.kind == "rmspe" for f in group) else ""
        notes.append(f"{wid}: {what};{pooled or ' it is listed'} {len(group)} times")
    return notes


def _assignment(key: str, value: object) -> str:
    """``section.key=value`` as ``--set`` takes it (``unset`` for a missing value)."""
    if value is None:
        return f"{key}=unset"
    return f"{key}={params_mod.toml_literal(value)}"


def rmspe(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), kelvin: bool = False, plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: Jobs = 1, mapping: str | None = None) -> CampaignReport:
    """RMSPE and error statistics of T̂ against the thermocouple, one row per file,
    with the campaign summary (pooled and mean of experiments). Raw logs are read with
    the MAP file *mapping* (default: each log's own, see ``docs/mapping.md``)."""
    return run(paths, ReportOptions("rmspe", window, tuple(overrides), kelvin, plot=plot,
                                    mapping=mapping),
               progress=progress, on_result=on_result, jobs=jobs)


def steps(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: Jobs = 1, mapping: str | None = None) -> CampaignReport:
    """Step responses of T and T̂ to the n_set steps of the step-response welds (raw
    logs read with *mapping*, as in :func:`rmspe`)."""
    return run(paths, ReportOptions("steps", window, tuple(overrides), plot=plot,
                                    mapping=mapping),
               progress=progress, on_result=on_result, jobs=jobs)


def control(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
            overrides: Sequence[str] = (), settle_s: float = 10.0, plot: bool = False,
            progress: Progress | None = None, on_result: OnResult | None = None,
            jobs: Jobs = 1, mapping: str | None = None) -> CampaignReport:
    """Control performance of the closed-loop welds (shadow replays labelled; raw logs
    read with *mapping*, as in :func:`rmspe`)."""
    if not (isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0):
        raise ParameterError(f"settle_s must be a finite number ≥ 0, got {settle_s!r}")
    return run(paths, ReportOptions("control", window, tuple(overrides),
                                    settle_s=float(settle_s), plot=plot,
                                    mapping=mapping),
               progress=progress, on_result=on_result, jobs=jobs)


__all__ = ["parse_window", "check_overrides", "own_output", "label_variants",
           "folder_scan", "folder_logs", "collect", "collect_paths", "run", "rmspe",
           "steps", "control"]
