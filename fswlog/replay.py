"""Replay of a weld log: the twin (spec §4) and, on closed-loop or shadow logs, the L1
controller (§5, §6) over the logged inputs, per spec §7.

This module prepares the inputs (clock check, optional resampling, controller mode),
calls :func:`fswlog.engine.run`, compares with what the real-time system logged and
writes the result. The arithmetic itself lives in :mod:`fswlog.engine` and
:mod:`fswlog.model`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from typing import IO, Any

import numpy as np
from mcap.records import Attachment

from . import __version__, schema
from . import engine as eng
from . import params as params_mod
from .dataset import (
    BASE_TOPIC,
    PARAM_RECORDS,
    REPLAY_TOPIC,
    WeldLog,
    check_not_input,
    load,
    sidecar_toml,
    write_mcap,
    zero_order_hold,
)
from .errors import FswlogError, InputError, ParameterError, VerificationError
from .io.suffixes import is_mcap, log_stem
from .mcap import (
    FSWLOG_SCHEMAS,
    ChannelInfo,
    McapContents,
    ScanHooks,
    Writer,
    read_attachments,
    scan,
)
from .model import stability
from .outputs import atomic_output, check_unique_outputs
from .parallel import Jobs, Progress, map_files
from .signals import (
    CONTROLLER_OUTPUTS,
    CONTROLLER_REQUIRED,
    LOG_SIGNALS,
    MAIN_REPLAY_OUTPUTS,
    REPLAY_BY_NAME,
    REPLAY_SIGNALS,
    TWIN_REQUIRED,
)

#: Largest allowed deviation of a time step from the nominal period, as a fraction of
#: the period, before a log counts as non-uniform (jitter is fine, a missing sample is not).
JITTER_TOLERANCE = 0.25

MODES = ("off", "closed_loop", "shadow")

#: ``--resample`` may make at most this many times the log's rows, or
#: :data:`RESAMPLE_MIN_LIMIT` rows if that is more: a longer uniform clock means a gap
#: too long to fill (or a wrong sample period), and would not fit in memory.
RESAMPLE_MAX_FACTOR = 10
RESAMPLE_MIN_LIMIT = 1_000_000


@dataclass
class Timebase:
    """The clock a replay runs on."""

    sample_period_s: float
    source: str  # "experiment" or "median step"
    resampled: bool = False
    resampled_rows: int = 0
    worst_step_s: float | None = None
    worst_step_at_s: float | None = None


@dataclass
class ReplayReport:
    """What a replay did: everything the command prints and the metadata records."""

    mode: str
    timebase: Timebase
    engine: str
    n_steps: int
    held_steps: int
    skipped_steps: int
    zoh_held: dict[str, int] = field(default_factory=dict)
    online_max_abs_diff_c: float | None = None
    warnings: list[str] = field(default_factory=list)
    #: observer sub-steps N per sample and the largest loop gain (spec §9)
    substeps: int = 1
    loop_gain_max: float | None = None

    def record(self) -> dict[str, str]:
        """The ``replay`` metadata record (str → str)."""
        sections = "1,2,3,4,7" if self.mode == "off" else "1,2,3,4,5,6,7"
        rec = {
            "spec": params_mod.SPEC_ID,
            "spec_sections": sections,
            "fswlog_version": __version__,
            "mode": self.mode,
            "controller_applied": "true" if self.mode == "closed_loop" else "false",
            "engine": self.engine,
            "sample_period_s": repr(self.timebase.sample_period_s),
            "sample_period_source": self.timebase.source,
            "resampled": "true" if self.timebase.resampled else "false",
            "steps": str(self.n_steps),
            "held_input_steps": str(self.held_steps),
            "skipped_steps": str(self.skipped_steps),
        }
        if self.zoh_held:
            rec["zero_order_hold_rows"] = ",".join(f"{k}={v}" for k, v in self.zoh_held.items())
        if self.online_max_abs_diff_c is not None:
            rec["online_temperature_hat_max_abs_diff_c"] = repr(self.online_max_abs_diff_c)
        g = self.loop_gain_max
        if self.substeps != 1 or (g is not None and g >= stability.WARN_GAIN):
            # spec §9; left out where §4 ran unchanged and stable (records stay as before)
            rec["observer_substeps"] = str(self.substeps)
            rec["observer_loop_gain_max"] = repr(g)
        return rec


#: Rows used to estimate the nominal period when the experiment does not give it; the
#: streaming replay sees the same rows first, so both paths agree to the bit.
PERIOD_ESTIMATE_ROWS = 65536

#: The shortest sample period estimated from the timestamps: MCAP's log-time resolution
#: [s]. A shorter step (a denormal 5e-324 s, say) is not a weld log's clock.
MIN_PERIOD_S = 1e-9

#: Rows per block of the streaming replay (the blocks the reader delivers are gathered to
#: at least this many rows; fewer, larger blocks only cost copies). Without
#: ``[experiment] sample_period_s`` the first block is at least
#: :data:`PERIOD_ESTIMATE_ROWS` rows, so the period estimate sees the same rows as the
#: in-memory replay's.
STREAM_BLOCK_ROWS = 16384

#: How a replay output is written (:class:`fswlog.mcap.Writer` options): no message
#: indexes (optional in MCAP; chunk indexes, statistics and summary offsets stay) and
#: zstd level -1 (the noisy float mantissas do not compress at any level; on the main
#: outputs -1 costs 10-40 % less CPU than 1 for < 1 % more bytes). Measured in
#: ``docs/architecture.md``.
REPLAY_LAYOUT: dict[str, Any] = {"message_indexes": False, "level": -1}

#: The named output sets of ``--outputs`` (besides a list of output names).
OUTPUT_SETS = ("main", "all")

#: What a replay writes unless told otherwise (:data:`fswlog.signals.MAIN_REPLAY_OUTPUTS`).
DEFAULT_OUTPUTS = "main"

#: A replay's output selection: ``"main"``, ``"all"`` or output names.
Outputs = str | tuple[str, ...] | list[str]


@dataclass(frozen=True, slots=True)
class OutputSelection:
    """The replay outputs a file gets: :attr:`label` as recorded in the ``/replay``
    channel's ``outputs`` metadata (``main``, ``all`` or the names, comma-separated) and
    :attr:`names` in schema order (``time_s`` is always written and not listed)."""

    label: str
    names: tuple[str, ...]

    def for_mode(self, mode: str) -> tuple[str, ...]:
        """The names a replay in *mode* writes: a twin-only replay has no controller
        outputs."""
        return tuple(n for n in self.names if mode != "off" or n not in CONTROLLER_OUTPUTS)


def select_outputs(outputs: Outputs | None = None) -> OutputSelection:
    """The replay outputs *outputs* asks for: ``"main"`` (the default,
    :data:`fswlog.signals.MAIN_REPLAY_OUTPUTS`), ``"all"`` (every replay output), or
    canonical output names (a sequence, or one comma-separated text).

    Raises
    ------
    ParameterError
        An unknown name, or no name at all.
    """
    if outputs is None:
        outputs = DEFAULT_OUTPUTS
    if isinstance(outputs, str):
        if outputs.strip() in OUTPUT_SETS:
            key = outputs.strip()
            wanted = (set(MAIN_REPLAY_OUTPUTS) if key == "main"
                      else {s.name for s in REPLAY_SIGNALS[1:]})
            return OutputSelection(key, tuple(s.name for s in REPLAY_SIGNALS[1:]
                                              if s.name in wanted))
        outputs = [p for p in outputs.split(",")]
    asked = [str(p).strip() for p in outputs]
    asked = [p for p in asked if p and p != "time_s"]
    unknown = [p for p in asked if p not in REPLAY_BY_NAME]
    if unknown:
        raise ParameterError(
            f"unknown replay output(s) {', '.join(unknown)}: give main, all or names of "
            f"{', '.join(s.name for s in REPLAY_SIGNALS[1:])}")
    if not asked:
        raise ParameterError("no replay output named: give main, all or output names")
    names = tuple(s.name for s in REPLAY_SIGNALS[1:] if s.name in set(asked))
    for key in OUTPUT_SETS:
        if names == select_outputs(key).names:
            return OutputSelection(key, names)
    return OutputSelection(",".join(names), names)


def full_outputs(mode: str) -> tuple[str, ...]:
    """Every output a replay in *mode* writes with ``--outputs all``."""
    return select_outputs("all").for_mode(mode)


def _outputs_metadata(sel: OutputSelection) -> dict[str, str]:
    """The ``/replay`` channel's metadata naming the output selection."""
    return {"outputs": sel.label}


