"""Data preparation: a weld log (and its replays) as a :class:`~fswlog.view.records.PreparedLog`.

Every canonical signal of the log and every replay output becomes a
:class:`~fswlog.view.records.Series`; a multi-rate signal (the 10 Hz thermocouple) keeps
its native samples, each with the base-clock row it falls in (the last row at or before
its time). Two entities are derived here: ``temperature/error`` (T̂ − T at the
thermocouple samples) and, for a controller replay whose log has no set-point signal,
``temperature/set`` from ``[controller] T_set_c``. The weld phases and controller
switches become :class:`~fswlog.view.records.Event` items.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Sequence
from typing import cast

import numpy as np

from .. import params as params_mod
from ..analysis import Fallback, ReplayPolicy, ensure_replay
from ..analysis import phases as analysis_phases
from ..arrays import runs
from ..dataset import WeldLog, load
from ..errors import FswlogError, FswlogWarning, warn
from ..phases import Phases
from ..signals import LOG_SIGNALS, REPLAY_SIGNALS
from . import streamed
from .compare import CompareSpec, Variant, variants
from .detail import DEFAULT_DETAIL, Detail, reduce, steps_note
from .documents import info_markdown, parameters_markdown
from .paths import TEMPERATURE_ERROR, TEMPERATURE_SET_PARAM, experiment_root
from .records import Event, PreparedLog, ReplaySource, Series, phase_events, rows_of, series_of
from .styles import PANEL_BY_KEY


def _thermocouple(log: WeldLog) -> tuple[np.ndarray, np.ndarray] | None:
    """(times [s], T [°C]) of the thermocouple: its native samples, else the base-clock
    column; None when the log has none."""
    if "temperature_c" in log.sparse:
        t, v = log.sparse["temperature_c"]
    elif "temperature_c" in log.signals:
        t, v = log.time_s, log.signals["temperature_c"]
    else:
        return None
    return np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64)


def _replay_series(log: WeldLog, replay: dict[str, np.ndarray], variant: Variant | None,
                   variant_index: int, rows: np.ndarray) -> list[Series]:
    """The replay outputs of *replay* on the base clock (*rows*: ``arange(n_rows)``, shared
    with the log's series), and T̂ − T at the thermocouple samples inside the log."""
    out = []
    clocks: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # one (time, rows) per length

    def clock(n: int) -> tuple[np.ndarray, np.ndarray]:
        # the same array objects for every series of one length: pickled once
        if n not in clocks:
            clocks[n] = ((log.time_s, rows) if n == log.n_rows
                         else (log.time_s[:n], rows[:n]))
        return clocks[n]

    for s in REPLAY_SIGNALS[1:]:
        if s.name in replay:
            v = np.asarray(replay[s.name], dtype=np.float64)
            n = min(len(v), log.n_rows)
            t_n, rows_n = clock(n)
            out.append(series_of(s, t_n, rows_n, v[:n], variant, variant_index,
                                  replayed=True))
    tc = _thermocouple(log)
    if tc is not None and "temperature_hat_replay_c" in replay:
        t, v = tc
        r = rows_of(log.time_s, t)
        keep = r >= 0
        t_hat = np.asarray(replay["temperature_hat_replay_c"], dtype=np.float64)
        r, t, v = r[keep], t[keep], v[keep]
        keep = r < len(t_hat)
        r, t, v = r[keep], t[keep], v[keep]
        out.append(series_of(TEMPERATURE_ERROR, t, r, t_hat[r] - v, variant, variant_index,
                              replayed=True))
    return out


def _obtain_replay(log: WeldLog, *, recompute: bool, mode: str | None, engine: str,
                   explicit: bool) -> tuple[dict[str, np.ndarray] | None, ReplaySource,
                                             str | None, list[str]]:
    """(replay outputs, source, mode, notes) through the shared
    :func:`fswlog.analysis.ensure_replay`: the stored replay unless *recompute*
    (overrides given) or a *mode* is asked for; a failed controller replay falls back to
    the twin alone, and — for a file nobody asked anything special of (*explicit*
    false) — to the logged signals only."""
    fallback: Fallback = "raise" if mode is not None else "twin" if explicit else "twin_or_stored"
    policy = ReplayPolicy(recompute=recompute or mode is not None, mode=mode, engine=engine,
                          fallback=fallback, complete=True)
    work, info = ensure_replay(log, policy)
    source = cast(ReplaySource, info.source)
    return work.replay or None, source, info.mode, list(info.notes)


def _detect_phases(log: WeldLog) -> Phases | None:
    """The weld phases of *log*, its warnings repeated with the file named; None (and a
    warning) when they are not found."""

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FswlogWarning)
        try:
            phases: Phases | None = analysis_phases(log)
        except FswlogError as err:
            phases = None
            failure = err.message
    for w in caught:  # again, with the file named
        msg = w.message.message if isinstance(w.message, FswlogWarning) else str(w.message)
        warn(msg, path=log.path)
    if phases is None:
        warn(f"weld phases not found: {failure}", path=log.path)
    return phases


def _switches(flag: np.ndarray) -> list[tuple[int, bool]]:
    """Rows where a 0/1 flag switches on (True) or off (False); a flag still on at the
    end has no off row."""
    a = np.asarray(flag, dtype=float)
    out: list[tuple[int, bool]] = []
    for start, stop in runs(np.isfinite(a) & (a != 0)):
        out.append((start, True))
        if stop < len(a):
            out.append((stop, False))
    return out


