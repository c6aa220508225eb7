"""Reporting one file: load it, make sure it has T̂ (:func:`fswlog.analysis.ensure_replay`),
find the weld phase (:func:`fswlog.analysis.phases`), put the thermocouple's native
samples next to T̂ and call :mod:`fswlog.stats` for every number. It computes no
statistic itself: the definitions are in ``docs/statistics.md``; what this module feeds
them is in ``docs/report.md``.

:func:`report_file` is the per-file work of a run (one :class:`Source` and the
:class:`ReportOptions` in, one picklable :class:`FileReport`, :class:`FileError` or
:class:`Skipped` out), top-level so that a process pool can run it.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import analysis, stats
from .. import params as params_mod
from ..analysis import ReplayInfo, ReplayPolicy, ensure_replay
from ..arrays import runs
from ..dataset import PARAM_RECORDS, WeldLog, load
from ..errors import FswlogError, FswlogWarning, InputError, ParameterError
from ..io.suffixes import folder_raw_stem, is_mcap
from ..model.stability import LoopGain, loop_gain_of, replay_loop_gain
from ..phases import Phases, detect_phases_binned
from ..plots import PlotSeries
from ..replay import controller_mode, nominal_period
from . import stream
from .records import (
    KINDS,
    ControlInfo,
    Description,
    FileError,
    FileReport,
    ReportOptions,
    Skipped,
    Source,
    ThermocoupleStats,
    Window,
)
from .tables import format_fixed

#: A gap between two thermocouple samples longer than this many median periods is a
#: dropout.
DROPOUT_FACTOR = 1.5
#: Most points per line in a per-experiment figure (base-clock signals are decimated).
PLOT_MAX_POINTS = 20000

#: Replay flags whose rows the error statistics leave out.
_REPLAY_FLAGS = ("input_held", "step_skipped")
#: The replay output every kind compares with the thermocouple.
_T_HAT = "temperature_hat_replay_c"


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


def thermocouple_dropouts(tc: Thermocouple, window: tuple[float, float],
                          log_span: tuple[float, float], *,
                          factor: float = DROPOUT_FACTOR) -> ThermocoupleStats:
    """Thermocouple samples and dropouts in *window* (data accounting, not a statistic
    of the error).

    The median period is taken over every finite sample of the log. Inside the window
    (cut to the log's span), the gaps between consecutive finite samples — and from the
    window's start to the first one and from the last one to the window's end — that
    are longer than ``factor`` median periods are dropouts. ``thermocouple_dropout_s``
    sums, over the dropouts, the gap minus one median period: the time in which
    samples were due but none arrived.
    """
    t_all = np.asarray(tc.time_s, dtype=float)
    ok = np.isfinite(np.asarray(tc.T_c, dtype=float))
    t = t_all[ok]
    w0, w1 = window
    in_all = (t_all >= w0) & (t_all <= w1)
    d = np.diff(t)
    d = d[d > 0]
    period = float(np.median(d)) if d.size else math.nan
    n_in = int(in_all.sum())
    a, b = max(w0, log_span[0]), min(w1, log_span[1])
    if not (math.isfinite(period) and b > a):
        return ThermocoupleStats(tc.source, n_in, period, 0, 0.0, math.nan)
    tw = t[(t >= a) & (t <= b)]
    gaps = np.diff(np.concatenate(([a], tw, [b])))
    big = gaps > factor * period
    return ThermocoupleStats(tc.source, n_in, period, int(big.sum()),
                             float(np.sum(gaps[big] - period)), float(gaps.max()))


def _flag(replay: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    v = replay.get(name)
    if v is None:
        return None
    v = np.asarray(v, dtype=float)
    return np.isfinite(v) & (v != 0)


def _held_rows(replay: dict[str, np.ndarray], n: int) -> np.ndarray | None:
    """Rows whose step used a held input or was skipped (None if the replay has neither
    flag)."""
    return _any_flag([_flag(replay, k) for k in _REPLAY_FLAGS], n)


def _any_flag(flags: list[np.ndarray | None], n: int) -> np.ndarray | None:
    """Where any of *flags* (boolean, at least *n* long; None: flag absent) is set, over
    the first *n* samples; None if every flag is absent."""
    present = [f for f in flags if f is not None]
    if not present:
        return None
    out = np.zeros(n, dtype=bool)
    for f in present:
        out |= f[:n]
    return out


def _experiment_id(log: WeldLog, path: str) -> str:
    return _experiment_id_of(log.experiment, path)


def _experiment_id_of(exp: params_mod.Experiment | None, path: str) -> str:
    info = exp.experiment if exp is not None else None
    if info is not None and info.id:
        return info.id
    name = os.path.basename(path)
    return folder_raw_stem(name) or (name[:-5] if is_mcap(name) else name)


def _in(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    return (t >= window[0]) & (t <= window[1])


def _description(log: WeldLog, window: tuple[float, float]) -> Description:
    """Alloy, welding speed, axial force (experiment file, else the logged median in the
    window) and the logged n_set range in the window."""
    exp = log.experiment or params_mod.Experiment()
    e = exp.experiment
    m = _in(log.time_s, window)

    def value(key: str) -> tuple[float | None, str | None]:
        val = getattr(e, key)
        if val is not None:
            return val, "experiment"
        if log.has(key):
            v = log.signal(key)[0][m]
            v = v[np.isfinite(v)]
            if v.size:
                return float(np.median(v)), "logged median"
        return None, None

    n_lo = n_hi = None
    if log.has("spindle_speed_set_rpm"):
        v = log.signal("spindle_speed_set_rpm")[0][m]
        v = v[np.isfinite(v)]
        if v.size:
            n_lo, n_hi = float(v.min()), float(v.max())
    speed, speed_src = value("welding_speed_mm_min")
    force, force_src = value("axial_force_n")
    return Description(alloy=e.alloy, joint_type=e.joint_type, simulated=e.simulated,
                       welding_speed_mm_min=speed, welding_speed_source=speed_src,
                       axial_force_n=force, axial_force_source=force_src,
                       n_set_min_rpm=n_lo, n_set_max_rpm=n_hi)


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / PLOT_MAX_POINTS))))


def _spans(t: np.ndarray, active: np.ndarray | None) -> tuple[tuple[float, float], ...]:
    if active is None:
        return ()
    a = np.asarray(active, dtype=float)
    on = np.isfinite(a) & (a != 0)
    return tuple((float(t[s]), float(t[e - 1])) for s, e in runs(on))


def _activity(log: WeldLog) -> np.ndarray | None:
    """controller_active as logged, else the replay's, else None."""
    if log.has("controller_active"):
        return log.signal("controller_active")[0]
    if log.replay and "controller_active_replay" in log.replay:
        return log.replay["controller_active_replay"]
    return None


def _plot_series(log: WeldLog, kind: str, fid: str, tc: Thermocouple, T_hat: np.ndarray,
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


@dataclass(frozen=True, slots=True)
class _Base:
    """What every kind needs: id, phases, window, description, parameters, notes."""

    id: str
    phases: Phases
    window: tuple[float, float]
    window_source: str
    info: Description
    parameters: dict[str, Any]
    notes: list[str]
    sample_period_s: float


def _base(log: WeldLog, path: str, options: ReportOptions) -> _Base:
    if log.n_rows < 2:
        raise InputError(f"has {log.n_rows} sample(s); a report needs at least two",
                         path=path)
    found = analysis.phases(log)
    window, wsrc = resolve_window(options.window, found, log.time_s, path=path)
    # (a truncated file: the reader's warning says what was lost)
    return _Base(id=_experiment_id(log, path), phases=found, window=window,
                 window_source=wsrc, info=_description(log, window),
                 parameters=params_mod.flat(log.experiment or params_mod.Experiment()),
                 notes=[], sample_period_s=log.sample_period_s())


def _policy(options: ReportOptions, mode: str, need: Sequence[str], *,
            recompute: bool = False) -> ReplayPolicy:
    """The report's replay rule: the stored replay if it has *need*, no ``--set`` was
    given and not *recompute*, else a replay in *mode*; a failed replay is the file's
    error."""
    return ReplayPolicy(need=tuple(need), overrides=options.overrides, mode=mode,
                        recompute=recompute)


def _file_report(kind: str, path: str, b: _Base, rinfo: ReplayInfo, thermo: ThermocoupleStats,
                 series: PlotSeries | None, *, error_stats: stats.ErrorStats | None = None,
                 steps: list[stats.StepStats] | None = None,
                 control: stats.ControlStats | None = None,
                 control_T_hat: stats.ControlStats | None = None,
                 control_info: ControlInfo | None = None,
                 observer: LoopGain | None = None) -> FileReport:
    return FileReport(kind=kind, path=path, id=b.id, info=b.info, window=b.window,
                      window_source=b.window_source, phases=b.phases,
                      parameters=b.parameters, replay=rinfo, thermocouple=thermo,
                      notes=b.notes, series=series, error_stats=error_stats,
                      steps=steps or [], control=control, control_T_hat=control_T_hat,
                      control_info=control_info, sample_period_s=b.sample_period_s,
                      observer=observer)


def _loop_gain(log: WeldLog, window: tuple[float, float]) -> LoopGain | None:
    """The observer's largest loop gain and sub-steps N over *window*
    (:func:`fswlog.model.stability.replay_loop_gain`); None if the replay has no
    sensitivity output."""
    sens = (log.replay or {}).get("torque_sensitivity_nm_per_k")
    if sens is None:
        return None
    exp = log.experiment or params_mod.Experiment()
    T_s, _ = nominal_period(exp, log.time_s, log.path)
    sat = (log.replay or {}).get("observer_saturated")
    return replay_loop_gain(exp, T_s, sens, _in(log.time_s, window), sat)


def _left_out_notes(notes: list[str], *, flags: bool, n_before_log: int) -> None:
    """Append what an RMSPE report says about samples it could not judge: no held-input
    flags in the replay, thermocouple samples before the log's first row."""
    if not flags:
        notes.append("the replay has no input_held/step_skipped flags: no sample "
                     "excluded for held inputs")
    if n_before_log:
        notes.append(f"{n_before_log} thermocouple sample(s) before the log's first "
                     "row left out")


def _file_rmspe(log: WeldLog, path: str, options: ReportOptions) -> FileReport:
    tc = thermocouple_samples(log)
    log, rinfo = ensure_replay(log, _policy(options, "off", (_T_HAT,)))
    b = _base(log, path, options)
    rep = log.replay or {}
    T_hat = np.asarray(rep[_T_HAT], dtype=float)
    excl_rows = _held_rows(rep, log.n_rows)
    _left_out_notes(b.notes, flags=excl_rows is not None, n_before_log=tc.n_before_log)
    ill = _flag(rep, "soft_sensor_ill_conditioned")
    sat = _flag(rep, "observer_saturated")
    observer = _loop_gain(log, b.window)
    if observer is not None and observer.warning:
        b.notes.append(observer.warning)
    es = stats.error_statistics(
        tc.time_s, T_hat[tc.rows], tc.T_c, window=b.window,
        exclude=None if excl_rows is None else excl_rows[tc.rows],
        kelvin=options.kelvin,
        ill_conditioned=None if ill is None else ill[tc.rows],
        saturated=None if sat is None else sat[tc.rows])
    thermo = thermocouple_dropouts(tc, b.window, (float(log.time_s[0]), float(log.time_s[-1])))
    series = None
    if options.plot:
        variant = "T + 273.15 K" if options.kelvin else "T in °C"
        sub = (f"RMSPE {format_fixed(es.rmspe_percent, 2)} % ({variant}), mean error "
               f"{format_fixed(es.bias_k, 1)} K, n = {es.n_used}")
        series = _plot_series(log, "rmspe", b.id, tc, T_hat, "T̂ (replay)", excl_rows,
                              b.phases, b.window, subtitle=sub)
    return _file_report("rmspe", path, b, rinfo, thermo, series, error_stats=es,
                        observer=observer)


def _rmspe_stream(path: str, options: ReportOptions) -> FileReport | None:
    """``report rmspe`` of a replayed MCAP file in memory that does not grow with the
    log: two scans that decode only what the report reads (:mod:`.stream`); the same
    numbers, notes and warnings as :func:`_file_rmspe` on the whole file. None when the
    file is not the plain case (:attr:`.stream.Survey.odd`): read it whole."""
    s = stream.survey(path)
    if s.odd is not None or s.bins is None:
        return None
    param_records = {k: v for k, v in s.metadata.items() if k in PARAM_RECORDS}
    exp = (params_mod.from_metadata(param_records, path=path) if param_records
           else params_mod.Experiment())
    e = exp.experiment
    for key in ("welding_speed_mm_min", "axial_force_n"):
        if getattr(e, key) is None and key in s.signals:
            return None  # the description's logged median needs the whole column
    span = np.array([s.t_first, s.t_last])
    found = detect_phases_binned(s.bins, weld_start_s=e.weld_start_s,
                                 weld_end_s=e.weld_end_s)
    window, wsrc = resolve_window(options.window, found, span, path=path)
    j = stream.window_values(s, window)
    if j is None:
        return None
    rec = s.metadata.get("replay", {})
    rinfo = ReplayInfo("stored", rec.get("mode"), "T̂ from the stored replay")
    keep = s.tc_rows >= 0
    tc = Thermocouple(time_s=s.tc_time_s[keep], T_c=s.tc_c[keep], rows=s.tc_rows[keep],
                      source="multi_rate", n_before_log=int((~keep).sum()))

    def at(name: str) -> np.ndarray | None:
        v = s.at_rows.get(name)
        return None if v is None else np.isfinite(v[keep]) & (v[keep] != 0)

    def info(key: str) -> tuple[float | None, str | None]:
        val = getattr(e, key)
        return (val, "experiment") if val is not None else (None, None)

    speed, speed_src = info("welding_speed_mm_min")
    force, force_src = info("axial_force_n")
    desc = Description(alloy=e.alloy, joint_type=e.joint_type, simulated=e.simulated,
                       welding_speed_mm_min=speed, welding_speed_source=speed_src,
                       axial_force_n=force, axial_force_source=force_src,
                       n_set_min_rpm=j.n_set_min_rpm, n_set_max_rpm=j.n_set_max_rpm)
    period = (float(e.sample_period_s) if e.sample_period_s else s.median_step_s)
    b = _Base(id=_experiment_id_of(exp, path), phases=found, window=window,
              window_source=wsrc, info=desc, parameters=params_mod.flat(exp), notes=[],
              sample_period_s=period)
    excl = _any_flag([at(k) for k in _REPLAY_FLAGS], tc.rows.size)
    _left_out_notes(b.notes, flags=excl is not None, n_before_log=tc.n_before_log)
    observer = None
    if "torque_sensitivity_nm_per_k" in s.replay_fields:
        T_s, _ = nominal_period(exp, s.first_times, path)
        observer = loop_gain_of(exp, T_s, j.max_sensitivity_nm_per_k,
                                "observer_saturated" in s.replay_fields and j.saturated)
        if observer.warning:
            b.notes.append(observer.warning)
    T_hat_at = s.at_rows[stream.T_HAT][keep]
    es = stats.error_statistics(
        tc.time_s, T_hat_at, tc.T_c, window=b.window, exclude=excl,
        kelvin=options.kelvin, ill_conditioned=at("soft_sensor_ill_conditioned"),
        saturated=at("observer_saturated"))
    thermo = thermocouple_dropouts(tc, b.window, (s.t_first, s.t_last))
    return _file_report("rmspe", path, b, rinfo, thermo, None, error_stats=es,
                        observer=observer)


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
    log, rinfo = ensure_replay(log, _policy(options, "off", (_T_HAT,)))
    b = _base(log, path, options)
    rep = log.replay or {}
    T_hat = np.array(rep[_T_HAT], dtype=float)
    excl_rows = _held_rows(rep, log.n_rows)
    T = _on_base_clock(log, tc)
    if excl_rows is not None:
        T[excl_rows] = np.nan
        T_hat[excl_rows] = np.nan
    n_set = log.signal("spindle_speed_set_rpm")[0]
    result = stats.step_response(log.time_s, n_set, T, T_hat, window=b.window)
    if not result:
        b.notes.append("no n_set step found in the window")
    thermo = thermocouple_dropouts(tc, b.window, (float(log.time_s[0]), float(log.time_s[-1])))
    series = None
    if options.plot:
        T_plot = np.asarray(rep[_T_HAT], dtype=float)
        series = _plot_series(log, "steps", b.id, tc, T_plot, "T̂ (replay)", excl_rows,
                              b.phases, b.window,
                              step_times=[s.step_time_s for s in result],
                              subtitle=f"{len(result)} n_set step(s)")
    return _file_report("steps", path, b, rinfo, thermo, series, steps=result)


def _file_control(log: WeldLog, path: str, options: ReportOptions, mode: str) -> FileReport:
    exp = log.experiment or params_mod.Experiment()
    c = exp.controller
    tc = thermocouple_samples(log)
    shadow = mode == "shadow"
    # shadow replay of a closed-loop log: its logged T̂ is the online estimate, not
    # the one the replayed controller saw
    closed_log = controller_mode(log, exp) == "closed_loop"
    logged_all = all(log.has(s) for s in ("spindle_speed_set_rpm", "temperature_hat_c",
                                          "controller_active"))
    if shadow or not logged_all:
        need = [_T_HAT, "spindle_speed_set_replay_rpm", "controller_active_replay"]
        log, rinfo = ensure_replay(log, _policy(options, mode, need,
                                                recompute=shadow and closed_log))
    else:
        rinfo = ReplayInfo("none", None,
                           "logged n_set, T̂ and controller_active used (no replay needed)")
    b = _base(log, path, options)
    rep = log.replay or {}
    if logged_all and not shadow and options.overrides:
        b.notes.append("--set does not change the logged n_set and T̂; it changes only the "
                       "experiment values used here (T_set, T_corr, n_min, n_max)")

    def pick(logged: str, replayed: str) -> tuple[np.ndarray, str]:
        if not shadow and log.has(logged):
            return log.signal(logged)[0], "logged"
        if replayed not in rep:
            raise InputError(f"has neither {logged} nor a replay with {replayed}", path=path)
        return np.asarray(rep[replayed], dtype=float), "replay"

    n_set, n_src = pick("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm")
    active, a_src = pick("controller_active", "controller_active_replay")
    if log.has("temperature_hat_c") and not (shadow and closed_log):
        T_hat, th_src = log.signal("temperature_hat_c")[0], "logged"
    else:
        T_hat, th_src = np.asarray(rep[_T_HAT], dtype=float), "replay"
    if log.has("temperature_set_c"):
        T_set: np.ndarray | float = log.signal("temperature_set_c")[0]
        ts_src = "logged"
    elif c.T_set_c is not None:
        T_set, ts_src = float(c.T_set_c), "experiment"
    else:
        raise InputError("no set point: neither a temperature_set_c signal nor "
                         "[controller] T_set_c", path=path)
    T = _on_base_clock(log, tc)

    def performance(T_corr_k: float) -> stats.ControlStats:
        return stats.control_performance(log.time_s, T, T_hat, T_set, active, n_set,
                                         T_corr_k=T_corr_k, n_min_rpm=c.n_min_rpm,
                                         n_max_rpm=c.n_max_rpm, settle_s=options.settle_s,
                                         window=b.window)

    cs = performance(c.T_corr_k)
    cs0 = cs if c.T_corr_k == 0 else performance(0.0)
    label = "shadow: not applied" if shadow else "closed loop"
    if shadow and closed_log:
        b.notes.append("shadow: not applied — closed-loop log replayed with the controller "
                       "not applied; n_set is what this controller would have commanded, "
                       "the plant followed the logged n_set, so T − T_set is not its "
                       "control result")
    elif shadow:
        b.notes.append("shadow: not applied — open-loop log; n_set is what the controller "
                       "would have commanded, the plant did not respond to it, so T − T_set "
                       "is not a control result")
    cinfo = ControlInfo(mode=mode, mode_label=label, controller_applied=not shadow,
                        n_set_source=n_src, T_hat_source=th_src, active_source=a_src,
                        T_set_source=ts_src, settle_s=float(options.settle_s))
    thermo = thermocouple_dropouts(tc, b.window, (float(log.time_s[0]), float(log.time_s[-1])))
    series = None
    if options.plot:
        T_set_arr = (np.full(log.n_rows, float(T_set)) if isinstance(T_set, float)
                     else np.asarray(T_set))
        sub = (f"{label}; T − T_set mean {format_fixed(cs.deviation_T_mean_k, 1)} K, "
               f"max |·| {format_fixed(cs.deviation_T_max_abs_k, 1)} K")
        series = _plot_series(log, "control", b.id, tc, T_hat, f"T̂ ({th_src})", None,
                              b.phases, b.window, n_set=n_set,
                              n_set_label=f"n_set ({'shadow replay' if shadow else n_src})",
                              T_set=T_set_arr, active=active, subtitle=sub)
    return _file_report("control", path, b, rinfo, thermo, series, control=cs,
                        control_T_hat=cs0, control_info=cinfo)


#: Fields no report reads: not decoded, so a long log stays small in memory.
_UNUSED_FIELDS = {
    "/replay": {"process_torque_model_nm", "acceleration_torque_nm", "idle_torque_nm",
                "spindle_torque_model_nm", "torque_error_nm",
                "l1_sigma_hat_rpm", "l1_predictor_c", "l1_filter_output_rpm"},
}


#: Inputs of the replay that no report reads once a stored replay is used.
_REPLAY_ONLY_INPUTS = {"spindle_torque_nm", "axial_force_set_n"}


def _load_for_report(path: str, options: ReportOptions) -> WeldLog:
    """Load only what the report reads: without overrides a stored replay is used, so
    the replay's own inputs need not be decoded; a file without a replay, or whose
    replay lacks an output the report needs (``replay --outputs``), is loaded again in
    full (it is replayed on the fly)."""
    if not is_mcap(path):
        return load(path, overrides=options.overrides, drop=_UNUSED_FIELDS,
                    mapping=options.mapping)
    if options.overrides:
        return load(path, overrides=options.overrides, drop=_UNUSED_FIELDS)
    lean = {**_UNUSED_FIELDS, "/weld": set(_REPLAY_ONLY_INPUTS)}
    log = load(path, drop=lean)
    need = {_T_HAT} | ({"spindle_speed_set_replay_rpm", "controller_active_replay"}
                       if options.kind == "control" else set())
    if log.replay and need <= set(log.replay):
        return log
    return load(path, drop=_UNUSED_FIELDS)  # replayed on the fly: its inputs are needed


def report_file(source: Source | str, options: ReportOptions, *,
                log: WeldLog | None = None) -> FileReport | FileError | Skipped:
    """Report one file: load it (with ``options.overrides``), replay it if needed, and
    evaluate it. A file that cannot be reported comes back as a :class:`FileError` (no
    fswlog error escapes, except :class:`~fswlog.errors.ParameterError` for an unknown
    ``options.kind``). Warnings become notes of the result. Top-level and with
    picklable arguments and results, for a process pool.

    *log*: the file as :func:`fswlog.dataset.load` read it in full (no overrides, and it
    warned nothing), used instead of reading it again — a campaign reports each weld from
    the log it has in memory for the recording; the result is the same.
    """
    src = source if isinstance(source, Source) else Source(os.fspath(source))
    path = src.path
    if options.kind not in KINDS:
        raise ParameterError(f"unknown report kind {options.kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
    if options.mode not in (None, "closed_loop", "shadow"):
        raise ParameterError(f"unknown controller mode {options.mode!r}; expected "
                             "closed_loop or shadow")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if not os.path.exists(path):
                raise InputError("no such file or folder", path=path)
            if os.path.isdir(path):
                raise InputError("is a folder", path=path)
            if options.overrides:
                log = None  # a weld handed over in memory is replayed with the defaults
            lean = (_rmspe_stream(path, options) if log is None and options.kind == "rmspe"
                    and is_mcap(path) and not options.overrides and not options.plot
                    else None)
            if lean is not None:
                result: FileReport | FileError | Skipped = lean
            elif options.kind == "rmspe":
                if log is None:
                    log = _load_for_report(path, options)
                result = _file_rmspe(log, path, options)
            else:
                if log is None:
                    log = _load_for_report(path, options)
                mode = controller_mode(log, log.experiment or params_mod.Experiment())
                if options.kind == "control" and mode != "off" and options.mode:
                    mode = options.mode
                if options.kind == "steps":
                    if mode == "closed_loop":
                        reason = ("closed-loop weld: n_set is the controller's output, not "
                                  "a step schedule")
                        if not src.explicit:
                            return Skipped(path, reason)
                        raise InputError(f"not an open-loop step weld ({reason}); "
                                         "`report control` evaluates it", path=path)
                    result = _file_steps(log, path, options)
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


__all__ = ["DROPOUT_FACTOR", "resolve_window", "Thermocouple", "thermocouple_samples",
           "thermocouple_dropouts", "report_file"]