def nominal_period(exp: params_mod.Experiment | None, time_s: np.ndarray,
                   path: str | None = None) -> tuple[float, str]:
    """The nominal sample period T_s (spec §1) and where it came from.

    ``[experiment] sample_period_s`` if given; else the mean step of the first
    :data:`PERIOD_ESTIMATE_ROWS` samples when they are uniform (the median of jittery
    steps is not the nominal period), else their median step.

    Raises
    ------
    InputError
        For fewer than two samples, or an estimate below :data:`MIN_PERIOD_S`.
    """
    if exp is not None and exp.experiment.sample_period_s:
        return float(exp.experiment.sample_period_s), "experiment"
    t = time_s[:PERIOD_ESTIMATE_ROWS]
    if len(t) < 2:
        raise InputError("needs at least two samples to know its sample period", path=path)
    d = np.diff(t)
    med = float(np.median(d))
    if np.all(np.abs(d - med) <= JITTER_TOLERANCE * med):
        ts, source = float((t[-1] - t[0]) / (len(t) - 1)), "mean step"
    else:
        ts, source = med, "median step"
    if not ts >= MIN_PERIOD_S:
        raise InputError(f"time_s steps by {ts!r} s ({source}), less than MCAP's 1 ns "
                         "log-time resolution: not a sample period; is the time column "
                         "in seconds?", path=path, where="column 'time_s'")
    return ts, source


class ClockCheck:
    """Uniformity of the timestamps, block by block (the worst step is kept)."""

    def __init__(self, ts: float, source: str, path: str | None) -> None:
        self.ts, self.source, self.path = ts, source, path
        self.last: float | None = None
        self.rows = 0
        self.worst: tuple[float, float, int, float] | None = None  # dev, step, row, time

    def feed(self, t: np.ndarray) -> None:
        if len(t) == 0:
            return
        tt = t if self.last is None else np.concatenate([[self.last], t])
        if len(tt) >= 2:
            d = np.diff(tt)
            dev = np.abs(d - self.ts)
            i = int(np.argmax(dev))
            row = self.rows + i - (0 if self.last is None else 1)
            if self.worst is None or dev[i] > self.worst[0]:
                self.worst = (float(dev[i]), float(d[i]), row, float(tt[i]))
        self.rows += len(t)
        self.last = float(t[-1])

    def ok(self) -> bool:
        return self.worst is None or self.worst[0] <= JITTER_TOLERANCE * self.ts

    def error(self) -> InputError:
        _dev, step, row, time_at = self.worst  # type: ignore[misc]
        return InputError(
            f"timestamps are not uniform at the sample period {self.ts:g} s ({self.source}): "
            f"worst step {step:.6g} s at t = {time_at:.6g} s (row {row + 1} → {row + 2}); "
            "use --resample to put the log on a uniform clock by zero-order hold",
            path=self.path)


