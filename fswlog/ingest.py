"""Ingest: a raw weld log (CSV, Parquet, MAT, MF4) into an fswlog MCAP file."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from . import params as params_mod
from .dataset import WeldLog, check_not_input, file_digest, from_raw, sidecar_toml, write_mcap
from .io import load_mapping, read_table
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
           overrides: list[str] | tuple[str, ...] = (), attach_source: bool = False,
           force: bool = False) -> IngestResult:
    """Read *raw_path* and write it to *output* as MCAP.

    The experiment file is *meta*, else ``<stem>.toml`` next to the raw file, else the
    defaults. Parameters and provenance (source name, size, SHA-256, fswlog version)
    travel as metadata records; *attach_source* stores the raw file as an attachment.
    """
    check_not_input(output, [raw_path])
    exp_file = meta or sidecar_toml(raw_path)
    exp = params_mod.load(exp_file) if exp_file else params_mod.Experiment()
    if overrides:
        exp = params_mod.with_overrides(exp, list(overrides))
    mp = load_mapping(mapping) if mapping else None
    dig: tuple[str, int] | None
    with ThreadPoolExecutor(1) as pool:  # hash the source while it is parsed
        digest = pool.submit(file_digest, raw_path)
        raw = read_table(raw_path, mapping=mp, delimiter=delimiter, decimal=decimal)
        try:
            dig = digest.result()
        except OSError:
            dig = None  # read_table already read it: a race with the file changing
    log = from_raw(raw, exp, digest=dig, mapping_file=mapping, experiment_file=exp_file)
    attachments = []
    if attach_source:
        with open(raw_path, "rb") as f:
            attachments.append((os.path.basename(raw_path), f.read(), "application/octet-stream"))
    with atomic_output(output, force=force) as f:
        write_mcap(log, f, attachments=attachments)
    return IngestResult(output=output, log=log, experiment_file=exp_file, notes=list(raw.notes))
