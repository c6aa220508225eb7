"""The report's figures (``--plot DIR --plot-format png,svg,pdf``): one figure per
reported file and, for ``rmspe``, the campaign figure, drawn by :mod:`fswlog.plots` from
the series the run kept (``plot=True``) and the file's statistics."""

from __future__ import annotations

import os
import re
from collections.abc import Sequence

from .. import plots, style
from ..errors import FswlogError, ParameterError
from .records import CampaignReport, FileReport
from .tables import rows


def _safe_name(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._")
    return s or "experiment"


def _stems(report: CampaignReport) -> list[str]:
    used: dict[str, int] = {"campaign": 1}
    out = []
    for f in report.files:
        base = _safe_name(f.id)
        k = used.get(base, 0) + 1
        used[base] = k
        out.append(base if k == 1 else f"{base}-{k}")
    return out


def figure_names(report: CampaignReport, fmt: str = "png") -> list[str]:
    """Deterministic file names per reported file: ``<id>.<fmt>`` (characters other than
    letters, digits, ``.``, ``_``, ``-`` become ``_``); a repeated id gets ``-2``, ``-3``
    in report order; ``campaign`` is reserved for the campaign figure."""
    return [f"{s}.{fmt}" for s in _stems(report)]


def _control_marks(f: FileReport) -> plots.ControlMarks | None:
    if f.control is None:
        return None
    p = f.parameters
    return plots.ControlMarks(control=f.control, n_min_rpm=float(p["controller.n_min_rpm"]),
                              n_max_rpm=float(p["controller.n_max_rpm"]))


def write_figures(report: CampaignReport, out_dir: str | os.PathLike[str],
                  formats: Sequence[str] = ("png",)) -> list[str]:
    """Write one figure per reported file (needs ``plot=True`` in the run) and, for
    ``rmspe``, ``campaign.<format>``, in each of *formats* (``png``, ``svg``, ``pdf``:
    :func:`fswlog.style.save`); creates *out_dir*; overwrites files of the same name.
    ``steps`` figures show each step's steady window and settling times, ``control``
    figures the evaluation window, the deviation band and the saturation intervals.
    Returns the written paths (per figure, in the order of *formats*) and records them
    in ``report.figures``.

    Raises
    ------
    FswlogError
        If matplotlib is not installed or *out_dir* cannot be created.
    ParameterError
        An unknown format, or a run without ``plot=True``.
    """
    fmts = style.parse_formats(formats)
    style.require_matplotlib()
    if any(f.series is None for f in report.files):
        raise ParameterError("the report was run without plot=True: no time series "
                             "kept for figures")
    d = os.fspath(out_dir)
    try:
        os.makedirs(d, exist_ok=True)
    except OSError as err:
        raise FswlogError(f"cannot create the figure folder: {err.strerror or err}",
                          path=d) from err
    written: list[str] = []
    for f, stem in zip(report.files, _stems(report), strict=True):
        assert f.series is not None
        written += plots.plot_experiment(f.series, os.path.join(d, stem),
                                         fmts, steps=f.steps, control=_control_marks(f))
    if report.kind == "rmspe" and report.files:
        w = report.options.window
        text = "weld phase" if w is None else "window " + ":".join(
            "" if x is None else f"{x:g}" for x in w) + " s"
        written += plots.plot_campaign(rows(report), os.path.join(d, "campaign"), fmts,
                                       kelvin=report.options.kelvin, window_text=text)
    report.figures = written
    return written


__all__ = ["figure_names", "write_figures"]