def check_timebase(log: WeldLog, *, resample: bool = False) -> tuple[WeldLog, Timebase]:
    """Check that the log is on a uniform clock at its nominal period; with *resample*,
    put it on one by zero-order hold instead of refusing it.

    Raises
    ------
    InputError
        Non-uniform timestamps (the message shows the worst step) without *resample*.
    """
    ts, source = nominal_period(log.experiment, log.time_s, log.path)
    tb = Timebase(sample_period_s=ts, source=source)
    if log.n_rows < 2:
        return log, tb
    clock = ClockCheck(ts, source, log.path)
    clock.feed(log.time_s)
    _dev, tb.worst_step_s, _row, tb.worst_step_at_s = clock.worst  # type: ignore[misc]
    if clock.ok():
        return log, tb
    if not resample:
        raise clock.error()
    return resample_log(log, ts), tb_resampled(tb, log, ts)


def tb_resampled(tb: Timebase, log: WeldLog, ts: float) -> Timebase:
    tb.resampled = True
    tb.resampled_rows = resampled_rows(log, ts)
    return tb


def resampled_rows(log: WeldLog, ts: float) -> int:
    """Rows of the log on the uniform clock t0 + k·T_s.

    Raises
    ------
    InputError
        When that is more than :data:`RESAMPLE_MAX_FACTOR` times the log's rows (and more
        than :data:`RESAMPLE_MIN_LIMIT`): a gap too long to fill, or a wrong period.
    """
    span = float(log.time_s[-1] - log.time_s[0])
    n = np.floor(span / ts + 1e-9) + 1
    limit = max(RESAMPLE_MAX_FACTOR * log.n_rows, RESAMPLE_MIN_LIMIT)
    if not n <= limit:
        d = np.diff(log.time_s)
        i = int(np.argmax(d))
        raise InputError(
            f"cannot resample: {span:.6g} s at the sample period {ts:g} s would be {n:.6g} "
            f"rows from {log.n_rows}; the longest gap is {float(d[i]):.6g} s at t = "
            f"{float(log.time_s[i]):.6g} s (row {i + 1} → {i + 2}): cut the log there, or "
            "set [experiment] sample_period_s", path=log.path)
    return int(n)


def resample_log(log: WeldLog, ts: float) -> WeldLog:
    """The log on the uniform clock t0 + k·T_s by zero-order hold (every channel).

    Raises
    ------
    InputError
        When the uniform clock would hold far more rows than the log (see
        :func:`resampled_rows`).
    """
    t0 = float(log.time_s[0])
    n = resampled_rows(log, ts)
    t = t0 + np.arange(n) * ts
    out = WeldLog(time_s=t, experiment=log.experiment, metadata=dict(log.metadata),
                  path=log.path)
    for name, v in log.signals.items():
        out.signals[name], _ = zero_order_hold(t, log.time_s, v)
    out.sparse = dict(log.sparse)
    for name, v in log.extra.items():
        out.extra[name], _ = zero_order_hold(t, log.time_s, v)
    return out


def controller_mode(log: WeldLog, exp: params_mod.Experiment) -> str:
    """``closed_loop`` (the log holds controller_active or the experiment enables the
    controller), ``shadow`` (open-loop log whose experiment has a controller set point)
    or ``off``."""
    return mode_for({s for s in (*log.signals, *log.sparse)}, exp)


def mode_for(signals: set[str], exp: params_mod.Experiment) -> str:
    """The replay mode a log calls for: ``closed_loop`` (a controller-active signal or an
    enabled controller), ``shadow`` (a set point without the loop) or ``off``."""
    if "controller_active" in signals or exp.controller.enabled:
        return "closed_loop"
    if exp.controller.T_set_c is not None or "temperature_set_c" in signals:
        return "shadow"
    return "off"


def _compare(a: np.ndarray, b: np.ndarray, tolerance: float) -> tuple[float, np.ndarray]:
    both_nan = np.isnan(a) & np.isnan(b)
    diff = np.where(both_nan, 0.0, np.abs(a - b))
    diff = np.where(np.isnan(diff), np.inf, diff)
    return (float(diff.max()) if len(diff) else 0.0), np.flatnonzero(diff > tolerance)


def verify_pairs(present: set[str], controller: bool) -> list[tuple[str, str]]:
    """(logged, replayed) signal pairs a verification compares: the controller command
    (when the controller was replayed) and the online T̂, as far as the log has them."""
    pairs = []
    if controller and "spindle_speed_set_rpm" in present:
        pairs.append(("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm"))
    if "temperature_hat_c" in present:
        pairs.append(("temperature_hat_c", "temperature_hat_replay_c"))
    return pairs


@dataclass(frozen=True, slots=True)
class SignalCheck:
    """One logged signal against its replay."""

    replayed: str  # the replay output it is compared with
    max_abs_diff: float
    first_step: int | None  # first step deviating more than the tolerance
    first_time_s: float | None  # its time [s]
    steps_differing: int

    def as_dict(self) -> dict[str, float | int | None]:
        return {"max_abs_diff": self.max_abs_diff, "first_step": self.first_step,
                "first_time_s": self.first_time_s, "steps_differing": self.steps_differing}


