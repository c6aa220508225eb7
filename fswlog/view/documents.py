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
    exp = log.experiment or params_mod.Experiment()
    e = exp.experiment
    t = log.time_s
    span = f"{t[0]:g}–{t[-1]:g} s" if log.n_rows else "empty"
    rep = "none" if source == "none" else REPLAY_TEXT[source]
    if mode:
        rep += f", controller mode {mode}"
        if mode == "shadow":
            rep += " (shadow: what the controller would have commanded, not applied)"
    rows: list[tuple[str, object]] = [
        ("file", os.path.basename(log.path) if log.path else "–"),
        ("experiment", e.id or root),
        ("alloy", e.alloy), ("joint type", e.joint_type),
        ("welding speed [mm/min]", e.welding_speed_mm_min),
        ("axial force [N]", e.axial_force_n),
        ("sample period [s]", e.sample_period_s or "median step"),
        ("rows", f"{log.n_rows} ({span})"),
        ("multi-rate signals", ", ".join(f"{k} ({len(v[0])} samples)"
                                         for k, v in log.sparse.items()) or "–"),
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
    for name, record in sorted(log.metadata.items()):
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
