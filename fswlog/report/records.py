"""The records of a report run: options, sources, per-file results and the run's
result. Every record here is picklable (files are reported on a process pool)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .. import stats
from ..analysis import ReplayInfo
from ..model.stability import LoopGain
from ..phases import Phases
from ..plots import PlotSeries
from ..sampling import Window

#: Report kinds (the subcommands of ``fswlog report``).
KINDS = ("rmspe", "steps", "control")
#: Output formats of :func:`fswlog.report.format_rows`.
FORMATS = ("table", "csv", "json", "markdown")

# --- options, sources and results ------------------------------------------------------


@dataclass(frozen=True)
class ReportOptions:
    """What to report and how; the same for every file of a run (picklable).

    Attributes
    ----------
    kind
        One of :data:`KINDS`.
    window
        ``(start_s, end_s)`` overriding the weld phase; a None side is the log's first /
        last sample. None: the weld phase of each log. [s]
    overrides
        ``section.key=value`` parameter overrides (``--set``).
    kelvin
        ``rmspe``: RMSPE relative to T + 273.15 K instead of T in °C.
    settle_s
        ``control``: time after activation left out of the deviations. [s]
    plot
        Keep the decimated time series of each file for :func:`write_figures`.
    mapping
        MAP file for raw logs (``--map``); None: each log's
        :func:`~fswlog.io.mapping.find_mapping`.
    mode
        ``control``: ``shadow`` replays the controller without applying it also on a
        closed-loop log (n_set and T̂ from the replay); None: the log's
        :func:`~fswlog.replay.controller_mode`.
    """

    kind: str = "rmspe"
    window: Window | None = None
    overrides: tuple[str, ...] = ()
    kelvin: bool = False
    settle_s: float = 10.0
    plot: bool = False
    mapping: str | None = None
    mode: str | None = None


@dataclass(frozen=True)
class Source:
    """One file to report; *explicit* if named on the command line (not found in a
    folder)."""

    path: str
    explicit: bool = True


@dataclass(frozen=True)
class FileError:
    """A file that could not be reported: *message* is one line, naming the file."""

    path: str
    message: str


@dataclass(frozen=True)
class Skipped:
    """A file of a folder that the report does not apply to (e.g. ``control`` on an
    open-loop weld without a controller)."""

    path: str
    reason: str


@dataclass(frozen=True, slots=True)
class Description:
    """The descriptive values of a report row: alloy, welding speed and axial force
    (the experiment file's, else the logged median in the window, with where each came
    from) and the logged n_set range in the window."""

    alloy: str | None
    joint_type: str | None
    simulated: bool | None
    welding_speed_mm_min: float | None
    welding_speed_source: str | None
    axial_force_n: float | None
    axial_force_source: str | None
    n_set_min_rpm: float | None
    n_set_max_rpm: float | None

    def as_dict(self) -> dict[str, Any]:
        """The fields in their order (the JSON document's keys)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True, slots=True)
class ThermocoupleStats:
    """Thermocouple samples and dropouts in the window (data accounting, not a statistic
    of the error; see :func:`fswlog.report.thermocouple_dropouts`)."""

    thermocouple_source: str
    thermocouple_samples_in_window: int
    thermocouple_median_period_s: float
    thermocouple_dropouts: int
    thermocouple_dropout_s: float
    thermocouple_longest_gap_s: float

    def as_dict(self) -> dict[str, Any]:
        """The fields in their order (the JSON document's keys)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True, slots=True)
class ControlInfo:
    """Where a ``control`` report's signals came from.

    ``*_source`` is ``logged``, ``replay`` or (T_set) ``experiment``; ``mode`` the
    controller mode (``closed_loop`` or ``shadow``), ``mode_label`` its table text.
    """

    mode: str
    mode_label: str
    controller_applied: bool
    n_set_source: str
    T_hat_source: str
    active_source: str
    T_set_source: str
    settle_s: float



@dataclass
class FileReport:
    """Everything reported about one file (picklable).

    ``info`` holds the descriptive values of the row; ``replay`` where T̂ came from;
    ``thermocouple`` the native-sample counts and dropouts; ``control_info`` (control)
    where the controller's signals came from. The statistics are the :mod:`fswlog.stats`
    results: ``error_stats`` (rmspe), ``steps`` (steps), ``control`` and
    ``control_T_hat`` (control; the latter with T_corr = 0, i.e. T̂ − T_set).
    ``sample_period_s`` is the log's nominal sample period [s] (the text formats round
    times to it). ``observer`` (rmspe) is the observer's largest loop gain over the window
    and its sub-steps N (spec §9; None if the replay has no sensitivity output).
    """

    kind: str
    path: str
    id: str
    info: Description
    window: tuple[float, float]
    window_source: str
    phases: Phases
    parameters: dict[str, Any]
    replay: ReplayInfo
    thermocouple: ThermocoupleStats
    notes: list[str] = field(default_factory=list)
    error_stats: stats.ErrorStats | None = None
    steps: list[stats.StepStats] = field(default_factory=list)
    control: stats.ControlStats | None = None
    control_T_hat: stats.ControlStats | None = None
    control_info: ControlInfo | None = None
    series: PlotSeries | None = None
    sample_period_s: float = math.nan
    observer: LoopGain | None = None


@dataclass
class CampaignReport:
    """The result of one report run: one :class:`FileReport` per reported file, the
    files that failed and those skipped, (``rmspe``) the campaign summary of
    :func:`fswlog.stats.campaign_summary`, and notes about the run as a whole."""

    kind: str
    options: ReportOptions
    files: list[FileReport] = field(default_factory=list)
    errors: list[FileError] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    figures: list[str] = field(default_factory=list)
    #: Remarks about the run as a whole (e.g. one weld reported in several files).
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True if every file was reported (skipped files do not count as failures)."""
        return not self.errors


#: ``on_result(r)``: called with each file's result (and each collection error) as it is
#: known.
OnResult = Callable[["FileReport | FileError | Skipped"], None]
