"""Regenerate the README's figures from the sample campaign (one per figure kind).

Run from the repository root, with the plot extra installed::

    python docs/figures/make_figures.py

It reports the sample logs as ``fswlog report ... --plot`` does (the logs are replayed on
the fly) and writes ``docs/figures/{rmspe,steps,control,campaign,sweep}.png`` at print
resolution (300 dpi). For the README, each PNG is stored with an adaptive palette of 256
colours (Pillow, which matplotlib installs), which keeps it below 300 KB; the command's
own PNGs are full-colour. The sweep figure is a 3 × 3 grid of the observer gains K_p and
K_i on experiment 5 (``fswlog report rmspe --set twin.K_p=… --set twin.K_i=…`` per
point), drawn with :func:`fswlog.plots.sweep_figure`.
"""

from __future__ import annotations

import os
import sys

import numpy as np
from PIL import Image

from fswlog import plots, report, style

HERE = os.path.dirname(os.path.abspath(__file__))
LOGS = os.path.join(HERE, "..", "..", "sample_logs")


def _log(n: int) -> str:
    return os.path.join(LOGS, f"exp{n:02d}_simulated.csv.gz")


def _store(fig: object, name: str) -> None:
    (path,) = style.save(fig, os.path.join(HERE, name), ["png"])
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)
    print(f"wrote {path}: {os.path.getsize(path) // 1024} KB", file=sys.stderr)


def main() -> None:
    campaign = report.rmspe([LOGS], plot=True, jobs=2)
    first = campaign.files[0]
    assert first.series is not None
    _store(plots.experiment_figure(first.series), "rmspe")
    _store(plots.campaign_figure(report.rows(campaign)), "campaign")

    steps = report.steps([_log(1)], plot=True).files[0]
    assert steps.series is not None
    _store(plots.experiment_figure(steps.series, steps=steps.steps), "steps")

    ctl = report.control([_log(11)], plot=True).files[0]
    assert ctl.series is not None and ctl.control is not None
    marks = plots.ControlMarks(ctl.control, float(ctl.parameters["controller.n_min_rpm"]),
                               float(ctl.parameters["controller.n_max_rpm"]))
    _store(plots.experiment_figure(ctl.series, control=marks), "control")

    k_p, k_i = [0.05, 0.15, 0.45], [300.0, 1000.0, 3000.0]
    grid = np.full((len(k_i), len(k_p)), np.nan)
    for i, ki in enumerate(k_i):
        for j, kp in enumerate(k_p):
            rep = report.rmspe([_log(5)], overrides=(f"twin.K_p={kp}", f"twin.K_i={ki}"))
            if rep.files and rep.files[0].error_stats is not None:
                grid[i, j] = rep.files[0].error_stats.rmspe_percent
    i, j = np.unravel_index(np.nanargmin(grid), grid.shape)
    fig = plots.sweep_figure(None, k_p, grid, y_values=k_i,
                             x_label=style.axis_label("observer gain", "K/(N·m)", "$K_p$"),
                             y_label=style.axis_label("observer gain", "K/(N·m·s)", "$K_i$"),
                             value_label=style.axis_label("RMSPE", "%"),
                             best=(k_p[j], k_i[i]), value_format="{:.2f}",
                             title="RMSPE over the observer gains, experiment 5 (weld "
                                   "phase); framed: the smallest")
    _store(fig, "sweep")


if __name__ == "__main__":
    main()