@dataclass(frozen=True, slots=True)
class VerifyResult:
    """What a verification found: per logged signal, the largest absolute deviation
    from the replay and where it first exceeds *tolerance*."""

    tolerance: float
    signals: dict[str, SignalCheck]
    path: str | None = None

    @property
    def ok(self) -> bool:
        return all(c.first_step is None for c in self.signals.values())

    def as_dict(self) -> dict[str, Any]:
        """The JSON form (``fswlog replay --format json``)."""
        return {"tolerance": self.tolerance,
                "signals": {k: c.as_dict() for k, c in self.signals.items()}, "ok": self.ok}

    def error(self) -> VerificationError | None:
        """The error a failed verification raises (None if it passed)."""
        failed = [f"{a} differs from {c.replayed} at {c.steps_differing} step(s); first at "
                  f"step {c.first_step} (t = {c.first_time_s:.6g} s), largest deviation "
                  f"{c.max_abs_diff:.6g}" for a, c in self.signals.items()
                  if c.first_step is not None]
        if not failed:
            return None
        return VerificationError("; ".join(failed) + f" (tolerance {self.tolerance:g})",
                                 path=self.path)


class _Verifier:
    """Compares logged signals with their replay block by block (steps counted from
    the first block)."""

    def __init__(self, pairs: list[tuple[str, str]], tolerance: float,
                 path: str | None) -> None:
        self.pairs, self.tolerance, self.path = pairs, tolerance, path
        self.checks = {a: SignalCheck(b, 0.0, None, None, 0) for a, b in pairs}

    def feed(self, step0: int, time_s: np.ndarray, logged: Mapping[str, np.ndarray],
             replayed: Mapping[str, np.ndarray]) -> None:
        for a, b in self.pairs:
            mx, bad = _compare(logged[a], replayed[b], self.tolerance)
            c = self.checks[a]
            first_step, first_time = c.first_step, c.first_time_s
            if len(bad) and first_step is None:
                first_step, first_time = step0 + int(bad[0]), float(time_s[bad[0]])
            self.checks[a] = SignalCheck(b, max(c.max_abs_diff, mx), first_step, first_time,
                                         c.steps_differing + int(len(bad)))

    def result(self) -> VerifyResult:
        """The verification (InputError when there is nothing to compare)."""
        if not self.pairs:
            raise InputError("nothing to verify: the log has neither a logged controller "
                             "command with a controller replay nor a logged temperature_hat_c",
                             path=self.path)
        return VerifyResult(self.tolerance, dict(self.checks), self.path)


