"""Ingest: a raw weld log (CSV, Parquet, MAT, MF4, TDMS), and the other files of the same
weld, into an fswlog MCAP file."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from . import params as params_mod
from .dataset import (
    WeldLog,
    check_not_input,
    file_digest,
    from_raw,
    read_raw,
    sidecar_toml,
    write_mcap,
)
from .io import load_mapping
from .io.mapping import find_mapping
from .outputs import atomic_output


@dataclass(frozen=True)
class IngestResult:
    """What ``ingest`` wrote.

    Attributes
    ----------
    output
        The MCAP file.
    log
        The log as written.
    experiment_file
        The experiment file used, or None for the defaults.
    notes
        The reader's notes (conversions, comments, dialect).
    """

    output: str
    log: WeldLog
    experiment_file: str | None
    notes: list[str] = field(default_factory=list)

    def summary_lines(self) -> list[str]:
        """What was written, one line per channel group, for the command line."""
        log = self.log
        dur = float(log.time_s[-1] - log.time_s[0]) if log.n_rows else 0.0
        lines = [f"wrote {self.output}: {log.n_rows} rows over {dur:.3f} s"]
        lines.append("  /weld: " + ", ".join(["time_s", *log.signals]))
        for name, (t, _v) in log.sparse.items():
            lines.append(f"  /weld/{name}: {len(t)} native samples (multi-rate; "
                         f"zero-order hold on the base clock)")
        if log.extra or log.extra_text:
            lines.append("  /weld/extra (unmapped, kept): "
                         + ", ".join([*log.extra, *log.extra_text]))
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
    dig: tuple[str, int] | None
    with ThreadPoolExecutor(1) as pool:  # hash the source while it is parsed
        digest = pool.submit(file_digest, raw_path)
        raw, added = read_raw(raw_path, mapping=mp, add=add, offsets_s=offsets_s,
                              delimiter=delimiter, decimal=decimal, encoding=encoding)
        try:
            dig = digest.result()
        except OSError:
            dig = None  # read_table already read it: a race with the file changing
    log = from_raw(raw, exp, digest=dig, mapping_file=map_file, experiment_file=exp_file,
                   added=added)
    attachments = []
    if attach_source:
        with open(raw_path, "rb") as f:
            attachments.append((os.path.basename(raw_path), f.read(), "application/octet-stream"))
    with atomic_output(output, force=force) as f:
        write_mcap(log, f, attachments=attachments)
    notes = list(raw.notes)
    if map_file and not mapping:
        notes.insert(0, f"mapping from {map_file} (found next to the log)")
    for a in added:
        notes += [f"{os.path.basename(a.table.path)}: {n}" for n in a.table.notes]
    return IngestResult(output=output, log=log, experiment_file=exp_file, notes=notes)
