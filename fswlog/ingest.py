"""Ingest: a raw weld log (CSV, Parquet, MAT, MF4, TDMS), and the other files of the same
weld, into an fswlog MCAP file."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from . import params as params_mod
from .dataset import (
    WRITE_BLOCK_ROWS,
    LogWriter,
    McapLayout,
    WeldLog,
    check_not_input,
    file_digest,
    from_raw,
    plan_layout,
    read_raw,
    sidecar_toml,
    write_mcap,
)
from .io import CsvPlan, load_mapping, plan_table
from .io.mapping import find_mapping
from .outputs import atomic_output


@dataclass(frozen=True)
class LogSummary:
    """What an ingested log holds, for the command line.

    Attributes
    ----------
    n_rows
        Rows on the base clock.
    duration_s
        Last time minus first time [s].
    signals
        The dense signals (``/weld``) after ``time_s``.
    sparse
        Multi-rate signal -> its number of native samples.
    extra
        The unmapped columns kept (numeric, then text).
    """

    n_rows: int
    duration_s: float
    signals: tuple[str, ...]
    sparse: dict[str, int]
    extra: tuple[str, ...]

    @classmethod
    def of_log(cls, log: WeldLog) -> LogSummary:
        dur = float(log.time_s[-1] - log.time_s[0]) if log.n_rows else 0.0
        return cls(log.n_rows, dur, tuple(log.signals),
                   {k: len(t) for k, (t, _v) in log.sparse.items()},
                   (*log.extra, *log.extra_text))

    @classmethod
    def of_plan(cls, plan: CsvPlan, layout: McapLayout) -> LogSummary:
        return cls(plan.n_rows, float(plan.t_last_s - plan.t_first_s), layout.dense,
                   {k: plan.sparse[k] for k in layout.sparse},
                   (*layout.extra, *layout.extra_text))


@dataclass(frozen=True)
class IngestResult:
    """What ``ingest`` wrote.

    Attributes
    ----------
    output
        The MCAP file.
    log
        What the log holds (rows, channels).
    experiment_file
        The experiment file used, or None for the defaults.
    notes
        The reader's notes (conversions, comments, dialect).
    streamed
        True if the log was read in blocks (bounded memory), False if read whole.
    """

    output: str
    log: LogSummary
    experiment_file: str | None
    notes: list[str] = field(default_factory=list)
    streamed: bool = False

    def summary_lines(self) -> list[str]:
        """What was written, one line per channel group, for the command line."""
        log = self.log
        lines = [f"wrote {self.output}: {log.n_rows} rows over {log.duration_s:.3f} s"]
        lines.append("  /weld: " + ", ".join(["time_s", *log.signals]))
        for name, count in log.sparse.items():
            lines.append(f"  /weld/{name}: {count} native samples (multi-rate; "
                         f"zero-order hold on the base clock)")
        if log.extra:
            lines.append("  /weld/extra (unmapped, kept): " + ", ".join(log.extra))
        lines.append("  parameters: " + (self.experiment_file or "defaults (no experiment file)"))
        lines += [f"  note: {n}" for n in self.notes]
        return lines


def ingest(raw_path: str, output: str, *, meta: str | None = None, mapping: str | None = None,
           delimiter: str | None = None, decimal: str | None = None,
           encoding: str | None = None, add: list[str] | tuple[str, ...] = (),
           offsets_s: dict[str, float] | None = None,
           overrides: list[str] | tuple[str, ...] = (), attach_source: bool = False,
           force: bool = False) -> IngestResult:
    """Read *raw_path* (and the files in *add*, other sensors of the same weld) and write
    it to *output* as MCAP.

    The experiment file is *meta*, else ``<stem>.toml`` next to the raw file, else the
    defaults; the MAP file is *mapping*, else :func:`~fswlog.io.mapping.find_mapping`.
    Added files are merged as multi-rate signals (:func:`~fswlog.dataset.read_raw`,
    *offsets_s* by file name). Parameters and provenance (source name, size, SHA-256,
    fswlog version) travel as metadata records; *attach_source* stores the raw file as an
    attachment.
    """
    exp_file = meta or sidecar_toml(raw_path)
    map_file = mapping or find_mapping(raw_path)
    check_not_input(output, [raw_path, *add, exp_file, map_file])
    exp = params_mod.load(exp_file) if exp_file else params_mod.Experiment()
    if overrides:
        exp = params_mod.with_overrides(exp, list(overrides))
    mp = load_mapping(map_file) if map_file else None
    attachments = []
    if attach_source:
        with open(raw_path, "rb") as f:
            attachments.append((os.path.basename(raw_path), f.read(), "application/octet-stream"))
    dig: tuple[str, int] | None
    with ThreadPoolExecutor(1) as pool:  # hash the source while it is parsed
        digest = pool.submit(file_digest, raw_path)
        plan = None if add else plan_table(
            raw_path, mapping=mp, delimiter=delimiter, decimal=decimal, encoding=encoding,
            spill_dir=os.path.dirname(os.path.abspath(output)))
        if plan is None:
            raw, added = read_raw(raw_path, mapping=mp, add=add, offsets_s=offsets_s,
                                  delimiter=delimiter, decimal=decimal, encoding=encoding)
        try:
            dig = digest.result()
        except OSError:
            dig = None  # read_table already read it: a race with the file changing
    if plan is not None:
        layout = plan_layout(plan, exp, digest=dig, mapping_file=map_file,
                             experiment_file=exp_file)
        with atomic_output(output, force=force) as f:
            lw = LogWriter(f, layout)
            for b in plan.blocks(WRITE_BLOCK_ROWS):
                lw.write_block(b.time_s, b.signals, sparse=b.sparse, extra=b.extra,
                               extra_text=b.extra_text)
            lw.finish(attachments)
        summary = LogSummary.of_plan(plan, layout)
        notes = list(plan.notes)
    else:
        log = from_raw(raw, exp, digest=dig, mapping_file=map_file, experiment_file=exp_file,
                       added=added)
        with atomic_output(output, force=force) as f:
            write_mcap(log, f, attachments=attachments)
        summary = LogSummary.of_log(log)
        notes = list(raw.notes)
        for a in added:
            notes += [f"{os.path.basename(a.table.path)}: {n}" for n in a.table.notes]
    if map_file and not mapping:
        notes.insert(0, f"mapping from {map_file} (found next to the log)")
    return IngestResult(output=output, log=summary, experiment_file=exp_file, notes=notes,
                        streamed=plan is not None)
