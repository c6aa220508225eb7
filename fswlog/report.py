"""Reports over weld logs: how good is the soft sensor, how well did the controller hold
temperature (``fswlog report rmspe | steps | control``).

This module collects the files, loads and (if needed) replays them, finds the weld
phase, puts the thermocouple's native samples next to T̂, calls :mod:`fswlog.stats` for
every number and formats the result. It computes no statistic itself: the definitions are
in ``docs/statistics.md``; what this module feeds them is in ``docs/report.md``.

Library API::

    rep = rmspe(paths, window=None, overrides=(), kelvin=False)   -> CampaignReport
    rep = steps(paths, window=None, overrides=())                 -> CampaignReport
    rep = control(paths, window=None, overrides=(), settle_s=10)  -> CampaignReport
    rows(rep)                  -> list of flat dicts (unit-suffixed keys)
    format_rows(rep, "table")  -> str   ("table", "csv", "json", "markdown")
    write_figures(rep, "figs") -> list of written PNG paths

Per-file work is :func:`report_file` (one :class:`Source` and the
:class:`ReportOptions` in, one picklable :class:`FileReport`, :class:`FileError` or
:class:`Skipped` out), so that the files can later be spread over a process pool.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
import os
import re
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from . import __version__, stats
from . import params as params_mod
from .dataset import WeldLog
from .errors import FswlogError, InputError, ParameterError
from .phases import Phases

#: Report kinds (the subcommands of ``fswlog report``).
KINDS = ("rmspe", "steps", "control")
#: Output formats of :func:`format_rows`.
FORMATS = ("table", "csv", "json", "markdown")
#: Raw log extensions a folder is searched for (besides ``*.mcap``).
RAW_EXTENSIONS = (".csv.gz", ".csv", ".parquet", ".mat", ".mf4")
#: A gap between two thermocouple samples longer than this many median periods is a
#: dropout.
DROPOUT_FACTOR = 1.5
#: Most points per line in a per-experiment figure (base-clock signals are decimated).
PLOT_MAX_POINTS = 20000

Window = tuple[float | None, float | None]
Progress = Callable[[int, int, str], None]
OnResult = Callable[[Any], None]

_REPLAY_FLAGS = ("input_held", "step_skipped")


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
    """

    kind: str = "rmspe"
    window: Window | None = None
    overrides: tuple[str, ...] = ()
    kelvin: bool = False
    settle_s: float = 10.0
    plot: bool = False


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


@dataclass(frozen=True)
class PlotSeries:
    """Decimated time series of one file for its figure (see :mod:`fswlog.plots`)."""

    id: str
    kind: str
    time_s: np.ndarray
    T_hat_c: np.ndarray
    T_hat_label: str
    T_time_s: np.ndarray
    T_c: np.ndarray
    error_time_s: np.ndarray
    error_k: np.ndarray
    n_set_rpm: np.ndarray | None
    n_set_label: str
    n_rpm: np.ndarray | None
    T_set_c: np.ndarray | None
    active_spans: tuple[tuple[float, float], ...]
    phases: Phases
    window: tuple[float, float]
    step_times_s: tuple[float, ...] = ()
    subtitle: str = ""


@dataclass
class FileReport:
    """Everything reported about one file (picklable).

    ``info`` holds the descriptive values of the row (alloy, welding speed, axial force,
    n_set range and where each came from); ``replay`` where T̂ came from; ``thermocouple``
    the native-sample counts and dropouts. The statistics are the :mod:`fswlog.stats`
    results: ``error_stats`` (rmspe), ``steps`` (steps), ``control`` and
    ``control_T_hat`` (control; the latter with T_corr = 0, i.e. T̂ − T_set).
    """

    kind: str
    path: str
    id: str
    info: dict[str, Any]
    window: tuple[float, float]
    window_source: str
    phases: Phases
    parameters: dict[str, Any]
    replay: dict[str, Any]
    thermocouple: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    error_stats: stats.ErrorStats | None = None
    steps: list[stats.StepStats] = field(default_factory=list)
    control: stats.ControlStats | None = None
    control_T_hat: stats.ControlStats | None = None
    control_info: dict[str, Any] = field(default_factory=dict)
    series: PlotSeries | None = None


