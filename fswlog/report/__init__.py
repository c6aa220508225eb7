"""Reports over weld logs: how good is the soft sensor, how well did the controller hold
temperature (``fswlog report rmspe | steps | control``).

The package is split by concern:

- :mod:`~fswlog.report.records` — options, sources and the typed per-file results;
- :mod:`~fswlog.report.collect` — ``--window`` / ``--set`` checks, folders expanded into
  weld logs, the run over all files (:func:`fswlog.parallel.map_files`);
- :mod:`~fswlog.report.compute` — one file: loaded, replayed if needed, its weld phase
  found (:mod:`fswlog.analysis`), every number from :mod:`fswlog.stats`;
- :mod:`~fswlog.report.tables` — rows, the JSON document and the text formats;
- :mod:`~fswlog.report.figures` — the PNGs (:mod:`fswlog.plots`).

Library API::

    rep = rmspe(paths, window=None, overrides=(), kelvin=False)   -> CampaignReport
    rep = steps(paths, window=None, overrides=())                 -> CampaignReport
    rep = control(paths, window=None, overrides=(), settle_s=10)  -> CampaignReport
    rows(rep)                  -> list of flat dicts (unit-suffixed keys)
    format_rows(rep, "table")  -> str   ("table", "csv", "json", "markdown")
    write_figures(rep, "figs") -> list of written PNG paths
"""

from __future__ import annotations

from ..analysis import ReplayInfo
from ..parallel import Progress
from ..plots import PlotSeries
from .collect import (
    assemble,
    check_overrides,
    collect,
    collect_paths,
    control,
    folder_logs,
    folder_scan,
    own_output,
    parse_window,
    rmspe,
    run,
    steps,
)
from .compute import (
    DROPOUT_FACTOR,
    Thermocouple,
    report_file,
    resolve_window,
    thermocouple_dropouts,
    thermocouple_samples,
)
from .figures import figure_names, write_figures
from .records import (
    FORMATS,
    KINDS,
    CampaignReport,
    ControlInfo,
    Description,
    FileError,
    FileReport,
    OnResult,
    ReportOptions,
    Skipped,
    Source,
    ThermocoupleStats,
    Window,
)
from .tables import describe_file, format_rows, rows, to_dict

__all__ = [
    "assemble",
    "KINDS",
    "FORMATS",
    "DROPOUT_FACTOR",
    "Window",
    "Progress",
    "OnResult",
    "ReportOptions",
    "Source",
    "FileError",
    "Skipped",
    "PlotSeries",
    "Description",
    "ReplayInfo",
    "ThermocoupleStats",
    "ControlInfo",
    "FileReport",
    "CampaignReport",
    "parse_window",
    "check_overrides",
    "own_output",
    "folder_scan",
    "folder_logs",
    "collect",
    "collect_paths",
    "resolve_window",
    "Thermocouple",
    "thermocouple_samples",
    "thermocouple_dropouts",
    "report_file",
    "run",
    "rmspe",
    "steps",
    "control",
    "rows",
    "to_dict",
    "format_rows",
    "describe_file",
    "figure_names",
    "write_figures",
]
