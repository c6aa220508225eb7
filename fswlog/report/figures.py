"""The report's figures (``--plot DIR``): one PNG per reported file and the campaign
chart, drawn by :mod:`fswlog.plots` from the series the run kept (``plot=True``)."""

from __future__ import annotations

import os
import re

from .. import plots
from ..errors import FswlogError, ParameterError
from .records import CampaignReport
from .tables import rows


def _safe_name(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._")
    return s or "experiment"


def figure_names(report: CampaignReport) -> list[str]:
    """Deterministic PNG names per reported file: ``<id>.png`` (characters other than
    letters, digits, ``.``, ``_``, ``-`` become ``_``); a repeated id gets ``-2``, ``-3``
    in report order; ``campaign`` is reserved for the campaign chart."""
    used: dict[str, int] = {"campaign": 1}
    out = []
    for f in report.files:
        base = _safe_name(f.id)
        k = used.get(base, 0) + 1
        used[base] = k
        out.append(f"{base}.png" if k == 1 else f"{base}-{k}.png")
    return out


def write_figures(report: CampaignReport, out_dir: str | os.PathLike[str]) -> list[str]:
    """Write one PNG per reported file (needs ``plot=True`` in the run) and, for
    ``rmspe``, ``campaign.png``; creates *out_dir*; overwrites files of the same name.
    Returns the written paths and records them in ``report.figures``.

    Raises
    ------
    FswlogError
        If matplotlib is not installed.
    """
    plots.require_matplotlib()
    d = os.fspath(out_dir)
    try:
        os.makedirs(d, exist_ok=True)
    except OSError as err:
        raise FswlogError(f"cannot create the figure folder: {err.strerror or err}",
                          path=d) from err
    written = []
    for f, name in zip(report.files, figure_names(report), strict=True):
        if f.series is None:
            raise ParameterError("the report was run without plot=True: no time series "
                                 "kept for figures")
        p = os.path.join(d, name)
        plots.plot_experiment(f.series, p)
        written.append(p)
    if report.kind == "rmspe" and report.files:
        p = os.path.join(d, "campaign.png")
        w = report.options.window
        text = "weld phase" if w is None else "window " + ":".join(
            "" if x is None else f"{x:g}" for x in w) + " s"
        plots.plot_campaign(rows(report), p, kelvin=report.options.kelvin, window_text=text)
        written.append(p)
    report.figures = written
    return written


__all__ = ["figure_names", "write_figures"]