@dataclass
class CampaignReport:
    """The result of one report run: one :class:`FileReport` per reported file, the
    files that failed and those skipped, and (``rmspe``) the campaign summary of
    :func:`fswlog.stats.campaign_summary`."""

    kind: str
    options: ReportOptions
    files: list[FileReport] = field(default_factory=list)
    errors: list[FileError] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    figures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True if every file was reported (skipped files do not count as failures)."""
        return not self.errors


# --- command-line values ---------------------------------------------------------------


def parse_window(text: str) -> Window:
    """Parse ``START:END`` in seconds; either side may be empty (``20:``, ``:80``, ``:``).

    Raises
    ------
    ParameterError
        No single colon, a side that is not a finite number, or END not after START.
    """
    s = str(text).strip()
    if s.count(":") != 1:
        raise ParameterError(f"--window {text!r}: expected START:END in seconds, e.g. "
                             "20:80, 20: or :80")
    a, b = s.split(":")

    def num(part: str, which: str) -> float | None:
        part = part.strip()
        if not part:
            return None
        try:
            v = float(part)
        except ValueError:
            raise ParameterError(f"--window {text!r}: {which} {part!r} is not a number of "
                                 "seconds") from None
        if not math.isfinite(v):
            raise ParameterError(f"--window {text!r}: {which} must be finite")
        return v

    start, end = num(a, "START"), num(b, "END")
    if start is not None and end is not None and not end > start:
        raise ParameterError(f"--window {text!r}: END {end:g} s is not after START "
                             f"{start:g} s")
    return start, end


def check_overrides(overrides: Iterable[str]) -> tuple[str, ...]:
    """Check the syntax and the section/key names of ``--set`` overrides once, before
    any file is read (values are validated against each file's experiment later)."""
    out = tuple(overrides)
    for text in out:
        section, key, _value = params_mod.parse_assignment(text)
        if section == "plant":
            continue
        if section not in params_mod.SECTIONS:
            raise ParameterError(f"--set {text!r}: unknown section {section!r}; known "
                                 f"sections are {', '.join(list(params_mod.SECTIONS))}, plant")
        keys = [f.name for f in fields(params_mod.SECTIONS[section])]
        if key not in keys:
            raise ParameterError(f"--set {text!r}: unknown key {key!r} in [{section}]; "
                                 f"known keys are {', '.join(keys)}")
    return out


# --- collecting files -------------------------------------------------------------------


def _raw_stem(name: str) -> str | None:
    low = name.lower()
    for ext in RAW_EXTENSIONS:
        if low.endswith(ext) and len(name) > len(ext):
            return name[: -len(ext)]
    return None


def folder_logs(folder: str | os.PathLike[str]) -> list[str]:
    """The weld logs of one folder (not its subfolders), sorted by file name.

    Every ``*.mcap``, plus every raw log (``.csv``, ``.csv.gz``, ``.parquet``, ``.mat``,
    ``.mf4``) whose stem has no ``<stem>.mcap`` beside it (the MCAP is taken instead).
    Where ``<stem>.replay.mcap`` (what ``fswlog replay`` / ``campaign`` write) stands
    beside ``<stem>.mcap``, only the replayed file is taken.
    Hidden files (``.name``) and other files (``*.toml`` experiment files, READMEs) are
    left out. Extensions are matched case-insensitively.
    """
    d = os.fspath(folder)
    names = sorted(n for n in os.listdir(d)
                   if not n.startswith(".") and os.path.isfile(os.path.join(d, n)))
    mcaps = {n.lower() for n in names if n.lower().endswith(".mcap")}
    for n in list(mcaps):
        if n.endswith(".replay.mcap"):
            mcaps.add(n[: -len(".replay.mcap")] + ".mcap")
    out = []
    for n in names:
        low = n.lower()
        if low.endswith(".mcap"):
            if low.endswith(".replay.mcap") or low[:-5] + ".replay.mcap" not in {
                    m for m in (x.lower() for x in names)}:
                out.append(n)
            continue
        stem = _raw_stem(n)
        if stem is not None and f"{stem}.mcap".lower() not in mcaps:
            out.append(n)
    return [os.path.join(d, n) for n in out]


def collect_paths(paths: Iterable[str | os.PathLike[str]]) -> tuple[list[Source],
                                                                     list[FileError]]:
    """Expand PATHS into the files to report, in argument order (a folder yields
    :func:`folder_logs`); a file reached twice is reported once. A folder without weld
    logs is returned as an error. A named file that does not exist is kept: it fails
    when it is read, as one error among the others."""
    sources: list[Source] = []
    errors: list[FileError] = []
    seen: set[str] = set()
    for raw in paths:
        p = os.fspath(raw)
        if os.path.isdir(p):
            found = folder_logs(p)
            if not found:
                errors.append(FileError(p, f"{p}: folder holds no weld logs (*.mcap, "
                                           f"{', '.join('*' + e for e in RAW_EXTENSIONS)})"))
            items = [Source(f, explicit=False) for f in found]
        else:
            items = [Source(p, explicit=True)]
        for s in items:
            key = os.path.realpath(s.path)
            if key not in seen:
                seen.add(key)
                sources.append(s)
    return sources, errors


# --- per-file pieces --------------------------------------------------------------------


def find_phases(log: WeldLog) -> Phases:
    """:func:`fswlog.phases.detect_phases` on the log's signals (base clock) and its
    experiment's ``weld_start_s`` / ``weld_end_s``."""
    from .phases import detect_phases

    def sig(name: str) -> np.ndarray | None:
        return log.signal(name)[0] if log.has(name) else None

    info = log.experiment.experiment if log.experiment is not None else None
    return detect_phases(
        log.time_s,
        welding_speed_mm_min=sig("welding_speed_mm_min"),
        tool_position_mm=sig("tool_position_mm"),
        axial_force_n=sig("axial_force_n"),
        spindle_speed_rpm=sig("spindle_speed_rpm"),
        weld_start_s=None if info is None else info.weld_start_s,
        weld_end_s=None if info is None else info.weld_end_s,
    )


def resolve_window(window: Window | None, phases: Phases, time_s: np.ndarray,
                   *, path: str | None = None) -> tuple[tuple[float, float], str]:
    """The window to evaluate and where it came from (``weld_phase`` or ``option``).

    A None side of *window* is the log's first / last sample.

    Raises
    ------
    ParameterError
        If the resolved window is empty (e.g. ``--window 200:`` on a 100 s log).
    """
    if window is None:
        return (float(phases.weld[0]), float(phases.weld[1])), "weld_phase"
    a = float(time_s[0]) if window[0] is None else float(window[0])
    b = float(time_s[-1]) if window[1] is None else float(window[1])
    if not b > a:
        raise ParameterError(f"--window {a:g}–{b:g} s is empty for this log (it runs "
                             f"{float(time_s[0]):g}–{float(time_s[-1]):g} s)", path=path)
    return (a, b), "option"


@dataclass(frozen=True)
class Thermocouple:
    """The thermocouple's native samples and the base-clock row of each.

    ``rows[i]`` is the last base-clock row at or before ``time_s[i]`` (the row the
    sample was logged in, for a multi-rate signal read from a raw log or an MCAP fswlog
    wrote). ``source`` is ``multi_rate`` (native samples) or ``base_clock`` (a dense
    signal: every row is a sample).
    """

    time_s: np.ndarray
    T_c: np.ndarray
    rows: np.ndarray
    source: str
    n_before_log: int = 0


def thermocouple_samples(log: WeldLog) -> Thermocouple:
    """The native samples of ``temperature_c`` (never zero-order-held values).

    Raises
    ------
    InputError
        If the log has no ``temperature_c``.
    """
    if "temperature_c" in log.sparse:
        t, v = log.sparse["temperature_c"]
        source = "multi_rate"
    elif "temperature_c" in log.signals:
        t, v = log.time_s, log.signals["temperature_c"]
        source = "base_clock"
    else:
        raise InputError("has no thermocouple signal temperature_c: nothing to compare T̂ "
                         "with", path=log.path)
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if t.size > 1 and np.any(np.diff(t) < 0):
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
    rows = np.searchsorted(log.time_s, t, side="right") - 1
    keep = rows >= 0
    return Thermocouple(time_s=t[keep], T_c=v[keep], rows=rows[keep].astype(np.int64),
                        source=source, n_before_log=int((~keep).sum()))


def thermocouple_dropouts(time_s: np.ndarray, T_c: np.ndarray, window: tuple[float, float],
                          log_span: tuple[float, float], *,
                          factor: float = DROPOUT_FACTOR) -> dict[str, Any]:
    """Thermocouple samples and dropouts in *window* (data accounting, not a statistic
    of the error).

    The median period is taken over every finite sample of the log. Inside the window
    (cut to the log's span), the gaps between consecutive finite samples — and from the
    window's start to the first one and from the last one to the window's end — that
    are longer than ``factor`` median periods are dropouts. ``thermocouple_dropout_s``
    sums, over the dropouts, the gap minus one median period: the time in which
    samples were due but none arrived.
    """
    t_all = np.asarray(time_s, dtype=float)
    ok = np.isfinite(np.asarray(T_c, dtype=float))
    t = t_all[ok]
    w0, w1 = window
    in_all = (t_all >= w0) & (t_all <= w1)
    d = np.diff(t)
    d = d[d > 0]
    period = float(np.median(d)) if d.size else math.nan
    out: dict[str, Any] = {
        "thermocouple_samples_in_window": int(in_all.sum()),
        "thermocouple_median_period_s": period,
        "thermocouple_dropouts": 0,
        "thermocouple_dropout_s": 0.0,
        "thermocouple_longest_gap_s": math.nan,
    }
    a, b = max(w0, log_span[0]), min(w1, log_span[1])
    if not (math.isfinite(period) and b > a):
        return out
    tw = t[(t >= a) & (t <= b)]
    gaps = np.diff(np.concatenate(([a], tw, [b])))
    big = gaps > factor * period
    out["thermocouple_dropouts"] = int(big.sum())
    out["thermocouple_dropout_s"] = float(np.sum(gaps[big] - period))
    out["thermocouple_longest_gap_s"] = float(gaps.max())
    return out


def _flag(replay: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    v = replay.get(name)
    if v is None:
        return None
    v = np.asarray(v, dtype=float)
    return np.isfinite(v) & (v != 0)


def _held_rows(replay: dict[str, np.ndarray], n: int) -> np.ndarray | None:
    """Rows whose step used a held input or was skipped (None if the replay has neither
    flag)."""
    flags = [f for f in (_flag(replay, k) for k in _REPLAY_FLAGS) if f is not None]
    if not flags:
        return None
    out = np.zeros(n, dtype=bool)
    for f in flags:
        out |= f[:n]
    return out


def _obtain_replay(log: WeldLog, options: ReportOptions, *, mode: str,
                   need: Sequence[str]) -> tuple[WeldLog, dict[str, Any]]:
    """Use the stored replay if it has *need* and no ``--set`` was given; else replay."""
    stored = log.replay or {}
    short = sorted(k for k, v in stored.items() if len(v) != log.n_rows)
    if short:
        raise InputError(f"replay output(s) {', '.join(short)} do not have one value per "
                         f"row ({log.n_rows} rows)", path=log.path)
    has = all(k in stored for k in need)
    if has and not options.overrides:
        rec = log.metadata.get("replay", {}) if isinstance(log.metadata, dict) else {}
        return log, {"source": "stored", "mode": rec.get("mode"),
                     "text": "T̂ from the stored replay"}
    from .replay import replay_log

    log, rep = replay_log(log, mode=mode)
    sets = " ".join(f"--set {o}" for o in options.overrides)
    if stored and options.overrides:
        source, text = "recomputed", f"stored replay recomputed with {sets}"
    elif stored:
        missing = ", ".join(k for k in need if k not in stored)
        source, text = "replayed", f"stored replay lacks {missing}: replayed on the fly"
    else:
        source = "replayed"
        text = "replayed on the fly" + (f" with {sets}" if sets else "")
    info = {"source": source, "mode": rep.mode, "text": text, "engine": rep.engine,
            "sample_period_s": rep.timebase.sample_period_s,
            "held_input_steps": rep.held_steps, "skipped_steps": rep.skipped_steps}
    if rep.mode == "shadow":
        info["text"] += " (controller in shadow mode: not applied)"
    return log, info


def _experiment_id(log: WeldLog, path: str) -> str:
    info = log.experiment.experiment if log.experiment is not None else None
    if info is not None and info.id:
        return info.id
    name = os.path.basename(path)
    return _raw_stem(name) or (name[:-5] if name.lower().endswith(".mcap") else name)


def _in(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    return (t >= window[0]) & (t <= window[1])


def _describe(log: WeldLog, window: tuple[float, float]) -> dict[str, Any]:
    """Alloy, welding speed, axial force (experiment file, else the logged median in the
    window) and the logged n_set range in the window."""
    exp = log.experiment or params_mod.Experiment()
    e = exp.experiment
    m = _in(log.time_s, window)
    out: dict[str, Any] = {"alloy": e.alloy, "joint_type": e.joint_type,
                           "simulated": e.simulated}
    for key, src_key in (("welding_speed_mm_min", "welding_speed_source"),
                         ("axial_force_n", "axial_force_source")):
        val, src = getattr(e, key), "experiment"
        if val is None:
            src = None
            if log.has(key):
                v = log.signal(key)[0][m]
                v = v[np.isfinite(v)]
                if v.size:
                    val, src = float(np.median(v)), "logged median"
        out[key] = val
        out[src_key] = src
    out["n_set_min_rpm"] = out["n_set_max_rpm"] = None
    if log.has("spindle_speed_set_rpm"):
        v = log.signal("spindle_speed_set_rpm")[0][m]
        v = v[np.isfinite(v)]
        if v.size:
            out["n_set_min_rpm"], out["n_set_max_rpm"] = float(v.min()), float(v.max())
    return out


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / PLOT_MAX_POINTS))))


