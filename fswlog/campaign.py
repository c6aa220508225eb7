"""The whole pipeline over a folder of weld logs: ingest → replay → RMSPE report →
Rerun recording. This is the Quick start's main job (``fswlog campaign``)."""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

from . import report as report_mod
from . import view as view_mod
from .dataset import WeldLog, load
from .errors import FswlogError, InputError, OutputExistsError
from .ingest import ingest
from .io import load_mapping
from .io.suffixes import is_mcap, log_stem
from .outputs import atomic_output, check_unique_outputs
from .parallel import Jobs, map_files, open_workers
from .replay import replay_file


@dataclass
class CampaignResult:
    """What a campaign run wrote and found."""

    out_dir: str
    replayed: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    report: report_mod.CampaignReport | None = None
    outputs: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors and (self.report is None or self.report.ok)


def outputs_of(src: str, out_dir: str) -> list[str]:
    """The files :func:`prepare_one` writes for *src*: ``<stem>.mcap`` (raw logs only)
    and ``<stem>.replay.mcap``."""
    stem = log_stem(src)
    out = [] if is_mcap(src) else [os.path.join(out_dir, stem + ".mcap")]
    return out + [os.path.join(out_dir, stem + ".replay.mcap")]


REPORT_FILES = ("rmspe.json", "rmspe.md", "rmspe.csv")
RECORDING_FILE = "campaign.rrd"


def prepare_one(src: str, out_dir: str, *, overrides: tuple[str, ...] = (),
                force: bool = False, mapping: str | None = None) -> str:
    """Ingest (raw logs, with the MAP file *mapping*, default
    :func:`~fswlog.io.mapping.find_mapping`) and replay one weld into *out_dir*
    (streaming, see :func:`fswlog.replay.replay_file`); returns the replay file."""
    stem = log_stem(src)
    if is_mcap(src):
        mcap_in = src
    else:
        mcap_in = os.path.join(out_dir, stem + ".mcap")
        ingest(src, mcap_in, mapping=mapping, force=force)
    out = os.path.join(out_dir, stem + ".replay.mcap")
    replay_file(mcap_in, out, overrides=overrides, force=force)
    return out


#: The campaign's report: RMSPE of every weld, no window, no overrides (the stored replay).
REPORT_OPTIONS = report_mod.ReportOptions("rmspe")

_FileResult = report_mod.FileReport | report_mod.FileError | report_mod.Skipped


@dataclass(frozen=True, slots=True)
class _Weld:
    """One weld's outcome (from a worker): the replay file or the error, its report row
    (:func:`fswlog.report.report_file`) and the weld prepared for the recording (with a
    view)."""

    replay: str | None = None
    error: str | None = None
    report: _FileResult | None = None
    prepared: view_mod.PreparedLog | None = None


def _quiet_load(path: str) -> WeldLog | None:
    """*path* loaded in full, or None if loading it warned (the warnings are repeated):
    then the report reads the file itself, so that they become its notes as in a report
    run."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = load(path)
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return None if caught else log


def _prepare_safe(src: str, *, out_dir: str, overrides: tuple[str, ...], force: bool,
                  view: bool, mapping: str | None = None) -> _Weld:
    """:func:`prepare_one`, then on the same worker the weld's report row and (with
    *view*) :func:`fswlog.view.prepare` for the recording, both from one load of the
    replay file; fswlog's errors of the replay are returned, not raised."""
    try:
        out = prepare_one(src, out_dir, overrides=overrides, force=force, mapping=mapping)
    except FswlogError as err:
        return _Weld(error=str(err))
    if not view:  # the report alone reads only the columns it needs
        return _Weld(out, report=report_mod.report_file(out, REPORT_OPTIONS))
    try:
        log = _quiet_load(out)
    except FswlogError:  # the report reads it again and says what is wrong, its own way
        return _Weld(out, report=report_mod.report_file(out, REPORT_OPTIONS))
    row = report_mod.report_file(out, REPORT_OPTIONS, log=log)
    return _Weld(out, report=row,
                 prepared=view_mod.prepare(log if log is not None else load(out)))


def _outcome_text(src: str, outcome: _Weld) -> str:
    what = "ingested + replayed" if outcome.replay is not None else "failed:"
    return f"{what} {os.path.basename(src)}"


def warm_up() -> None:
    """Load in this process what every weld needs, so worker processes forked from it
    start with it instead of each loading it again (see
    :class:`fswlog.parallel.LocalWorkers`): the compiled replay kernel (from numba's
    cache) and the MCAP schema's protobuf descriptors."""
    import numpy as np

    from .engine import ReplayInputs
    from .engine import run as run_engine
    from .params import Experiment
    from .schema import file_descriptor_set

    z = np.zeros(2)
    run_engine(ReplayInputs(z, z, z), Experiment(), 1e-3)
    file_descriptor_set()


