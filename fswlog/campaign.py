"""The whole pipeline over a folder of weld logs: ingest → replay → RMSPE report →
Rerun recording. This is the Quick start's main job (``fswlog campaign``)."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING

from . import report as report_mod
from . import view as view_mod
from .errors import FswlogError, InputError, OutputExistsError
from .ingest import ingest
from .io.suffixes import is_mcap, log_stem
from .outputs import atomic_output, atomic_path
from .parallel import Jobs, map_files, open_workers
from .replay import replay_file

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr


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
                force: bool = False) -> str:
    """Ingest (raw logs) and replay one weld into *out_dir* (streaming, see
    :func:`fswlog.replay.replay_file`); returns the replay file."""
    stem = log_stem(src)
    if is_mcap(src):
        mcap_in = src
    else:
        mcap_in = os.path.join(out_dir, stem + ".mcap")
        ingest(src, mcap_in, force=force)
    out = os.path.join(out_dir, stem + ".replay.mcap")
    replay_file(mcap_in, out, overrides=overrides, force=force)
    return out


@dataclass(frozen=True, slots=True)
class _Weld:
    """One weld's outcome of the first stage (from a worker): the replay file or the
    error, and the weld prepared for the recording (with a view)."""

    replay: str | None = None
    error: str | None = None
    prepared: view_mod.PreparedLog | None = None


def _prepare_safe(src: str, *, out_dir: str, overrides: tuple[str, ...], force: bool,
                  view: bool) -> _Weld:
    """:func:`prepare_one`, then (with *view*) :func:`fswlog.view.prepare_file` of the
    replay, on the worker; fswlog's errors of the replay are returned, not raised."""
    try:
        out = prepare_one(src, out_dir, overrides=overrides, force=force)
    except FswlogError as err:
        return _Weld(error=str(err))
    return _Weld(out, prepared=view_mod.prepare_file(out) if view else None)


def _outcome_text(src: str, outcome: _Weld) -> str:
    what = "ingested + replayed" if outcome.replay is not None else "failed:"
    return f"{what} {os.path.basename(src)}"


def warm_up() -> None:
    """Load the compiled replay kernel (from numba's cache) in this process, so worker
    processes forked from it start with it (see :class:`fswlog.parallel.LocalWorkers`)."""
    import numpy as np

    from .engine import ReplayInputs
    from .engine import run as run_engine
    from .params import Experiment

    z = np.zeros(2)
    run_engine(ReplayInputs(z, z, z), Experiment(), 1e-3)


def run(folder: str, out_dir: str, *, overrides: tuple[str, ...] = (), force: bool = False,
        view: bool = True, progress: Callable[[str], None] | None = None,
        jobs: Jobs = 0, scheduler: str | None = None) -> CampaignResult:
    """Run the pipeline over every weld log of *folder* (see
    :func:`fswlog.report.folder_logs`) and write into *out_dir*: ``<stem>.mcap``,
    ``<stem>.replay.mcap``, ``rmspe.json``, ``rmspe.md``, ``rmspe.csv`` and
    ``campaign.rrd``.

    Every stage runs its files on the same workers: *jobs* (a count, 0 = one per core, or
    a running :class:`fswlog.parallel.Workers`), or the Dask cluster at *scheduler*. The
    workers are started once for the whole run; the outputs are the same bytes either
    way."""
    if not os.path.isdir(folder):
        raise InputError("is not a folder of weld logs", path=folder)
    sources = report_mod.folder_logs(folder)
    if not sources:
        raise InputError("holds no weld logs (.csv, .csv.gz, .parquet, .mat, .mf4, .mcap)",
                         path=folder)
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
            return _stages(sources, out_dir, overrides, force, view, progress, workers)
    return _stages(sources, out_dir, overrides, force, view, progress, jobs)