def _spans(t: np.ndarray, active: np.ndarray | None) -> tuple[tuple[float, float], ...]:
    if active is None:
        return ()
    a = np.asarray(active, dtype=float)
    on = np.isfinite(a) & (a != 0)
    d = np.diff(np.concatenate(([0], on.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return tuple((float(t[s]), float(t[e - 1])) for s, e in zip(starts, stops, strict=True))


def _activity(log: WeldLog) -> np.ndarray | None:
    """controller_active as logged, else the replay's, else None."""
    if log.has("controller_active"):
        return log.signal("controller_active")[0]
    if log.replay and "controller_active_replay" in log.replay:
        return log.replay["controller_active_replay"]
    return None


def _series(log: WeldLog, kind: str, fid: str, tc: Thermocouple, T_hat: np.ndarray,
            T_hat_label: str, excl_rows: np.ndarray | None, phases: Phases,
            window: tuple[float, float], *, n_set: np.ndarray | None = None,
            n_set_label: str = "n_set (logged)", T_set: np.ndarray | None = None,
            active: np.ndarray | None = None, step_times: Sequence[float] = (),
            subtitle: str = "") -> PlotSeries:
    t = log.time_s
    sl = _decimate(t.size)
    if n_set is None and log.has("spindle_speed_set_rpm"):
        n_set = log.signal("spindle_speed_set_rpm")[0]
    n_meas = log.signal("spindle_speed_rpm")[0] if log.has("spindle_speed_rpm") else None
    th_at = T_hat[tc.rows]
    ok = np.isfinite(th_at) & np.isfinite(tc.T_c)
    if excl_rows is not None:
        ok &= ~excl_rows[tc.rows]
    return PlotSeries(
        id=fid, kind=kind, time_s=t[sl].copy(), T_hat_c=np.asarray(T_hat)[sl].copy(),
        T_hat_label=T_hat_label, T_time_s=tc.time_s.copy(), T_c=tc.T_c.copy(),
        error_time_s=tc.time_s[ok].copy(), error_k=(th_at - tc.T_c)[ok],
        n_set_rpm=None if n_set is None else np.asarray(n_set)[sl].copy(),
        n_set_label=n_set_label,
        n_rpm=None if n_meas is None else n_meas[sl].copy(),
        T_set_c=None if T_set is None else np.asarray(T_set)[sl].copy(),
        active_spans=_spans(t, active if active is not None else _activity(log)),
        phases=phases, window=window, step_times_s=tuple(float(x) for x in step_times),
        subtitle=subtitle)


# --- the three report kinds, per file ---------------------------------------------------


def _base(log: WeldLog, path: str, options: ReportOptions) -> dict[str, Any]:
    """What every kind needs: id, phases, window, description, parameters."""
    if log.n_rows < 2:
        raise InputError(f"has {log.n_rows} sample(s); a report needs at least two",
                         path=path)
    phases = find_phases(log)
    window, wsrc = resolve_window(options.window, phases, log.time_s, path=path)
    notes: list[str] = []  # (a truncated file: the reader's warning says what was lost)
    return {"id": _experiment_id(log, path), "phases": phases, "window": window,
            "window_source": wsrc, "info": _describe(log, window), "notes": notes,
            "parameters": params_mod.flat(log.experiment or params_mod.Experiment())}


def _file_rmspe(log: WeldLog, path: str, options: ReportOptions) -> FileReport:
    tc = thermocouple_samples(log)
    log, rinfo = _obtain_replay(log, options, mode="off", need=("temperature_hat_replay_c",))
    b = _base(log, path, options)
    rep = log.replay or {}
    T_hat = np.asarray(rep["temperature_hat_replay_c"], dtype=float)
    excl_rows = _held_rows(rep, log.n_rows)
    if excl_rows is None:
        b["notes"].append("the replay has no input_held/step_skipped flags: no sample "
                          "excluded for held inputs")
    ill = _flag(rep, "soft_sensor_ill_conditioned")
    sat = _flag(rep, "observer_saturated")
    if tc.n_before_log:
        b["notes"].append(f"{tc.n_before_log} thermocouple sample(s) before the log's first "
                          "row left out")
    es = stats.error_statistics(
        tc.time_s, T_hat[tc.rows], tc.T_c, window=b["window"],
        exclude=None if excl_rows is None else excl_rows[tc.rows],
        kelvin=options.kelvin,
        ill_conditioned=None if ill is None else ill[tc.rows],
        saturated=None if sat is None else sat[tc.rows])
    thermo = {"thermocouple_source": tc.source, **thermocouple_dropouts(
        tc.time_s, tc.T_c, b["window"], (float(log.time_s[0]), float(log.time_s[-1])))}
    series = None
    if options.plot:
        variant = "T + 273.15 K" if options.kelvin else "T in °C"
        sub = (f"RMSPE {_f(es.rmspe_percent, 2)} % ({variant}), mean error "
               f"{_f(es.bias_k, 1)} K, n = {es.n_used}")
        series = _series(log, "rmspe", b["id"], tc, T_hat, "T̂ (replay)", excl_rows,
                         b["phases"], b["window"], subtitle=sub)
    return FileReport(kind="rmspe", path=path, id=b["id"], info=b["info"],
                      window=b["window"], window_source=b["window_source"],
                      phases=b["phases"], parameters=b["parameters"], replay=rinfo,
                      thermocouple=thermo, notes=b["notes"], error_stats=es, series=series)


def _on_base_clock(log: WeldLog, tc: Thermocouple) -> np.ndarray:
    """T on the base clock at its native rows only, NaN elsewhere (no held values)."""
    out = np.full(log.n_rows, np.nan)
    out[tc.rows] = tc.T_c
    return out


def _file_steps(log: WeldLog, path: str, options: ReportOptions) -> FileReport:
    tc = thermocouple_samples(log)
    if not log.has("spindle_speed_set_rpm"):
        raise InputError("has no spindle_speed_set_rpm: no n_set steps to evaluate",
                         path=path)
    log, rinfo = _obtain_replay(log, options, mode="off", need=("temperature_hat_replay_c",))
    b = _base(log, path, options)
    rep = log.replay or {}
    T_hat = np.array(rep["temperature_hat_replay_c"], dtype=float)
    excl_rows = _held_rows(rep, log.n_rows)
    T = _on_base_clock(log, tc)
    if excl_rows is not None:
        T[excl_rows] = np.nan
        T_hat[excl_rows] = np.nan
    n_set = log.signal("spindle_speed_set_rpm")[0]
    result = stats.step_response(log.time_s, n_set, T, T_hat, window=b["window"])
    if not result:
        b["notes"].append("no n_set step found in the window")
    thermo = {"thermocouple_source": tc.source, **thermocouple_dropouts(
        tc.time_s, tc.T_c, b["window"], (float(log.time_s[0]), float(log.time_s[-1])))}
    series = None
    if options.plot:
        T_plot = np.asarray(rep["temperature_hat_replay_c"], dtype=float)
        series = _series(log, "steps", b["id"], tc, T_plot, "T̂ (replay)", excl_rows,
                         b["phases"], b["window"],
                         step_times=[s.step_time_s for s in result],
                         subtitle=f"{len(result)} n_set step(s)")
    return FileReport(kind="steps", path=path, id=b["id"], info=b["info"],
                      window=b["window"], window_source=b["window_source"],
                      phases=b["phases"], parameters=b["parameters"], replay=rinfo,
                      thermocouple=thermo, notes=b["notes"], steps=result, series=series)


def _file_control(log: WeldLog, path: str, options: ReportOptions, mode: str) -> FileReport:
    exp = log.experiment or params_mod.Experiment()
    c = exp.controller
    tc = thermocouple_samples(log)
    shadow = mode == "shadow"
    logged_all = all(log.has(s) for s in ("spindle_speed_set_rpm", "temperature_hat_c",
                                          "controller_active"))
    if shadow or not logged_all:
        need = ["temperature_hat_replay_c", "spindle_speed_set_replay_rpm",
                "controller_active_replay"]
        log, rinfo = _obtain_replay(log, options, mode=mode, need=need)
    else:
        rinfo = {"source": "none", "mode": None,
                 "text": "logged n_set, T̂ and controller_active used (no replay needed)"}
    b = _base(log, path, options)
    rep = log.replay or {}
    if logged_all and not shadow and options.overrides:
        b["notes"].append("--set does not change the logged n_set and T̂; it changes only the "
                          "experiment values used here (T_set, T_corr, n_min, n_max)")

    def pick(logged: str, replayed: str) -> tuple[np.ndarray, str]:
        if not shadow and log.has(logged):
            return log.signal(logged)[0], "logged"
        if replayed not in rep:
            raise InputError(f"has neither {logged} nor a replay with {replayed}", path=path)
        return np.asarray(rep[replayed], dtype=float), "replay"

    n_set, n_src = pick("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm")
    active, a_src = pick("controller_active", "controller_active_replay")
    if log.has("temperature_hat_c"):
        T_hat, th_src = log.signal("temperature_hat_c")[0], "logged"
    else:
        T_hat, th_src = np.asarray(rep["temperature_hat_replay_c"], dtype=float), "replay"
    if log.has("temperature_set_c"):
        T_set: Any = log.signal("temperature_set_c")[0]
        ts_src = "logged"
    elif c.T_set_c is not None:
        T_set, ts_src = float(c.T_set_c), "experiment"
    else:
        raise InputError("no set point: neither a temperature_set_c signal nor "
                         "[controller] T_set_c", path=path)
    T = _on_base_clock(log, tc)
    kw = dict(n_min_rpm=c.n_min_rpm, n_max_rpm=c.n_max_rpm, settle_s=options.settle_s,
              window=b["window"])
    cs = stats.control_performance(log.time_s, T, T_hat, T_set, active, n_set,
                                   T_corr_k=c.T_corr_k, **kw)
    cs0 = cs if c.T_corr_k == 0 else stats.control_performance(
        log.time_s, T, T_hat, T_set, active, n_set, T_corr_k=0.0, **kw)
    label = "shadow: not applied" if shadow else "closed loop"
    if shadow:
        b["notes"].append("shadow: not applied — open-loop log; n_set is what the controller "
                          "would have commanded, the plant did not respond to it, so T − T_set "
                          "is not a control result")
    cinfo = {"mode": mode, "mode_label": label, "controller_applied": not shadow,
             "n_set_source": n_src, "T_hat_source": th_src, "active_source": a_src,
             "T_set_source": ts_src, "settle_s": float(options.settle_s)}
    thermo = {"thermocouple_source": tc.source, **thermocouple_dropouts(
        tc.time_s, tc.T_c, b["window"], (float(log.time_s[0]), float(log.time_s[-1])))}
    series = None
    if options.plot:
        T_set_arr = (np.full(log.n_rows, float(T_set)) if np.ndim(T_set) == 0
                     else np.asarray(T_set))
        sub = (f"{label}; T − T_set mean {_f(cs.deviation_T_mean_k, 1)} K, "
               f"max |·| {_f(cs.deviation_T_max_abs_k, 1)} K")
        series = _series(log, "control", b["id"], tc, T_hat, f"T̂ ({th_src})", None,
                         b["phases"], b["window"], n_set=n_set,
                         n_set_label=f"n_set ({'shadow replay' if shadow else n_src})",
                         T_set=T_set_arr, active=active, subtitle=sub)
    return FileReport(kind="control", path=path, id=b["id"], info=b["info"],
                      window=b["window"], window_source=b["window_source"],
                      phases=b["phases"], parameters=b["parameters"], replay=rinfo,
                      thermocouple=thermo, notes=b["notes"], control=cs, control_T_hat=cs0,
                      control_info=cinfo, series=series)


#: Fields no report reads: not decoded, so a long log stays small in memory.
_UNUSED_FIELDS = {
    "/replay": {"process_torque_model_nm", "acceleration_torque_nm", "idle_torque_nm",
                "spindle_torque_model_nm", "torque_error_nm", "torque_sensitivity_nm_per_k",
                "l1_sigma_hat_rpm", "l1_predictor_c", "l1_filter_output_rpm"},
}


#: Inputs of the replay that no report reads once a stored replay is used.
_REPLAY_ONLY_INPUTS = {"spindle_torque_nm", "axial_force_set_n"}


def _load_for_report(path: str, options: ReportOptions) -> WeldLog:
    """Load only what the report reads: without overrides a stored replay is used, so
    the replay's own inputs need not be decoded; a file without a replay is loaded
    again in full (it is replayed on the fly)."""
    from .dataset import load

    if options.overrides or not str(path).lower().endswith(".mcap"):
        return load(path, overrides=options.overrides, drop=_UNUSED_FIELDS)
    lean = {**_UNUSED_FIELDS, "/weld": set(_REPLAY_ONLY_INPUTS)}
    log = load(path, drop=lean)
    if log.replay:
        return log
    return load(path, drop=_UNUSED_FIELDS)


def report_file(source: Source | str, options: ReportOptions) -> FileReport | FileError | Skipped:
    """Report one file: load it (with ``options.overrides``), replay it if needed, and
    evaluate it. A file that cannot be reported comes back as a :class:`FileError` (no
    fswlog error escapes, except :class:`~fswlog.errors.ParameterError` for an unknown
    ``options.kind``). Warnings become notes of the result. Top-level and with
    picklable arguments and results, for a process pool.
    """
    from .errors import FswlogWarning

    src = source if isinstance(source, Source) else Source(os.fspath(source))
    path = src.path
    if options.kind not in KINDS:
        raise ParameterError(f"unknown report kind {options.kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if not os.path.exists(path):
                raise InputError("no such file or folder", path=path)
            if os.path.isdir(path):
                raise InputError("is a folder", path=path)
            log = _load_for_report(path, options)
            if options.kind == "rmspe":
                result: FileReport | FileError | Skipped = _file_rmspe(log, path, options)
            else:
                from .replay import controller_mode

                mode = controller_mode(log, log.experiment or params_mod.Experiment())
                if options.kind == "steps":
                    if mode == "closed_loop" and not src.explicit:
                        return Skipped(path, "closed-loop weld: n_set is the controller's "
                                             "output, not a step schedule")
                    result = _file_steps(log, path, options)
                    if mode == "closed_loop":
                        result.notes.append("closed-loop weld: the steps are the "
                                            "controller's n_set changes")
                else:
                    if mode == "off":
                        reason = ("open-loop weld without a controller: no "
                                  "controller_active, [controller] enabled = false and no "
                                  "set point")
                        if not src.explicit:
                            return Skipped(path, reason)
                        raise InputError(f"not a closed-loop weld ({reason})", path=path)
                    result = _file_control(log, path, options, mode)
        except FswlogError as err:
            msg = str(err) if err.path else f"{path}: {err}"
            return FileError(path, msg)
        except OSError as err:
            return FileError(path, f"{path}: cannot read: {err.strerror or err}")
    if isinstance(result, FileReport):
        notes = list(result.notes)
        for w in caught:
            text = (str(w.message) if issubclass(w.category, FswlogWarning)
                    else f"{w.category.__name__}: {w.message}")
            if text not in notes:
                notes.append(text)
        result.notes = notes
    return result


# --- campaigns --------------------------------------------------------------------------


def run(paths: Iterable[str | os.PathLike[str]], options: ReportOptions, *,
        progress: Progress | None = None,
        on_result: OnResult | None = None, jobs: int | None = 1) -> CampaignReport:
    """Report every file of *paths* (see :func:`collect_paths`) with *options*; a file
    that fails is recorded in ``errors`` and the others are still reported.

    *progress* is called as ``progress(i, n, path)`` as file *i* of *n* is started (one
    worker) or finished (*jobs* workers, 0 = one per core); *on_result* with each
    file's result (and each collection error) as it is known. Results are in input
    order whatever *jobs* is.
    """
    if options.kind not in KINDS:
        raise ParameterError(f"unknown report kind {options.kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
    options = replace(options, overrides=check_overrides(options.overrides))
    if options.plot:
        from .plots import require_matplotlib

        require_matplotlib()  # fail before the work, not after it
    sources, errors = collect_paths(paths)
    out = CampaignReport(kind=options.kind, options=options, errors=list(errors))
    for e in errors:
        if on_result is not None:
            on_result(e)
    from functools import partial

    from .parallel import map_ordered, resolve_jobs

    parallel = resolve_jobs(jobs, len(sources)) > 1
    done = [0]

    def finished(_i: int, r: Any) -> None:
        done[0] += 1
        if parallel and progress is not None:
            progress(done[0], len(sources), sources[_i].path)
        if on_result is not None:
            on_result(r)

    def serial_fn(item: tuple[int, Source]) -> Any:
        i, src = item
        if progress is not None:
            progress(i + 1, len(sources), src.path)
        return report_file(src, options)

    if parallel:
        results = map_ordered(partial(report_file, options=options), sources, jobs=jobs,
                              on_done=finished)
    else:
        results = map_ordered(serial_fn, list(enumerate(sources)), jobs=1, on_done=finished)
    for r in results:
        if isinstance(r, FileReport):
            out.files.append(r)
        elif isinstance(r, Skipped):
            out.skipped.append(r)
        else:
            out.errors.append(r)
    if options.kind == "rmspe" and out.files:
        out.summary = stats.campaign_summary([f.error_stats for f in out.files],
                                             labels=[f.id for f in out.files])
    return out


def rmspe(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), kelvin: bool = False, plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: int | None = 1) -> CampaignReport:
    """RMSPE and error statistics of T̂ against the thermocouple, one row per file,
    with the campaign summary (pooled and mean of experiments)."""
    return run(paths, ReportOptions("rmspe", window, tuple(overrides), kelvin, plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


def steps(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
          overrides: Sequence[str] = (), plot: bool = False,
          progress: Progress | None = None, on_result: OnResult | None = None,
          jobs: int | None = 1) -> CampaignReport:
    """Step responses of T and T̂ to the n_set steps of the step-response welds."""
    return run(paths, ReportOptions("steps", window, tuple(overrides), plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


def control(paths: Iterable[str | os.PathLike[str]], *, window: Window | None = None,
            overrides: Sequence[str] = (), settle_s: float = 10.0, plot: bool = False,
            progress: Progress | None = None, on_result: OnResult | None = None,
            jobs: int | None = 1) -> CampaignReport:
    """Control performance of the closed-loop welds (shadow replays labelled)."""
    if not (isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0):
        raise ParameterError(f"settle_s must be a finite number ≥ 0, got {settle_s!r}")
    return run(paths, ReportOptions("control", window, tuple(overrides),
                                    settle_s=float(settle_s), plot=plot),
               progress=progress, on_result=on_result, jobs=jobs)


# --- rows -------------------------------------------------------------------------------


def _clean(x: Any) -> Any:
    """JSON-able: NaN/inf → None, numpy scalars → Python, tuples → lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_clean(v) for v in x.tolist()]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def _common(f: FileReport) -> dict[str, Any]:
    return {
        "id": f.id, "path": f.path, "alloy": f.info.get("alloy"),
        "welding_speed_mm_min": f.info.get("welding_speed_mm_min"),
        "axial_force_n": f.info.get("axial_force_n"),
        "n_set_min_rpm": f.info.get("n_set_min_rpm"),
        "n_set_max_rpm": f.info.get("n_set_max_rpm"),
        "window_start_s": f.window[0], "window_end_s": f.window[1],
        "window_source": f.window_source, "phase_method": f.phases.method,
        "replay_source": f.replay.get("source"),
    }


def _rmspe_row(f: FileReport) -> dict[str, Any]:
    es = f.error_stats
    assert es is not None
    d = es.as_dict()
    row = {"row_type": "experiment", **_common(f)}
    for k in ("rmspe_kelvin", "rmspe_percent", "bias_k", "std_k", "mae_k", "rmse_k",
              "min_k", "max_k", "p05_k", "p95_k", "lag_s", "ill_conditioned_share",
              "saturated_share", "n_used"):
        row[k] = d[k]
    row["n_excluded_in_window"] = es.n_missing + es.n_masked
    for k in ("n_missing", "n_masked", "n_outside_window", "n_zero_temperature"):
        row[k] = d[k]
    row.update({k: v for k, v in f.thermocouple.items() if k != "thermocouple_source"})
    row["n_experiments"] = None
    return row


_SUMMARY_IDS = {"pooled": "POOLED", "mean_of_experiments": "MEAN"}


def _summary_rows(summary: dict[str, Any], template: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for kind in ("pooled", "mean_of_experiments"):
        src = summary[kind]
        row = dict.fromkeys(template)
        row.update(row_type=kind, id=_SUMMARY_IDS[kind], rmspe_kelvin=summary["rmspe_kelvin"])
        for k in template:
            if k in src and k not in ("row_type", "id"):
                row[k] = src[k]
        if kind == "pooled":
            row["n_excluded_in_window"] = src["n_missing"] + src["n_masked"]
            row["n_experiments"] = summary["n_experiments"]
        else:
            row["n_experiments"] = src["n_experiments"]
        out.append(row)
    return out


def _step_rows(f: FileReport) -> list[dict[str, Any]]:
    out = []
    for i, s in enumerate(f.steps, 1):
        row = {"row_type": "step", **_common(f), "step": i}
        row.update(s.as_dict())
        out.append(row)
    return out


def _control_row(f: FileReport) -> dict[str, Any]:
    cs, cs0 = f.control, f.control_T_hat
    assert cs is not None and cs0 is not None
    ci = f.control_info
    row = {"row_type": "experiment", **_common(f), "mode": ci["mode"],
           "controller_applied": ci["controller_applied"],
           "n_set_source": ci["n_set_source"], "T_hat_source": ci["T_hat_source"],
           "T_set_source": ci["T_set_source"], "settle_s": ci["settle_s"]}
    row.update(cs.as_dict())
    row["deviation_T_hat_mean_k"] = cs0.deviation_controlled_mean_k
    row["deviation_T_hat_max_abs_k"] = cs0.deviation_controlled_max_abs_k
    row["deviation_T_hat_rms_k"] = cs0.deviation_controlled_rms_k
    return row


def rows(report: CampaignReport) -> list[dict[str, Any]]:
    """Flat rows with unit-suffixed keys (NaN → None): one per experiment (``rmspe``,
    ``control``) or per step (``steps``); ``rmspe`` adds the campaign rows
    ``row_type = "pooled"`` and ``"mean_of_experiments"``."""
    out: list[dict[str, Any]] = []
    if report.kind == "rmspe":
        out = [_rmspe_row(f) for f in report.files]
        if report.summary is not None and out:
            out += _summary_rows(report.summary, out[0])
    elif report.kind == "steps":
        for f in report.files:
            out += _step_rows(f)
    else:
        out = [_control_row(f) for f in report.files]
    return [_clean(r) for r in out]


def to_dict(report: CampaignReport) -> dict[str, Any]:
    """The machine-readable report (the ``--format json`` document)."""
    o = report.options
    doc: dict[str, Any] = {
        "report": report.kind, "fswlog_version": __version__, "spec": params_mod.SPEC_ID,
        "window_option": None if o.window is None else {"start_s": o.window[0],
                                                       "end_s": o.window[1]},
        "overrides": list(o.overrides),
    }
    if report.kind == "rmspe":
        doc["rmspe_variant"] = ("kelvin: relative to T + 273.15 K" if o.kelvin
                                else "celsius: eq. (A1) with T in °C (paper)")
    if report.kind == "control":
        doc["settle_s"] = o.settle_s
    doc["evaluation"] = ("thermocouple native samples; T̂ at the same base-clock rows; rows "
                         "with input_held or step_skipped excluded" if report.kind != "control"
                         else "thermocouple native samples; T̂, n_set, controller_active "
                         "logged if logged, else replayed")
    exps = []
    for f in report.files:
        e: dict[str, Any] = {
            "id": f.id, "path": f.path, **f.info,
            "window_start_s": f.window[0], "window_end_s": f.window[1],
            "window_source": f.window_source,
            "phases": {**f.phases.as_dict(), "text": f.phases.describe()},
            "replay": {k: v for k, v in f.replay.items() if k != "text"},
            "replay_text": f.replay.get("text"),
            "thermocouple": f.thermocouple,
        }
        common = _common(f)
        if f.kind == "rmspe":
            row = _rmspe_row(f)
            e.update({k: row[k] for k in row if k not in common and k not in
                      ("row_type", "n_experiments") and not k.startswith("thermocouple")})
        elif f.kind == "steps":
            e["steps"] = [{"step": i, **s.as_dict()} for i, s in enumerate(f.steps, 1)]
        else:
            row = _control_row(f)
            e.update({k: row[k] for k in row if k not in common and k != "row_type"})
            e["mode_label"] = f.control_info["mode_label"]
        e["notes"] = list(f.notes)
        e["parameters"] = f.parameters
        exps.append(e)
    doc["experiments"] = exps
    if report.summary is not None:
        doc["campaign"] = {k: v for k, v in report.summary.items() if k != "experiments"}
    doc["skipped"] = [{"path": s.path, "reason": s.reason} for s in report.skipped]
    doc["errors"] = [{"path": e.path, "message": e.message} for e in report.errors]
    doc["figures"] = list(report.figures)
    return _clean(doc)


# --- formatting -------------------------------------------------------------------------


def _f(v: Any, digits: int) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{float(v):.{digits}f}"


def _pct(v: Any) -> str:
    return "–" if v is None else _f(100.0 * float(v), 1)


def _range(a: Any, b: Any, digits: int = 0) -> str:
    if a is None and b is None:
        return "–"
    if a == b:
        return _f(a, digits)
    return f"{_f(a, digits)}–{_f(b, digits)}"


def _short_alloy(a: Any) -> str:
    return "–" if a is None else str(a).removeprefix("EN AW-")


def _kn(v: Any) -> str:
    return "–" if v is None else _f(float(v) / 1000.0, 1)


# (header, unit, formatter(row) -> str, align) per kind
_Col = tuple[str, str, Callable[[dict[str, Any]], str], str]


def _id_col() -> _Col:
    return ("id", "", lambda r: str(r["id"]), "<")


def _rmspe_cols(kelvin: bool) -> list[_Col]:
    return [
        _id_col(),
        ("alloy", "", lambda r: "" if r["row_type"] != "experiment"
         else _short_alloy(r["alloy"]), "<"),
        ("v", "mm/min", lambda r: "" if r["row_type"] != "experiment"
         else _f(r["welding_speed_mm_min"], 0), ">"),
        ("F_z", "kN", lambda r: "" if r["row_type"] != "experiment"
         else _kn(r["axial_force_n"]), ">"),
        ("n_set", "1/min", lambda r: "" if r["row_type"] != "experiment"
         else _range(r["n_set_min_rpm"], r["n_set_max_rpm"]), ">"),
        ("window", "s", lambda r: "" if r["row_type"] != "experiment"
         else _range(r["window_start_s"], r["window_end_s"], 1), ">"),
        ("n_used", "", lambda r: "" if r["row_type"] == "mean_of_experiments"
         else str(r["n_used"]), ">"),
        ("RMSPE_K" if kelvin else "RMSPE", "%", lambda r: _f(r["rmspe_percent"], 2), ">"),
        ("bias", "K", lambda r: _f(r["bias_k"], 1), ">"),
        ("std", "K", lambda r: _f(r["std_k"], 1), ">"),
        ("MAE", "K", lambda r: _f(r["mae_k"], 1), ">"),
        ("RMSE", "K", lambda r: _f(r["rmse_k"], 1), ">"),
        ("min", "K", lambda r: _f(r["min_k"], 1), ">"),
        ("max", "K", lambda r: _f(r["max_k"], 1), ">"),
        ("p05", "K", lambda r: _f(r["p05_k"], 1), ">"),
        ("p95", "K", lambda r: _f(r["p95_k"], 1), ">"),
        ("lag", "s", lambda r: _f(r["lag_s"], 2), ">"),
        ("ill", "%", lambda r: _pct(r["ill_conditioned_share"]), ">"),
        ("sat", "%", lambda r: _pct(r["saturated_share"]), ">"),
        ("excl", "miss/held", lambda r: "" if r["row_type"] == "mean_of_experiments"
         else f"{r['n_missing']}/{r['n_masked']}", ">"),
        ("drop", "n/s", lambda r: "" if r["row_type"] != "experiment"
         else f"{r['thermocouple_dropouts']}/{_f(r['thermocouple_dropout_s'], 1)}", ">"),
    ]


def _steps_cols() -> list[_Col]:
    return [
        _id_col(),
        ("step", "#", lambda r: str(r["step"]), ">"),
        ("t_step", "s", lambda r: _f(r["step_time_s"], 2), ">"),
        ("n_before", "1/min", lambda r: _f(r["n_before_rpm"], 0), ">"),
        ("n_after", "1/min", lambda r: _f(r["n_after_rpm"], 0), ">"),
        ("steady", "s", lambda r: _range(r["steady_start_s"], r["steady_end_s"], 1), ">"),
        ("T_ss", "°C", lambda r: _f(r["T_after_c"], 1), ">"),
        ("T̂_ss", "°C", lambda r: _f(r["T_hat_after_c"], 1), ">"),
        ("err_ss", "K", lambda r: _f(r["steady_error_k"], 1), ">"),
        ("settle_T", "s", lambda r: _f(r["settling_time_T_s"], 2), ">"),
        ("settle_T̂", "s", lambda r: _f(r["settling_time_T_hat_s"], 2), ">"),
        ("delay_T", "s", lambda r: _f(r["delay_T_s"], 2), ">"),
        ("delay_T̂", "s", lambda r: _f(r["delay_T_hat_s"], 2), ">"),
    ]


def _control_cols() -> list[_Col]:
    return [
        _id_col(),
        ("mode", "", lambda r: "closed loop" if r["controller_applied"]
         else "shadow: not applied", "<"),
        ("t_on", "s", lambda r: _f(r["t_on_s"], 2), ">"),
        ("evaluated", "s", lambda r: _range(r["settled_start_s"], r["settled_end_s"], 1), ">"),
        ("T−T_set", "mean K", lambda r: _f(r["deviation_T_mean_k"], 1), ">"),
        ("T−T_set", "max|·| K", lambda r: _f(r["deviation_T_max_abs_k"], 1), ">"),
        ("T̂−T_set", "mean K", lambda r: _f(r["deviation_T_hat_mean_k"], 1), ">"),
        ("T̂−T_set", "max|·| K", lambda r: _f(r["deviation_T_hat_max_abs_k"], 1), ">"),
        ("n_set", "steady 1/min", lambda r: _f(r["n_set_steady_rpm"], 0), ">"),
        ("undershoot", "1/min", lambda r: _f(r["n_set_undershoot_rpm"], 0)
         + (" (n_min)" if r["undershoot_at_n_min"] else ""), ">"),
        ("saturated", "s", lambda r: _f(r["saturation_time_s"], 2), ">"),
        ("oscill.", "1/min", lambda r: _f(r["n_set_oscillation_rpm"], 1), ">"),
        ("T_corr", "K", lambda r: _f(r["T_corr_k"], 1)
         + (" applied" if r["T_corr_applied"] else " (none)"), ">"),
        ("n_set/T̂", "source", lambda r: f"{r['n_set_source']}/{r['T_hat_source']}", "<"),
    ]


def _columns(report: CampaignReport) -> list[_Col]:
    if report.kind == "rmspe":
        return _rmspe_cols(report.options.kelvin)
    if report.kind == "steps":
        return _steps_cols()
    return _control_cols()


def _title(report: CampaignReport) -> list[str]:
    if report.kind == "rmspe":
        variant = ("RMSPE_K: Kelvin variant, relative to T + 273.15 K" if report.options.kelvin
                   else "RMSPE: eq. (A1) with T in °C")
        return [f"{variant}; errors e = T̂ − T [K] at the thermocouple's native samples in "
                "the window (held/skipped input rows excluded)"]
    if report.kind == "steps":
        p = inspect.signature(stats.step_response).parameters
        return [f"Step response per n_set step: steady state = mean over the last "
                f"{p['steady_window_s'].default:g} s before the next step; settling band "
                f"max({100 * p['settle_band_fraction'].default:g} % of the change, "
                f"{p['settle_band_min_k'].default:g} K); delay = "
                f"{100 * p['delay_fraction'].default:g} % of the change"]
    return [f"Control: deviations over the active samples from t_on + {report.options.settle_s:g}"
            " s in the window; T − T_set at the thermocouple's native samples"]


def _footer(report: CampaignReport, table_rows: list[dict[str, Any]]) -> list[str]:
    lines = []
    if report.kind == "rmspe" and report.summary is not None:
        n = report.summary["mean_of_experiments"]["n_experiments"]
        lines.append("POOLED = every used sample of every experiment as one series (lag not "
                     f"defined); MEAN = unweighted mean of the {n} experiments' values")
    if report.kind == "steps":
        empty = [f.id for f in report.files if not f.steps]
        if empty:
            lines.append(f"no n_set step found: {', '.join(empty)}")
    return lines


def _text_table(cols: list[_Col], data: list[dict[str, Any]], *, rule_before: int | None
                ) -> str:
    heads = [c[0] for c in cols]
    units = [f"[{c[1]}]" if c[1] else "" for c in cols]
    cells = [[c[2](r) for c in cols] for r in data]
    widths = [max(len(h), len(u), *(len(row[i]) for row in cells)) if cells
              else max(len(h), len(u)) for i, (h, u) in enumerate(zip(heads, units,
                                                                        strict=True))]

    def line(vals: list[str]) -> str:
        parts = [(v.ljust(w) if c[3] == "<" else v.rjust(w))
                 for v, w, c in zip(vals, widths, cols, strict=True)]
        return "  ".join(parts).rstrip()

    out = [line(heads), line(units), "  ".join("-" * w for w in widths)]
    for i, row in enumerate(cells):
        if rule_before is not None and i == rule_before:
            out.append("  ".join("-" * w for w in widths))
        out.append(line(row))
    return "\n".join(out)


def _markdown(cols: list[_Col], data: list[dict[str, Any]]) -> str:
    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    heads = [esc(f"{c[0]} [{c[1]}]" if c[1] else c[0]) for c in cols]
    align = ["---:" if c[3] == ">" else "---" for c in cols]
    out = ["| " + " | ".join(heads) + " |", "|" + "|".join(align) + "|"]
    for r in data:
        vals = [esc(c[2](r)) for c in cols]
        if r.get("row_type") in _SUMMARY_IDS:
            vals[0] = f"**{vals[0]}**"
        out.append("| " + " | ".join(vals) + " |")
    return "\n".join(out)


def _csv(data: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    if not data:
        return ""
    keys: list[str] = []
    for r in data:
        for k in r:
            if k not in keys:
                keys.append(k)
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in data:
        w.writerow({k: ("" if r.get(k) is None else
                        repr(r[k]) if isinstance(r.get(k), float) else
                        ("true" if r[k] is True else "false" if r[k] is False else r[k]))
                    for k in keys})
    return buf.getvalue()


def format_rows(report: CampaignReport, fmt: str = "table") -> str:
    """The report as text: ``table`` (aligned, two header lines: names and units),
    ``csv`` (the :func:`rows`, full precision), ``json`` (:func:`to_dict`) or
    ``markdown`` (a pipe table with a header row).

    Raises
    ------
    ParameterError
        Unknown *fmt*.
    """
    if fmt not in FORMATS:
        raise ParameterError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if fmt == "json":
        return json.dumps(to_dict(report), indent=2, ensure_ascii=False)
    data = rows(report)
    if fmt == "csv":
        return _csv(data)
    cols = _columns(report)
    n_exp = sum(1 for r in data if r.get("row_type") not in _SUMMARY_IDS)
    rule = n_exp if n_exp < len(data) else None
    if fmt == "markdown":
        body = _markdown(cols, data) if data else "(no experiment reported)"
        foot = _footer(report, data)
        return "\n\n".join(["\n".join(_title(report)), body]
                           + (["\n".join(foot)] if foot else []))
    lines = _title(report)
    if data:
        lines.append(_text_table(cols, data, rule_before=rule))
    else:
        lines.append("(no experiment reported)")
    lines += _footer(report, data)
    return "\n".join(lines)


def describe_file(f: FileReport) -> str:
    """One line about a file: window, phases found, where T̂ came from."""
    src = "weld phase" if f.window_source == "weld_phase" else "--window"
    return (f"{f.id}: window {f.window[0]:.2f}–{f.window[1]:.2f} s ({src}); phases: "
            f"{f.phases.describe()}; {f.replay.get('text', '')}")


# --- figures ----------------------------------------------------------------------------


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
    from . import plots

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


__all__ = [
    "KINDS",
    "FORMATS",
    "RAW_EXTENSIONS",
    "DROPOUT_FACTOR",
    "ReportOptions",
    "Source",
    "FileError",
    "Skipped",
    "PlotSeries",
    "FileReport",
    "CampaignReport",
    "parse_window",
    "check_overrides",
    "folder_logs",
    "collect_paths",
    "find_phases",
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