def _events(log: WeldLog, phases: Phases | None, replay: dict[str, np.ndarray] | None,
            mode: str | None) -> list[Event]:
    """The phase boundaries and the controller's on/off switches (the logged flag, else
    the replay's), by time."""
    t = log.time_s
    ev: list[Event] = []

    def row_at(x: float) -> int:
        return max(0, min(log.n_rows - 1, int(np.searchsorted(t, x, side="left"))))

    ev += phase_events(phases, row_at)
    flag: np.ndarray | None = None
    if log.has("controller_active"):
        flag, who = log.signal("controller_active")[0], "logged"
    elif replay and "controller_active_replay" in replay:
        flag = replay["controller_active_replay"]
        who = "replay, shadow: not applied" if mode == "shadow" else "replay"
    if flag is not None and log.n_rows:
        for i, on in _switches(flag[: log.n_rows]):
            ev.append(Event(float(t[i]), i, f"controller {'on' if on else 'off'} ({who})",
                            "CONTROL"))
    ev.sort(key=lambda e: (e.time_s, e.row))
    return ev


def prepare(log: WeldLog, *, overrides: Sequence[str] = (), compare: CompareSpec = None,
            mode: str | None = None, engine: str = "compiled",
            detail: Detail = DEFAULT_DETAIL) -> PreparedLog:
    """Everything to show of one weld log, as a :class:`PreparedLog`.

    The stored replay is used as it is unless *overrides* (``section.key=value``) or a
    *mode* is given: then, or when the log has no replay, the log is replayed with
    :func:`fswlog.replay.replay_log`. If the automatic replay cannot run the controller
    (no set point), the twin is replayed alone; if the twin cannot run either, the logged
    signals are shown alone (both with a warning). Each *compare* variant is a further
    replay with its parameter set, logged with the variant's suffix. A long log's series
    are reduced as *detail* says (:func:`fswlog.view.detail.reduce`); what was left out
    is in the notes.

    *log* itself is not modified.

    Raises
    ------
    ParameterError
        A bad override or compare text.
    InputError
        A replay that was asked for (overrides, mode, compare) cannot run.
    """
    compared = variants(compare)
    if mode is not None and mode == "auto":
        mode = None
    exp = log.experiment or params_mod.Experiment()
    if overrides:
        exp = params_mod.with_overrides(exp, list(overrides))
    log = dataclasses.replace(log, experiment=exp)
    root = experiment_root(log)
    title = str(exp.experiment.id or root)
    explicit = bool(overrides or compared or mode)
    replay, source, rmode, notes = _obtain_replay(log, recompute=bool(overrides), mode=mode,
                                                  engine=engine, explicit=explicit)
    series: list[Series] = []
    rows = np.arange(log.n_rows, dtype=np.int64)
    for s in LOG_SIGNALS[1:]:
        if s.name in log.signals:
            series.append(series_of(s, log.time_s, rows, log.signals[s.name]))
        elif s.name in log.sparse:
            t, v = log.sparse[s.name]
            series.append(series_of(s, t, rows_of(log.time_s, np.asarray(t, float)), v))
    if (replay and rmode in ("closed_loop", "shadow") and not log.has("temperature_set_c")
            and exp.controller.T_set_c is not None):
        series.append(series_of(TEMPERATURE_SET_PARAM, log.time_s, rows,
                                 np.full(log.n_rows, float(exp.controller.T_set_c)),
                                 name="T_set ([controller] T_set_c)"))
    if replay:
        series += _replay_series(log, replay, None, 0, rows)
    for i, var in enumerate(compared):
        vexp = params_mod.with_overrides(exp, [var.assignment])
        vlog = dataclasses.replace(log, experiment=vexp, replay=None)
        vrep, _src, _m, vnotes = _obtain_replay(vlog, recompute=True, mode=mode or rmode,
                                                engine=engine, explicit=True)
        notes += [f"{var.assignment}: {n}" for n in vnotes]
        series += [s for s in _replay_series(log, vrep or {}, var, i, rows)
                   if PANEL_BY_KEY[s.panel].place == "main"]
    kept, reduced = reduce(series, log.n_rows, detail)
    notes += reduced or [n for n in (steps_note(series, kept),) if n]
    phases = _detect_phases(log) if log.n_rows >= 2 else None
    return PreparedLog(
        root=root, title=title, path=log.path, n_rows=log.n_rows, series=kept,
        events=tuple(_events(log, phases, replay, rmode)),
        info_md=info_markdown(log, root, source=source, mode=rmode, notes=notes,
                              phases=phases, variants=compared, overrides=overrides),
        parameters_md=parameters_markdown(exp, title),
        replay_source=source, replay_mode=rmode, variants=compared,
        weld_window=None if phases is None else (float(phases.weld[0]),
                                                 float(phases.weld[1])),
        notes=tuple(notes), reduced=reduced)


def prepare_file(path: str | os.PathLike[str], *, meta: str | None = None,
                 overrides: Sequence[str] = (), compare: CompareSpec = None,
                 mode: str | None = None, engine: str = "compiled",
                 mapping: str | None = None, detail: Detail = DEFAULT_DETAIL) -> PreparedLog:
    """Load *path* (MCAP or a raw log with the MAP file *mapping*, default its own:
    :func:`fswlog.dataset.load`) and :func:`prepare` it. A plain top-level function with
    picklable arguments and result, for a process pool.

    A long MCAP log that can be read block by block (:func:`fswlog.view.streamed.plan`)
    is not loaded here: the result then holds the plan only (``PreparedLog.plan``), and
    :func:`fswlog.view.recording.log_prepared` reads and sends it, in memory that does
    not grow with the log (the same recording)."""
    sp = streamed.plan(path, meta=meta, overrides=tuple(overrides), compare=compare,
                       mode=None if mode == "auto" else mode, engine=engine, detail=detail)
    if sp is not None:
        return streamed.planned(sp)
    log = load(path, meta=meta, mapping=mapping)
    return prepare(log, overrides=overrides, compare=compare, mode=mode, engine=engine,
                   detail=detail)