def _stages(sources: list[str], out_dir: str, overrides: tuple[str, ...], force: bool,
            view: bool, progress: Callable[[str], None] | None,
            workers: Jobs) -> CampaignResult:
    os.makedirs(out_dir, exist_ok=True)  # only once the run can start
    res = CampaignResult(out_dir=out_dir)
    say = progress or (lambda _msg: None)
    with contextlib.ExitStack() as stack:
        rec = _Recording(os.path.join(out_dir, RECORDING_FILE), stack, force=force)

        def replayed(_src: str, outcome: _Weld) -> None:
            if outcome.replay is not None:
                res.replayed.append(outcome.replay)
                if outcome.prepared is not None:
                    rec.add(outcome.prepared)
            elif outcome.error is not None:
                res.errors.append(outcome.error)

        map_files(partial(_prepare_safe, out_dir=out_dir, overrides=overrides, force=force,
                          view=view),
                  sources, workers, lambda done, total, text: say(f"[{done}/{total}] {text}"),
                  name=_outcome_text, on_result=replayed)
        if not res.replayed:
            return res
        say("report rmspe …")
        rep = report_mod.rmspe(res.replayed, jobs=workers)
        res.report = rep
        for fmt, name in zip(("json", "markdown", "csv"), REPORT_FILES, strict=True):
            path = os.path.join(out_dir, name)
            text = report_mod.format_rows(rep, fmt)
            with atomic_output(path, force=force) as f:
                f.write((text if text.endswith("\n") else text + "\n").encode("utf-8"))
            res.outputs.append(path)
        if view:
            say("Rerun recording …")
            res.outputs.append(rec.finish())
    return res


class _Recording:
    """``campaign.rrd``, built while the welds are replayed: each weld, prepared on its
    worker (:func:`fswlog.view.prepare_file`), is logged as soon as it and the welds
    before it are done (input order), into a stream whose file sink is attached first,
    so Rerun encodes and writes it while the workers go on; the blueprint comes last
    (:func:`fswlog.view.blueprint`). The same recording as :func:`fswlog.view.save` of
    the replayed files. The file is a temporary one until :meth:`finish` (atomic)."""

    def __init__(self, path: str, stack: contextlib.ExitStack, *, force: bool) -> None:
        self.path, self._stack, self._force = path, stack, force
        self._rec: rr.RecordingStream | None = None
        self._tmp = ""
        self.prepared: list[view_mod.PreparedLog] = []

    def add(self, p: view_mod.PreparedLog) -> None:
        import rerun as rr

        roots = {q.root for q in self.prepared}
        root, k = p.root, 2
        while root in roots:  # experiments of the same root: _2, _3 ... as view.save
            root, k = f"{p.root}_{k}", k + 1
        p = p if root == p.root else dataclasses.replace(p, root=root)
        if self._rec is None:
            self._tmp = self._stack.enter_context(atomic_path(self.path, force=self._force))
            self._rec = rr.RecordingStream(view_mod.APPLICATION_ID)
            self._rec.set_log_time_enabled(False)
            self._rec.save(self._tmp)
        view_mod.log_prepared(self._rec, p)
        self.prepared.append(p)

    def finish(self) -> str:
        """Name the recording, send the blueprint, close the file; returns its path."""
        if self._rec is None:
            raise InputError("no weld log to show")
        self._rec.send_recording_name("fswlog view: " + ", ".join(p.title
                                                                 for p in self.prepared))
        self._rec.send_blueprint(view_mod.blueprint(self.prepared), make_active=True,
                                 make_default=True)
        self._rec.flush()
        self._rec.disconnect()
        if not os.path.exists(self._tmp):
            raise FswlogError("Rerun wrote nothing: logging is disabled (environment "
                              "variable RERUN=off?)", path=self.path)
        return self.path


def summary_json(res: CampaignResult) -> str:
    """The run as JSON: output folder, replayed files, outputs written, errors."""
    return json.dumps({"out_dir": res.out_dir, "replayed": res.replayed,
                       "outputs": res.outputs, "errors": res.errors}, indent=2)