class BlockReplay:
    """Replays blocks of consecutive base-clock rows, carrying the engine state, the
    controller schedule offset and the verify / online-T̂ comparisons across blocks."""

    def __init__(self, exp: params_mod.Experiment, ts: float, mode: str, engine: str,
                 present: set[str], path: str | None, *, verifier: _Verifier | None = None,
                 ) -> None:
        if mode not in MODES:
            raise InputError(f"unknown replay mode {mode!r}")
        missing = [s for s in TWIN_REQUIRED if s not in present]
        if missing:
            raise InputError(f"cannot replay: missing signal(s) {', '.join(missing)}",
                             path=path)
        self.exp, self.ts, self.mode, self.engine = exp, ts, mode, engine
        self.warnings: list[str] = []
        if mode != "off":
            if "spindle_speed_set_rpm" not in present:
                if mode == "closed_loop":
                    raise InputError("cannot replay the controller: missing signal "
                                     f"{CONTROLLER_REQUIRED[0]}", path=path)
                self.warnings.append("no spindle_speed_set_rpm: the shadow controller starts "
                                     "from the measured speed")
            if "temperature_set_c" not in present and exp.controller.T_set_c is None:
                raise InputError("cannot replay the controller: no temperature_set_c signal "
                                 "and no [controller] T_set_c", path=path)
        self.state: eng.ReplayState | None = None
        self.k = 0
        self.held = 0
        self.skipped = 0
        self.online_max: float | None = None
        self.verifier = verifier
        info = exp.experiment
        self.gain_window = ((info.weld_start_s, info.weld_end_s)
                            if info.weld_start_s is not None and info.weld_end_s is not None
                            else None)
        self.sens_max = math.nan
        self.saturated = False

    def block(self, cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        n = len(cols["time_s"])
        ctrl = self.mode != "off"
        n_set = cols.get("spindle_speed_set_rpm")
        active = None
        if ctrl:
            if n_set is None:
                n_set = cols["spindle_speed_rpm"]
            active = eng.controller_schedule(n, self.ts, self.exp,
                                             logged_active=cols.get("controller_active"),
                                             step_offset=self.k)
        inputs = eng.ReplayInputs(
            spindle_torque_nm=cols["spindle_torque_nm"],
            spindle_speed_rpm=cols["spindle_speed_rpm"],
            axial_force_n=cols["axial_force_n"],
            spindle_speed_set_rpm=n_set if ctrl else None,
            controller_active=active,
            temperature_set_c=cols.get("temperature_set_c") if ctrl else None,
        )
        res = eng.run(inputs, self.exp, self.ts, controller=ctrl, engine=self.engine,
                      state=self.state)
        self.state = res.state
        self.held += res.held_steps
        self.skipped += res.skipped_steps
        out = dict(res.outputs)
        if "temperature_hat_c" in cols:
            diff = np.abs(out["temperature_hat_replay_c"] - cols["temperature_hat_c"])
            finite = diff[np.isfinite(diff)]
            if len(finite):
                m = float(finite.max())
                self.online_max = m if self.online_max is None else max(self.online_max, m)
        if self.verifier is not None:
            self.verifier.feed(self.k, cols["time_s"], cols, out)
        self._track_gain(cols["time_s"], out)
        self.k += n
        return out

    def _track_gain(self, t: np.ndarray, out: Mapping[str, np.ndarray]) -> None:
        """Largest |∂M_p/∂T| and any clamp over the weld phase (the experiment's
        weld_start_s–weld_end_s; the whole log without them), for the loop gain."""
        rows = (np.ones(len(t), dtype=bool) if self.gain_window is None
                else (t >= self.gain_window[0]) & (t <= self.gain_window[1]))
        s = out["torque_sensitivity_nm_per_k"][rows]
        s = s[np.isfinite(s)]
        if s.size:
            top = float(s.max())
            self.sens_max = top if math.isnan(self.sens_max) else max(self.sens_max, top)
        self.saturated = self.saturated or bool(np.any(out["observer_saturated"][rows] == 1.0))

    def stability(self) -> stability.LoopGain:
        """The observer's loop gain over the weld phase; its warning joins the replay's."""
        lg = stability.loop_gain_of(self.exp, self.ts, self.sens_max, self.saturated)
        if lg.warning and lg.warning not in self.warnings:
            self.warnings.append(lg.warning)
        return lg


def replay_log(log: WeldLog, *, engine: str = "compiled", resample: bool = False,
               mode: str | None = None) -> tuple[WeldLog, ReplayReport]:
    """Replay *log* (in memory) with its experiment's parameters; returns the log with
    its ``replay`` outputs filled in and a report."""
    exp = log.experiment or params_mod.Experiment()
    missing = [s for s in TWIN_REQUIRED if not log.has(s)]
    if missing:
        raise InputError(f"cannot replay: missing signal(s) {', '.join(missing)}", path=log.path)
    log, tb = check_timebase(log, resample=resample)
    mode = mode or controller_mode(log, exp)
    cols, zoh_all = log.on_base_clock(include_replay=False, include_extra=False)
    used = set(TWIN_REQUIRED) | ({"spindle_speed_set_rpm", "controller_active",
                                  "temperature_set_c"} if mode != "off" else set())
    zoh_held = {k: v for k, v in zoh_all.items() if k in used}
    sess = BlockReplay(exp, tb.sample_period_s, mode, engine, set(cols), log.path)
    log.replay = sess.block(cols)
    lg = sess.stability()
    rep = ReplayReport(mode=mode, timebase=tb, engine=engine, n_steps=log.n_rows,
                       held_steps=sess.held, skipped_steps=sess.skipped,
                       zoh_held=zoh_held, warnings=sess.warnings,
                       online_max_abs_diff_c=sess.online_max, substeps=lg.substeps,
                       loop_gain_max=None if math.isnan(lg.max_gain) else lg.max_gain)
    return log, rep


def compare(log: WeldLog, tolerance: float = 0.0) -> VerifyResult:
    """Compare a replayed log's n_set (and T̂, if logged) with the logged values: per
    compared signal the largest absolute deviation and the first step where it exceeds
    *tolerance*.

    Raises
    ------
    InputError
        The log has no replay outputs, or nothing to compare them with.
    """
    if not log.replay:
        raise InputError("has no replay outputs to verify", path=log.path)
    present = set(log.signals) | set(log.sparse)
    pairs = verify_pairs(present, "spindle_speed_set_replay_rpm" in log.replay)
    verifier = _Verifier(pairs, tolerance, log.path)
    verifier.feed(0, log.time_s, {a: log.signal(a)[0] for a, _b in pairs}, log.replay)
    return verifier.result()


def verify(log: WeldLog, tolerance: float = 0.0) -> VerifyResult:
    """:func:`compare`, raising :class:`VerificationError` if any signal deviates more
    than *tolerance*."""
    result = compare(log, tolerance)
    err = result.error()
    if err is not None:
        raise err
    return result


#: Base-clock inputs of a replay: as separate multi-rate channels they need the
#: in-memory replay (zero-order hold onto the base clock).
_REPLAY_INPUTS = (*TWIN_REQUIRED, "spindle_speed_set_rpm", "controller_active",
                  "temperature_set_c", "temperature_hat_c")


@dataclass(frozen=True, slots=True)
class _Started:
    """What the stream knows once the first block of base rows is in."""

    exp: params_mod.Experiment
    mode: str
    timebase: Timebase
    clock: ClockCheck
    session: BlockReplay


class _ReplayStream(ScanHooks):
    """Replays an MCAP file block by block while :func:`fswlog.mcap.scan` reads it.

    The base channel's blocks are replayed in blocks of *block_rows* rows; every other
    chunk is copied to the output byte for byte (an older replay channel is left out),
    and the replay channel is written as it goes. A file the stream cannot take — a
    multi-rate replay input, another tool's schema, a channel or parameters after the
    data, a message outside chunks — stops the scan (:meth:`stop`); the caller then
    uses the in-memory replay.
    """

    def __init__(self, in_path: str, exp_file: params_mod.Experiment | None,
                 overrides: tuple[str, ...] | list[str], engine: str, mode: str | None,
                 do_verify: bool, tolerance: float, block_rows: int,
                 outputs: OutputSelection | None = None) -> None:
        self.in_path, self.exp_file, self.overrides = in_path, exp_file, overrides
        self.outputs = outputs or select_outputs()
        self.engine, self.mode, self.block_rows = engine, mode, block_rows
        self.do_verify, self.tolerance = do_verify, tolerance
        self.records: dict[str, dict[str, str]] = {}  # metadata met before the data
        self.channels: dict[str, ChannelInfo] = {}  # the input's channels, by topic
        self.old_replay_ids: set[int] = set()  # an older replay: replaced, not copied
        self.buf: list[dict[str, np.ndarray]] = []  # base rows waiting for a block
        self.rows = 0
        self.out: IO[bytes] | None = None  # the output file, if any
        # met before the writer exists: body, data, message counts
        self.early_chunks: list[tuple[bytes, bytes, dict[int, int] | None]] = []
        self.counts: dict[int, int] | None = None  # the next chunk's message counts
        self.early_attachments: list[Attachment] = []
        self.started: _Started | None = None
        self.writer: Writer | None = None
        self.replay_names: list[str] = []
        self.replay_channel = 0
        self.period_known: bool | None = None  # the experiment gives sample_period_s

    # --- the scan's hooks -------------------------------------------------------------

    def channel(self, info: ChannelInfo) -> None:
        if info.topic == REPLAY_TOPIC:
            self.old_replay_ids.add(info.id)
        elif (info.topic.startswith(BASE_TOPIC + "/")
              and info.topic[len(BASE_TOPIC) + 1:] in _REPLAY_INPUTS):
            self.stop()  # a multi-rate replay input
        elif info.schema_name not in FSWLOG_SCHEMAS:
            self.stop()
        else:
            self.channels[info.topic] = info
            if self.writer is not None:
                self.stop()  # a channel declared after the data started

    def metadata(self, name: str, values: dict[str, str]) -> None:
        if self.writer is not None:
            self.stop()  # parameters after the data
        else:
            self.records[name] = values

    want_counts = True  # the copied chunks' message counts come from the reader's threads

    def chunk_counts(self, counts: dict[int, int]) -> None:
        self.counts = counts

    def chunk(self, body: bytes | None, data: bytes) -> None:
        counts, self.counts = self.counts, None
        if body is None:
            self.stop()  # a message outside chunks
        elif self.out is None:
            return
        elif self.writer is None:
            self.early_chunks.append((body, data, counts))
        else:
            self.copy_chunk(self.writer, body, data, counts)

    def attachment(self, record: Attachment) -> None:
        if self.out is None:
            return
        if self.writer is None:
            self.early_attachments.append(record)
        else:
            self.copy_attachment(self.writer, record)

    @staticmethod
    def copy_attachment(writer: Writer, a: Attachment) -> None:
        """An attachment of the input (the source log of ``ingest --attach-source``)."""
        writer.add_attachment(a.name, a.data, media_type=a.media_type, log_time=a.log_time,
                              create_time=a.create_time)

    def block(self, topic: str, columns: dict[str, np.ndarray]) -> None:
        if topic == BASE_TOPIC:  # other channels travel as copied chunks (decoded too:
            # whatever is copied has been checked)
            if "time_s" not in columns or (self.buf and columns.keys() != self.buf[0].keys()):
                self.stop()  # messages without a time, or of other fields: read in memory
                return
            self.buf.append(columns)
            self.rows += len(columns["log_time_ns"])
            if self.rows >= self.first_block_rows():
                self.process()

    def first_block_rows(self) -> int:
        """Rows to gather before replaying: *block_rows*; for the first block at least
        :data:`PERIOD_ESTIMATE_ROWS` when the sample period is estimated from the
        timestamps (the in-memory replay's estimate sees that many rows)."""
        if self.started is not None:
            return self.block_rows
        if self.period_known is None:
            self.period_known = bool(self.experiment().experiment.sample_period_s)
        return self.block_rows if self.period_known else max(self.block_rows,
                                                             PERIOD_ESTIMATE_ROWS)

    # --- replaying ----------------------------------------------------------------------

    def copy_chunk(self, writer: Writer, body: bytes, data: bytes,
                   counts: dict[int, int] | None = None) -> None:
        try:
            writer.add_raw_chunk(body, data, skip_channels=self.old_replay_ids, counts=counts)
        except ValueError:  # the older replay shares chunks with other channels
            self.stop()

    def process(self) -> None:
        """Replay the rows waiting in the buffer (the first block starts the replay)."""
        if not self.buf:
            return
        blocks = self.buf
        self.buf, self.rows = [], 0
        cols = {k: np.concatenate([b[k] for b in blocks]) if len(blocks) > 1 else blocks[0][k]
                for k in blocks[0]}
        if self.started is None:
            self.start(cols)
            if self.started is None or self.stopped:
                return
        st = self.started
        st.clock.feed(cols["time_s"])
        if not st.clock.ok():
            raise st.clock.error()
        out = st.session.block(cols)
        if self.writer is not None:
            names = self.replay_names
            self.writer.write_columns(
                self.replay_channel, cols["log_time_ns"],
                [("time_s", 1, cols["time_s"])] + [
                    (n, REPLAY_BY_NAME[n].field_number, out[n]) for n in names[1:]])

    def experiment(self) -> params_mod.Experiment:
        """The parameters: the experiment file, else the stored ones; then --set."""
        exp = self.exp_file
        if exp is None:
            params = {k: v for k, v in self.records.items() if k in PARAM_RECORDS}
            exp = params_mod.from_metadata(params, path=self.in_path) if params else (
                params_mod.Experiment())
        if self.overrides:
            exp = params_mod.with_overrides(exp, list(self.overrides))
        return exp

    def start(self, first: dict[str, np.ndarray]) -> None:
        """Set up the replay from the first block of base rows, and the output."""
        if BASE_TOPIC not in self.channels:
            self.stop()
            return
        exp = self.experiment()
        present = {k for k in first if k not in ("log_time_ns",)}
        mode = self.mode or mode_for(present, exp)
        ts, source = nominal_period(exp, first["time_s"], self.in_path)
        verifier = (_Verifier(verify_pairs(present, mode != "off"), self.tolerance,
                              self.in_path) if self.do_verify else None)
        session = BlockReplay(exp, ts, mode, self.engine, present, self.in_path,
                           verifier=verifier)
        self.started = _Started(exp, mode, Timebase(sample_period_s=ts, source=source),
                                ClockCheck(ts, source, self.in_path), session)
        if self.out is None:
            return
        w = self.start_output(self.out, exp, mode)
        for body, data, counts in self.early_chunks:
            self.copy_chunk(w, body, data, counts)
            if self.stopped:
                return
        self.early_chunks.clear()
        for a in self.early_attachments:
            self.copy_attachment(w, a)
        self.early_attachments.clear()
        self.writer = w

    def start_output(self, out: IO[bytes], exp: params_mod.Experiment, mode: str) -> Writer:
        """A writer with the input's channels (same ids: their chunks are copied byte for
        byte), the replay channel, and the metadata."""
        w = Writer(out, library=f"fswlog {__version__}", **REPLAY_LAYOUT)
        fds = schema.file_descriptor_set()
        sids: dict[int, int] = {}
        for topic, info in self.channels.items():
            if info.schema_id not in sids:
                sids[info.schema_id] = w.add_schema(info.schema_name, fds, id=info.schema_id)
            w.add_channel(topic, info.schema_id, metadata=info.metadata, id=info.id)
        # the replay's schema and channel take the id after every other one (an older
        # replay's is free again: its chunks are not copied), as in dataset.write_mcap
        used_ids = set(sids) | {i.id for i in self.channels.values()}
        next_id = max(used_ids, default=0) + 1
        self.replay_names = ["time_s", *self.outputs.for_mode(mode)]
        rsid = w.add_schema(schema.REPLAY, fds, id=next_id)
        rmeta = {"fswlog.role": "replay", "fields": ",".join(self.replay_names),
                 "units": json.dumps({n: REPLAY_BY_NAME[n].unit for n in self.replay_names},
                                     ensure_ascii=False),
                 "mode": mode, "controller_applied": "true" if mode == "closed_loop" else "false"}
        rmeta.update(_outputs_metadata(self.outputs))
        if mode == "shadow":
            rmeta["note"] = ("shadow mode: what the controller would have commanded; "
                             "NOT applied to the plant")
        self.replay_channel = w.add_channel(REPLAY_TOPIC, rsid, metadata=rmeta, id=next_id)
        out_records = {k: v for k, v in self.records.items() if k not in PARAM_RECORDS
                       and k != "replay"}
        out_records.update(params_mod.to_metadata(exp))
        for name in sorted(out_records):
            w.add_metadata(name, out_records[name])
        return w

    def finish(self, contents: McapContents) -> tuple[ReplayReport, params_mod.Experiment,
                                                      VerifyResult | None]:
        """The report (and verification) after the whole file; the output's last records."""
        st = self.started
        if st is None:
            raise InputError(f"has no {BASE_TOPIC} samples to replay", path=self.in_path)
        sess = st.session
        lg = sess.stability()
        rep = ReplayReport(mode=st.mode, timebase=st.timebase, engine=self.engine,
                           n_steps=sess.k, held_steps=sess.held, skipped_steps=sess.skipped,
                           warnings=sess.warnings, online_max_abs_diff_c=sess.online_max,
                           substeps=lg.substeps,
                           loop_gain_max=None if math.isnan(lg.max_gain) else lg.max_gain)
        if contents.truncated_at is not None:
            rep.warnings.append(f"input truncated at byte {contents.truncated_at}: replayed "
                                "the complete chunks")
        ver = sess.verifier.result() if sess.verifier is not None else None
        if self.writer is not None:
            self.writer.add_metadata("replay", rep.record())
            self.writer.finish()
        return rep, st.exp, ver


def stream_replay(in_path: str, output: str | None, *, meta: str | None = None,
                  overrides: tuple[str, ...] | list[str] = (), engine: str = "compiled",
                  mode: str | None = None, do_verify: bool = False, tolerance: float = 0.0,
                  force: bool = False, block_rows: int = STREAM_BLOCK_ROWS,
                  outputs: Outputs | None = None) -> ReplayOutcome | None:
    """Replay an MCAP file block by block with constant memory, writing *output* as it
    goes (the replay *outputs* of :func:`select_outputs`). Returns the outcome, or None
    when the file cannot be streamed (nothing is written; the caller then uses
    :func:`replay_log`). The replay outputs are bit-identical to the in-memory path
    (chunked replay, spec §7)."""
    check_not_input(output, [in_path])
    sel = select_outputs(outputs)
    exp_file = params_mod.load(meta) if meta else None
    stream = _ReplayStream(in_path, exp_file, overrides, engine, mode, do_verify, tolerance,
                           block_rows, sel)
    with contextlib.ExitStack() as stack:
        target = atomic_output(output, force=force) if output else None
        if target is not None:
            stream.out = stack.enter_context(target)
        contents = scan(in_path, stream)  # every channel decoded, the others then copied
        if contents is not None:
            stream.process()
            if stream.early_chunks and stream.started is None:
                stream.stop()  # other channels but no base samples
        if contents is None or stream.stopped:
            if target is not None:
                target.discard()
            return None
        rep, exp, ver = stream.finish(contents)
    return ReplayOutcome(in_path, output, rep, params_mod.flat(exp), ver, streamed=True)


def write_replay(log: WeldLog, report: ReplayReport, output: str, *, force: bool = False,
                 outputs: Outputs | None = None) -> None:
    """Write the input channels, the replay channel (the replay *outputs* of
    :func:`select_outputs`), the metadata and the input's attachments (the source log of
    ``ingest --attach-source``) atomically, without message indexes. *log* keeps all its
    replay outputs."""
    check_not_input(output, [log.path])
    sel = select_outputs(outputs)
    kept = (read_attachments(log.path)
            if log.path and is_mcap(log.path) and os.path.isfile(log.path) else [])
    chan_meta = {"mode": report.mode,
                 "controller_applied": "true" if report.mode == "closed_loop" else "false"}
    if report.mode == "shadow":
        chan_meta["note"] = ("shadow mode: what the controller would have commanded; "
                             "NOT applied to the plant")
    chan_meta.update(_outputs_metadata(sel))
    log.metadata = {k: v for k, v in log.metadata.items() if not k.startswith("_")}
    log.metadata["replay"] = report.record()
    names = set(sel.for_mode(report.mode))
    lean = dataclasses.replace(log, replay={k: v for k, v in (log.replay or {}).items()
                                            if k in names})
    with atomic_output(output, force=force) as f:
        write_mcap(lean, f, attachments=kept, replay_channel_metadata=chan_meta,
                   **REPLAY_LAYOUT)


@dataclass(frozen=True, slots=True)
class ReplayOutcome:
    """What :func:`replay_file` did (picklable, for the process pool)."""

    file: str
    output: str | None
    report: ReplayReport
    parameters: dict[str, Any]
    verify: VerifyResult | None = None
    streamed: bool = False

    @property
    def verify_error(self) -> VerificationError | None:
        """The failed verification as an error (None if it passed or did not run)."""
        return None if self.verify is None else self.verify.error()

    def info(self) -> dict[str, Any]:
        """The JSON form (``fswlog replay --format json``)."""
        rep = self.report
        return {
            "file": self.file, "output": self.output, "mode": rep.mode,
            "controller_applied": rep.mode == "closed_loop", "streamed": self.streamed,
            "sample_period_s": rep.timebase.sample_period_s,
            "sample_period_source": rep.timebase.source,
            "resampled": rep.timebase.resampled, "steps": rep.n_steps,
            "held_input_steps": rep.held_steps, "skipped_steps": rep.skipped_steps,
            "zero_order_hold_rows": rep.zoh_held,
            "online_temperature_hat_max_abs_diff_c": rep.online_max_abs_diff_c,
            "observer_substeps": rep.substeps, "observer_loop_gain_max": rep.loop_gain_max,
            "verify": None if self.verify is None else self.verify.as_dict(),
            "warnings": rep.warnings, "parameters": self.parameters,
        }


def replay_file(file: str, output: str | None, *, meta: str | None = None,
                overrides: tuple[str, ...] | list[str] = (), engine: str = "compiled",
                mode: str | None = None, resample: bool = False, do_verify: bool = False,
                tolerance: float = 0.0, force: bool = False,
                mapping: str | None = None, outputs: Outputs | None = None) -> ReplayOutcome:
    """Replay one file: an MCAP file streams block by block (constant memory); a raw log,
    ``resample`` or a layout the stream cannot take use the in-memory replay. Both give
    the same outputs to the bit. A raw log is read with the MAP file *mapping* (default:
    :func:`~fswlog.io.mapping.find_mapping`). *outputs* selects the replay outputs
    written (:func:`select_outputs`: ``"main"`` by default, ``"all"``, or names). A
    verification failure is returned (``outcome.verify_error``), not raised."""
    if output is None and not do_verify:
        raise InputError("nothing to do: give an output file or ask to verify", path=file)
    select_outputs(outputs)  # an unknown name fails before any work
    check_not_input(output, [file, meta, None if is_mcap(file) else sidecar_toml(file)])
    if is_mcap(file) and not resample:
        streamed = stream_replay(file, output, meta=meta, overrides=overrides, engine=engine,
                                 mode=mode, do_verify=do_verify, tolerance=tolerance,
                                 force=force, outputs=outputs)
        if streamed is not None:
            return streamed
    log = load(file, meta=meta, overrides=overrides, mapping=mapping)
    log, rep = replay_log(log, engine=engine, resample=resample, mode=mode)
    ver = compare(log, tolerance) if do_verify else None
    if output:
        write_replay(log, rep, output, force=force, outputs=outputs)
    return ReplayOutcome(file, output, rep,
                         params_mod.flat(log.experiment or params_mod.Experiment()), ver)


def _replay_one(item: tuple[str, str | None], **kwargs: Any) -> ReplayOutcome | FswlogError:
    try:
        return replay_file(item[0], item[1], **kwargs)
    except FswlogError as err:
        return err


def replay_files(files: list[str], out_dir: str | None, *, jobs: Jobs = 0,
                 progress: Progress | None = None,
                 **kwargs: Any) -> list[ReplayOutcome | FswlogError]:
    """Replay several files on *jobs* (a worker count, 0 = one per core, or a running
    :class:`fswlog.parallel.Workers` such as a Dask cluster) into *out_dir* as
    ``<stem>.replay.mcap``; results (or each file's error) in input order. *progress*
    is called as each file finishes (:data:`fswlog.parallel.Progress`)."""
    items: list[tuple[str, str | None]] = [
        (f, None if out_dir is None else os.path.join(out_dir, log_stem(f) + ".replay.mcap"))
        for f in files]
    check_unique_outputs((f, o) for f, o in items if o)
    return map_files(partial(_replay_one, **kwargs), items, jobs, progress,
                     name=lambda item, _r: item[0])


__all__ = [
    "JITTER_TOLERANCE",
    "MODES",
    "OUTPUT_SETS",
    "DEFAULT_OUTPUTS",
    "REPLAY_LAYOUT",
    "Outputs",
    "OutputSelection",
    "select_outputs",
    "full_outputs",
    "Timebase",
    "ReplayReport",
    "ReplayOutcome",
    "VerifyResult",
    "SignalCheck",
    "check_timebase",
    "nominal_period",
    "resample_log",
    "controller_mode",
    "replay_log",
    "stream_replay",
    "BlockReplay",
    "ClockCheck",
    "mode_for",
    "replay_file",
    "replay_files",
    "compare",
    "verify",
    "verify_pairs",
    "write_replay",
    "LOG_SIGNALS",
]
