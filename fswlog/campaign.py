"""The whole pipeline over a folder of weld logs: ingest → replay → RMSPE report →
Rerun recording. This is the Quick start's main job (``fswlog campaign``)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

from . import report as report_mod
from . import view as view_mod
from .errors import FswlogError, InputError, OutputExistsError
from .ingest import ingest
from .io import load_mapping
from .io.suffixes import is_mcap, log_stem
from .outputs import atomic_output, check_unique_outputs
from .parallel import map_files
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


def _prepare_safe(src: str, *, out_dir: str, overrides: tuple[str, ...],
                  force: bool, mapping: str | None) -> tuple[str | None, str | None]:
    try:
        return prepare_one(src, out_dir, overrides=overrides, force=force,
                           mapping=mapping), None
    except FswlogError as err:
        return None, str(err)


def _outcome_text(src: str, outcome: tuple[str | None, str | None]) -> str:
    what = "ingested + replayed" if outcome[0] is not None else "failed:"
    return f"{what} {os.path.basename(src)}"


def run(folder: str, out_dir: str, *, overrides: tuple[str, ...] = (), force: bool = False,
        view: bool = True, progress: Callable[[str], None] | None = None,
        jobs: int | None = 0, mapping: str | None = None) -> CampaignResult:
    """Run the pipeline over every weld log of *folder* (see
    :func:`fswlog.report.folder_scan`; the files it skips are named through *progress*)
    and write into *out_dir*: ``<stem>.mcap``, ``<stem>.replay.mcap``, ``rmspe.json``,
    ``rmspe.md``, ``rmspe.csv`` and ``campaign.rrd``. Raw logs are read with the MAP file
    *mapping*, else each one's :func:`~fswlog.io.mapping.find_mapping`."""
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
    os.makedirs(out_dir, exist_ok=True)  # only once the run can start
    res = CampaignResult(out_dir=out_dir)
    prepared = map_files(partial(_prepare_safe, out_dir=out_dir, overrides=overrides,
                                 force=force, mapping=mapping), sources, jobs,
                         lambda done, total, text: say(f"[{done}/{total}] {text}"),
                         name=_outcome_text)
    for out, err in prepared:
        if out is not None:
            res.replayed.append(out)
        elif err is not None:
            res.errors.append(err)
    if not res.replayed:
        return res
    say("report rmspe …")
    rep = report_mod.rmspe(res.replayed, jobs=jobs)
    res.report = rep
    for fmt, name in zip(("json", "markdown", "csv"), REPORT_FILES, strict=True):
        path = os.path.join(out_dir, name)
        text = report_mod.format_rows(rep, fmt)
        with atomic_output(path, force=force) as f:
            f.write((text if text.endswith("\n") else text + "\n").encode("utf-8"))
        res.outputs.append(path)
    if view:
        say("Rerun recording …")
        rrd = os.path.join(out_dir, RECORDING_FILE)
        view_mod.save(res.replayed, rrd, force=force, jobs=jobs)
        res.outputs.append(rrd)
    return res


def summary_json(res: CampaignResult) -> str:
    """The run as JSON: output folder, replayed files, outputs written, errors."""
    return json.dumps({"out_dir": res.out_dir, "replayed": res.replayed,
                       "outputs": res.outputs, "errors": res.errors}, indent=2)