def run(folder: str, out_dir: str, *, overrides: tuple[str, ...] = (), force: bool = False,
        view: bool = True, progress: Callable[[str], None] | None = None,
        jobs: Jobs = 0, scheduler: str | None = None,
        mapping: str | None = None) -> CampaignResult:
    """Run the pipeline over every weld log of *folder* (see
    :func:`fswlog.report.folder_scan`; the files it skips are named through *progress*)
    and write into *out_dir*: ``<stem>.mcap``, ``<stem>.replay.mcap``, ``rmspe.json``,
    ``rmspe.md``, ``rmspe.csv`` and ``campaign.rrd``. Raw logs are read with the MAP file
    *mapping*, else each one's :func:`~fswlog.io.mapping.find_mapping`.

    Every stage runs its files on the same workers: *jobs* (a count, 0 = one per core, or
    a running :class:`fswlog.parallel.Workers`), or the Dask cluster at *scheduler*. The
    workers are started once for the whole run; the outputs are the same bytes either
    way."""
    if not os.path.isdir(folder):
        raise InputError("is not a folder of weld logs", path=folder)
    sources, skipped = report_mod.folder_scan(folder)
    say = progress or (lambda _msg: None)
    for s in skipped:
        say(f"skipped {s.path}: {s.reason}")
    if not sources:
        raise InputError("holds no weld logs (.csv, .csv.gz, .parquet, .mat, .mf4, .mcap)",
                         path=folder)
    check_unique_outputs((s, o) for s in sources for o in outputs_of(s, out_dir))
    if mapping:  # a bad MAP file: one error before any work
        load_mapping(mapping)
    if not force:  # one error before any work, not one per weld after it
        planned = [o for s in sources for o in outputs_of(s, out_dir)]
        planned += [os.path.join(out_dir, n) for n in REPORT_FILES]
        if view:
            planned.append(os.path.join(out_dir, RECORDING_FILE))
        there = [o for o in planned if os.path.exists(o) and o not in sources]
        if there:
            more = f" (and {len(there) - 1} more of an earlier run)" if len(there) > 1 else ""
            raise OutputExistsError(f"exists{more}; use --force to overwrite", path=there[0])
    if isinstance(jobs, int) or jobs is None or scheduler:
        count = jobs if isinstance(jobs, int) else 0
        with open_workers(count, scheduler=scheduler, warm=warm_up) as workers:
            return _stages(sources, out_dir, overrides, force, view, progress, workers,
                           mapping)
    return _stages(sources, out_dir, overrides, force, view, progress, jobs, mapping)


def _stages(sources: list[str], out_dir: str, overrides: tuple[str, ...], force: bool,
            view: bool, progress: Callable[[str], None] | None,
            workers: Jobs, mapping: str | None = None) -> CampaignResult:
    os.makedirs(out_dir, exist_ok=True)  # only once the run can start
    res = CampaignResult(out_dir=out_dir)
    say = progress or (lambda _msg: None)
    rrd = os.path.join(out_dir, RECORDING_FILE)
    with contextlib.ExitStack() as stack:
        # the recording is written while the welds are replayed (each prepared on its
        # worker, logged in input order); its name and blueprint come when it closes
        rec = stack.enter_context(view_mod.RrdStream(rrd, force=force)) if view else None

        rows: list[_FileResult] = []

        def replayed(_src: str, outcome: _Weld) -> None:
            if outcome.replay is not None:
                res.replayed.append(outcome.replay)
                if outcome.report is not None:
                    rows.append(outcome.report)
                if rec is not None and outcome.prepared is not None:
                    rec.add(outcome.prepared)
            elif outcome.error is not None:
                res.errors.append(outcome.error)

        map_files(partial(_prepare_safe, out_dir=out_dir, overrides=overrides, force=force,
                          view=view, mapping=mapping),
                  sources, workers, lambda done, total, text: say(f"[{done}/{total}] {text}"),
                  name=_outcome_text, on_result=replayed)
        if not res.replayed:
            return res
        say("report rmspe …")  # every row was computed on the worker of its weld
        rep = report_mod.assemble(report_mod.CampaignReport(kind="rmspe",
                                                            options=REPORT_OPTIONS), rows)
        res.report = rep
        for fmt, name in zip(("json", "markdown", "csv"), REPORT_FILES, strict=True):
            path = os.path.join(out_dir, name)
            text = report_mod.format_rows(rep, fmt)
            with atomic_output(path, force=force) as f:
                f.write((text if text.endswith("\n") else text + "\n").encode("utf-8"))
            res.outputs.append(path)
        if rec is not None:
            say("Rerun recording …")
    if rec is not None:
        res.outputs.append(rrd)
    return res


def summary_json(res: CampaignResult) -> str:
    """The run as JSON: output folder, replayed files, outputs written, errors."""
    return json.dumps({"out_dir": res.out_dir, "replayed": res.replayed,
                       "outputs": res.outputs, "errors": res.errors}, indent=2)
