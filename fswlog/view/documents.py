"""The two markdown documents of an experiment: ``info`` (the file, the experiment, where
the replay came from, the phases, the metadata records) and ``parameters`` (every
experiment-file value)."""

from __future__ import annotations

import os
from collections.abc import Sequence

from .. import params as params_mod
from ..dataset import WeldLog
from ..phases import Phases
from .compare import Variant
from .records import REPLAY_TEXT, ReplaySource


def md_cell(value: object) -> str:
    """*value* as one markdown table cell: ``–`` for None, floats by ``:g``, lists and
    tuples in brackets, ``|`` escaped and line breaks as spaces."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(md_cell(x) for x in value) + "]"
    return str(value).replace("|", "\\|").replace("\n", " ")


def info_markdown(log: WeldLog, root: str, *, source: ReplaySource, mode: str | None,
                  notes: Sequence[str], phases: Phases | None, variants: Sequence[Variant],
                  overrides: Sequence[str]) -> str:
    """The ``info`` document of *log*, shown under experiment *root*.

    *source* and *mode* say where the replay outputs came from, *notes* what the
    preparation fell back to, *phases* the detected weld phases (None: not found).
    """
    t = log.time_s
    return info_markdown_of(
        log.path, log.experiment, root, n_rows=log.n_rows,
        span_s=(float(t[0]), float(t[-1])) if log.n_rows else None,
        sparse_counts={k: len(v[0]) for k, v in log.sparse.items()},
        metadata=log.metadata, source=source, mode=mode, notes=notes, phases=phases,
        variants=variants, overrides=overrides)


def info_markdown_of(path: str | None, experiment: params_mod.Experiment | None, root: str,
                     *, n_rows: int, span_s: tuple[float, float] | None,
                     sparse_counts: dict[str, int], metadata: dict[str, dict[str, str]],
                     source: ReplaySource, mode: str | None, notes: Sequence[str],
                     phases: Phases | None, variants: Sequence[Variant],
                     overrides: Sequence[str]) -> str:
    """:func:`info_markdown` from what a streamed read keeps of a log: its *path*,
    *experiment*, rows, first and last time (*span_s* [s]), the samples of each
    multi-rate signal and the metadata records (parameter records left out)."""
    exp = experiment or params_mod.Experiment()
    e = exp.experiment
    span = f"{span_s[0]:g}–{span_s[1]:g} s" if span_s is not None else "empty"
    rep = "none" if source == "none" else REPLAY_TEXT[source]
    if mode:
        rep += f", controller mode {mode}"
        if mode == "shadow":
            rep += " (shadow: what the controller would have commanded, not applied)"
    rows: list[tuple[str, object]] = [
        ("file", os.path.basename(path) if path else "–"),
        ("experiment", e.id or root),
        ("alloy", e.alloy), ("joint type", e.joint_type),
        ("welding speed [mm/min]", e.welding_speed_mm_min),
        ("axial force [N]", e.axial_force_n),
        ("sample period [s]", e.sample_period_s or "median step"),
        ("rows", f"{n_rows} ({span})"),
        ("multi-rate signals", ", ".join(f"{k} ({n} samples)"
                                         for k, n in sparse_counts.items()) or "–"),
        ("replay", rep),
        ("overrides", " ".join(f"--set {o}" for o in overrides) or "–"),
        ("compared", ", ".join(v.assignment for v in variants) or "–"),
        ("phases", phases.describe() if phases is not None else "not found"),
        ("simulated", "yes" if e.simulated else "no"),
    ]
    lines = [f"# {e.id or root}", "", "| | |", "|---|---|"]
    lines += [f"| {k} | {md_cell(v)} |" for k, v in rows]
    if e.notes:
        lines += ["", "## Notes", "", str(e.notes)]
    if notes:
        lines += ["", "## View notes", ""] + [f"- {n}" for n in notes]
    for name, record in sorted(metadata.items()):
        if name.startswith("_") or not isinstance(record, dict) or not record:
            continue
        lines += ["", f"## {name}", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {md_cell(v)} |" for k, v in sorted(record.items())]
    return "\n".join(lines) + "\n"


def parameters_markdown(exp: params_mod.Experiment, title: str) -> str:
    """The ``parameters`` document: every ``section.key`` of *exp* and its value."""
    lines = [f"# Parameters of {title}", "", "| parameter | value |", "|---|---|"]
    lines += [f"| `{k}` | {md_cell(v)} |" for k, v in params_mod.flat(exp).items()]
    return "\n".join(lines) + "\n"
