"""Replay of a weld log: the twin (spec §4) and, on closed-loop or shadow logs, the L1
controller (§5, §6) over the logged inputs, per spec §7.

This module prepares the inputs (clock check, optional resampling, controller mode),
calls :func:`fswlog.engine.run`, compares with what the real-time system logged and
writes the result. The arithmetic itself lives in :mod:`fswlog.engine` and
:mod:`fswlog.model`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from . import params as params_mod
from .dataset import WeldLog, write_mcap, zero_order_hold
from .errors import InputError, VerificationError
from .signals import CONTROLLER_REQUIRED, LOG_SIGNALS, TWIN_REQUIRED

#: Largest allowed deviation of a time step from the nominal period, as a fraction of
#: the period, before a log counts as non-uniform (jitter is fine, a missing sample is not).
JITTER_TOLERANCE = 0.25

MODES = ("off", "closed_loop", "shadow")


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
    verify: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)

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
        return rec


def check_timebase(log: WeldLog, *, resample: bool = False) -> tuple[WeldLog, Timebase]:
    """Check that the log is on a uniform clock at its nominal period; with *resample*,
    put it on one by zero-order hold instead of refusing it.

    Raises
    ------
    InputError
        Non-uniform timestamps (the message shows the worst step) without *resample*.
    """
    exp = log.experiment
    if exp is not None and exp.experiment.sample_period_s:
        ts, source = float(exp.experiment.sample_period_s), "experiment"
    else:
        if log.n_rows < 2:
            raise InputError("needs at least two samples to replay", path=log.path)
        ts, source = float(np.median(np.diff(log.time_s))), "median step"
    tb = Timebase(sample_period_s=ts, source=source)
    if log.n_rows < 2:
        return log, tb
    d = np.diff(log.time_s)
    dev = np.abs(d - ts)
    i = int(np.argmax(dev))
    tb.worst_step_s, tb.worst_step_at_s = float(d[i]), float(log.time_s[i])
    if dev[i] <= JITTER_TOLERANCE * ts:
        if source != "experiment":
            # uniform: the mean step is the best estimate of the nominal period (the
            # median of jittery steps is not)
            tb.sample_period_s = float((log.time_s[-1] - log.time_s[0]) / (log.n_rows - 1))
            tb.source = "mean step"
        return log, tb
    if not resample:
        raise InputError(
            f"timestamps are not uniform at the sample period {ts:g} s ({source}): worst step "
            f"{d[i]:.6g} s at t = {log.time_s[i]:.6g} s (row {i + 1} → {i + 2}); "
            "use --resample to put the log on a uniform clock by zero-order hold",
            path=log.path)
    return resample_log(log, ts), tb_resampled(tb, log, ts)


def tb_resampled(tb: Timebase, log: WeldLog, ts: float) -> Timebase:
    n = int(np.floor((log.time_s[-1] - log.time_s[0]) / ts + 1e-9)) + 1
    tb.resampled = True
    tb.resampled_rows = n
    return tb


def resample_log(log: WeldLog, ts: float) -> WeldLog:
    """The log on the uniform clock t0 + k·T_s by zero-order hold (every channel)."""
    t0 = float(log.time_s[0])
    n = int(np.floor((log.time_s[-1] - t0) / ts + 1e-9)) + 1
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
    if log.has("controller_active") or exp.controller.enabled:
        return "closed_loop"
    if exp.controller.T_set_c is not None or log.has("temperature_set_c"):
        return "shadow"
    return "off"


def replay_log(log: WeldLog, *, engine: str = "compiled", resample: bool = False,
               mode: str | None = None) -> tuple[WeldLog, ReplayReport]:
    """Replay *log* with its experiment's parameters; returns the log with its
    ``replay`` outputs filled in and a report."""
    from . import engine as eng

    exp = log.experiment or params_mod.Experiment()
    missing = [s for s in TWIN_REQUIRED if not log.has(s)]
    if missing:
        raise InputError(f"cannot replay: missing signal(s) {', '.join(missing)}", path=log.path)
    log, tb = check_timebase(log, resample=resample)
    mode = mode or controller_mode(log, exp)
    if mode not in MODES:
        raise InputError(f"unknown replay mode {mode!r}")
    cols, zoh_all = log.on_base_clock(include_replay=False, include_extra=False)
    used = set(TWIN_REQUIRED) | ({"spindle_speed_set_rpm", "controller_active",
                                  "temperature_set_c"} if mode != "off" else set())
    zoh_held = {k: v for k, v in zoh_all.items() if k in used}
    report_warnings: list[str] = []
    n_set = cols.get("spindle_speed_set_rpm")
    active = None
    t_set = cols.get("temperature_set_c")
    if mode != "off":
        if n_set is None:
            if mode == "closed_loop":
                raise InputError(
                    f"cannot replay the controller: missing signal {CONTROLLER_REQUIRED[0]}",
                    path=log.path)
            n_set = cols["spindle_speed_rpm"]
            report_warnings.append("no spindle_speed_set_rpm: the shadow controller starts "
                                   "from the measured speed")
        if t_set is None and exp.controller.T_set_c is None:
            raise InputError("cannot replay the controller: no temperature_set_c signal and "
                             "no [controller] T_set_c", path=log.path)
        logged = cols.get("controller_active")
        active = eng.controller_schedule(log.n_rows, tb.sample_period_s, exp,
                                         logged_active=logged)
    inputs = eng.ReplayInputs(
        spindle_torque_nm=cols["spindle_torque_nm"],
        spindle_speed_rpm=cols["spindle_speed_rpm"],
        axial_force_n=cols["axial_force_n"],
        spindle_speed_set_rpm=n_set if mode != "off" else None,
        controller_active=active,
        temperature_set_c=t_set if mode != "off" else None,
    )
    res = eng.run(inputs, exp, tb.sample_period_s, controller=mode != "off", engine=engine)
    log.replay = dict(res.outputs)
    rep = ReplayReport(mode=mode, timebase=tb, engine=engine, n_steps=log.n_rows,
                       held_steps=res.held_steps, skipped_steps=res.skipped_steps,
                       zoh_held=zoh_held, warnings=report_warnings)
    if "temperature_hat_c" in cols:
        diff = np.abs(res.outputs["temperature_hat_replay_c"] - cols["temperature_hat_c"])
        finite = np.isfinite(diff)
        rep.online_max_abs_diff_c = float(diff[finite].max()) if finite.any() else None
    return log, rep


def verify(log: WeldLog, tolerance: float = 0.0) -> dict[str, Any]:
    """Compare a replayed log's n_set (and T̂, if logged) with the logged values.

    Returns per compared signal the largest absolute deviation and the first step
    where it exceeds *tolerance*; raises :class:`VerificationError` if any does.
    """
    if not log.replay:
        raise InputError("has no replay outputs to verify", path=log.path)
    pairs = []
    if "spindle_speed_set_replay_rpm" in log.replay and log.has("spindle_speed_set_rpm"):
        pairs.append(("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm"))
    if log.has("temperature_hat_c"):
        pairs.append(("temperature_hat_c", "temperature_hat_replay_c"))
    if not pairs:
        raise InputError("nothing to verify: the log has neither a logged controller command "
                         "with a controller replay nor a logged temperature_hat_c",
                         path=log.path)
    result: dict[str, Any] = {"tolerance": tolerance, "signals": {}}
    failed = []
    for logged_name, rep_name in pairs:
        a, _ = log.signal(logged_name)
        b = log.replay[rep_name]
        both_nan = np.isnan(a) & np.isnan(b)
        diff = np.where(both_nan, 0.0, np.abs(a - b))
        diff = np.where(np.isnan(diff), np.inf, diff)
        bad = np.flatnonzero(diff > tolerance)
        entry = {"max_abs_diff": float(diff.max()) if len(diff) else 0.0,
                 "first_step": int(bad[0]) if len(bad) else None,
                 "first_time_s": float(log.time_s[bad[0]]) if len(bad) else None,
                 "steps_differing": int(len(bad))}
        result["signals"][logged_name] = entry
        if len(bad):
            failed.append(f"{logged_name} differs from {rep_name} at {len(bad)} step(s); "
                          f"first at step {bad[0]} (t = {log.time_s[bad[0]]:.6g} s), largest "
                          f"deviation {entry['max_abs_diff']:.6g}")
    result["ok"] = not failed
    if failed:
        err = VerificationError("; ".join(failed) + f" (tolerance {tolerance:g})", path=log.path)
        err.result = result  # type: ignore[attr-defined]
        raise err
    return result


def write_replay(log: WeldLog, report: ReplayReport, output: str, *, force: bool = False) -> None:
    """Write the input channels, the replay channel and the metadata atomically."""
    from .mcapio import atomic_output

    if log.path and os.path.abspath(log.path) == os.path.abspath(output):
        raise InputError("output would overwrite the input", path=output)
    chan_meta = {"mode": report.mode,
                 "controller_applied": "true" if report.mode == "closed_loop" else "false"}
    if report.mode == "shadow":
        chan_meta["note"] = ("shadow mode: what the controller would have commanded; "
                             "NOT applied to the plant")
    log.metadata = {k: v for k, v in log.metadata.items() if not k.startswith("_")}
    log.metadata["replay"] = report.record()
    with atomic_output(output, force=force) as f:
        write_mcap(log, f, replay_channel_metadata=chan_meta)


__all__ = [
    "JITTER_TOLERANCE",
    "Timebase",
    "ReplayReport",
    "check_timebase",
    "resample_log",
    "controller_mode",
    "replay_log",
    "verify",
    "write_replay",
    "LOG_SIGNALS",
]
