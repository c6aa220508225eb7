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
from .dataset import WeldLog, check_not_input, write_mcap, zero_order_hold
from .errors import FswlogError, InputError, VerificationError
from .signals import CONTROLLER_REQUIRED, LOG_SIGNALS, TWIN_REQUIRED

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


#: Rows used to estimate the nominal period when the experiment does not give it; the
#: streaming replay sees the same rows first, so both paths agree to the bit.
PERIOD_ESTIMATE_ROWS = 65536

#: Rows per block of the streaming replay.
STREAM_BLOCK_ROWS = 65536


def nominal_period(exp: params_mod.Experiment | None, time_s: np.ndarray,
                   path: str | None = None) -> tuple[float, str]:
    """The nominal sample period T_s (spec §1) and where it came from.

    ``[experiment] sample_period_s`` if given; else the mean step of the first
    :data:`PERIOD_ESTIMATE_ROWS` samples when they are uniform (the median of jittery
    steps is not the nominal period), else their median step.
    """
    if exp is not None and exp.experiment.sample_period_s:
        return float(exp.experiment.sample_period_s), "experiment"
    t = time_s[:PERIOD_ESTIMATE_ROWS]
    if len(t) < 2:
        raise InputError("needs at least two samples to know its sample period", path=path)
    d = np.diff(t)
    med = float(np.median(d))
    if np.all(np.abs(d - med) <= JITTER_TOLERANCE * med):
        return float((t[-1] - t[0]) / (len(t) - 1)), "mean step"
    return med, "median step"


class _ClockCheck:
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
    clock = _ClockCheck(ts, source, log.path)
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
    return _mode_for({s for s in (*log.signals, *log.sparse)}, exp)


def _mode_for(signals: set[str], exp: params_mod.Experiment) -> str:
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


class _Session:
    """Replays blocks of consecutive base-clock rows, carrying the engine state, the
    controller schedule offset and the verify / online-T̂ comparisons across blocks."""

    def __init__(self, exp: params_mod.Experiment, ts: float, mode: str, engine: str,
                 present: set[str], path: str | None, *, verify_pairs: bool = False,
                 tolerance: float = 0.0) -> None:
        if mode not in MODES:
            raise InputError(f"unknown replay mode {mode!r}")
        missing = [s for s in TWIN_REQUIRED if s not in present]
        if missing:
            raise InputError(f"cannot replay: missing signal(s) {', '.join(missing)}",
                             path=path)
        self.exp, self.ts, self.mode, self.engine, self.path = exp, ts, mode, engine, path
        self.present = present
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
        self.state = None
        self.k = 0
        self.held = 0
        self.skipped = 0
        self.online_max: float | None = None
        self.tolerance = tolerance
        self.pairs: list[tuple[str, str]] = []
        if verify_pairs:
            if mode != "off" and "spindle_speed_set_rpm" in present:
                self.pairs.append(("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm"))
            if "temperature_hat_c" in present:
                self.pairs.append(("temperature_hat_c", "temperature_hat_replay_c"))
        self.acc: dict[str, dict[str, Any]] = {
            a: {"max_abs_diff": 0.0, "first_step": None, "first_time_s": None,
                "steps_differing": 0} for a, _b in self.pairs}

    def block(self, cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        from . import engine as eng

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
        for a, b in self.pairs:
            mx, bad = _compare(cols[a], out[b], self.tolerance)
            e = self.acc[a]
            e["max_abs_diff"] = max(e["max_abs_diff"], mx)
            if len(bad):
                if e["first_step"] is None:
                    e["first_step"] = self.k + int(bad[0])
                    e["first_time_s"] = float(cols["time_s"][bad[0]])
                e["steps_differing"] += int(len(bad))
        self.k += n
        return out

    def verify_result(self) -> dict[str, Any]:
        if not self.pairs:
            raise InputError("nothing to verify: the log has neither a logged controller "
                             "command with a controller replay nor a logged temperature_hat_c",
                             path=self.path)
        failed = []
        for (a, b) in self.pairs:
            e = self.acc[a]
            if e["first_step"] is not None:
                failed.append(f"{a} differs from {b} at {e['steps_differing']} step(s); first "
                              f"at step {e['first_step']} (t = {e['first_time_s']:.6g} s), "
                              f"largest deviation {e['max_abs_diff']:.6g}")
        result = {"tolerance": self.tolerance, "signals": self.acc, "ok": not failed}
        if failed:
            err = VerificationError("; ".join(failed) + f" (tolerance {self.tolerance:g})",
                                    path=self.path)
            err.result = result  # type: ignore[attr-defined]
            raise err
        return result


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
    sess = _Session(exp, tb.sample_period_s, mode, engine, set(cols), log.path)
    log.replay = sess.block(cols)
    rep = ReplayReport(mode=mode, timebase=tb, engine=engine, n_steps=log.n_rows,
                       held_steps=sess.held, skipped_steps=sess.skipped,
                       zoh_held=zoh_held, warnings=sess.warnings,
                       online_max_abs_diff_c=sess.online_max)
    return log, rep


def verify(log: WeldLog, tolerance: float = 0.0) -> dict[str, Any]:
    """Compare a replayed log's n_set (and T̂, if logged) with the logged values.

    Returns per compared signal the largest absolute deviation and the first step
    where it exceeds *tolerance*; raises :class:`VerificationError` if any does.
    """
    if not log.replay:
        raise InputError("has no replay outputs to verify", path=log.path)
    present = set(log.signals) | set(log.sparse)
    mode = "closed_loop" if "spindle_speed_set_replay_rpm" in log.replay else "off"
    sess = _Session.__new__(_Session)
    sess.path, sess.tolerance = log.path, tolerance
    sess.pairs = []
    if mode != "off" and "spindle_speed_set_rpm" in present:
        sess.pairs.append(("spindle_speed_set_rpm", "spindle_speed_set_replay_rpm"))
    if "temperature_hat_c" in present:
        sess.pairs.append(("temperature_hat_c", "temperature_hat_replay_c"))
    sess.acc = {a: {"max_abs_diff": 0.0, "first_step": None, "first_time_s": None,
                    "steps_differing": 0} for a, _b in sess.pairs}
    for a, b in sess.pairs:
        logged, _ = log.signal(a)
        mx, bad = _compare(logged, log.replay[b], tolerance)
        e = sess.acc[a]
        e["max_abs_diff"] = mx
        if len(bad):
            e["first_step"], e["first_time_s"] = int(bad[0]), float(log.time_s[bad[0]])
            e["steps_differing"] = int(len(bad))
    return sess.verify_result()


class _NotStreamable(Exception):
    """The file needs the in-memory replay (parameters after the data, multi-rate inputs,
    another tool's layout)."""


def stream_replay(in_path: str, output: str | None, *, meta: str | None = None,
                  overrides: tuple[str, ...] | list[str] = (), engine: str = "compiled",
                  mode: str | None = None, do_verify: bool = False, tolerance: float = 0.0,
                  force: bool = False, block_rows: int = STREAM_BLOCK_ROWS):
    """Replay an MCAP file block by block with constant memory, writing *output* as it
    goes. Returns ``(report, experiment, verify_result)``, or ``None`` when the file
    cannot be streamed (the caller then uses :func:`replay_log`). The replay outputs are
    bit-identical to the in-memory path (chunked replay, spec §7)."""
    from . import mcapio, schema
    from .dataset import BASE_TOPIC, PARAM_RECORDS, REPLAY_TOPIC
    from .signals import REPLAY_BY_NAME, REPLAY_SIGNALS

    check_not_input(output, [in_path])
    exp_file = params_mod.load(meta) if meta else None
    # state of the scan callbacks: metadata records met, the session, the base-channel
    # rows waiting for a block, the writer, the old replay channel's ids, chunks met
    # before the writer exists
    st: dict[str, Any] = {"records": {}, "exp": None, "sess": None, "buf": [], "rows": 0,
                          "writer": None, "clock": None, "tb": None, "mode": None,
                          "old_replay_ids": set(), "early_chunks": []}
    channels: dict[str, Any] = {}
    ctx = mcapio.atomic_output(output, force=force) if output else None
    f = ctx.__enter__() if ctx else None

    def on_channel(info: Any) -> None:
        if info.topic == REPLAY_TOPIC:
            st["old_replay_ids"].add(info.id)  # an older replay is replaced
            return
        if info.topic.startswith(BASE_TOPIC + "/") and info.topic[len(BASE_TOPIC) + 1:] in (
                *TWIN_REQUIRED, "spindle_speed_set_rpm", "controller_active",
                "temperature_set_c", "temperature_hat_c"):
            raise _NotStreamable  # a multi-rate replay input
        if info.schema_name not in mcapio.FSWLOG_SCHEMAS:
            raise _NotStreamable
        channels[info.topic] = info
        if st["writer"] is not None:  # a channel declared after the data started
            raise _NotStreamable

    def on_metadata(name: str, values: dict[str, str]) -> None:
        if st["writer"] is not None:
            raise _NotStreamable  # parameters after the data
        st["records"][name] = values

    def start(first: dict[str, np.ndarray]) -> None:
        recs = st["records"]
        if BASE_TOPIC not in channels:
            raise _NotStreamable
        exp = exp_file
        if exp is None:
            params = {k: v for k, v in recs.items() if k in PARAM_RECORDS}
            exp = params_mod.from_metadata(params, path=in_path) if params else (
                params_mod.Experiment())
        if overrides:
            exp = params_mod.with_overrides(exp, list(overrides))
        st["exp"] = exp
        present = {k for k in first if k not in ("log_time_ns",)}
        m = mode or _mode_for(present, exp)
        ts, source = nominal_period(exp, first["time_s"], in_path)
        st["tb"] = Timebase(sample_period_s=ts, source=source)
        st["clock"] = _ClockCheck(ts, source, in_path)
        st["sess"] = _Session(exp, ts, m, engine, present, in_path, verify_pairs=do_verify,
                              tolerance=tolerance)
        st["mode"] = m
        if f is None:
            return
        w = mcapio.Writer(f, library=f"fswlog {__version__}")
        fds = schema.file_descriptor_set()
        # the input's channels keep their ids: their chunks are copied byte for byte
        sids: dict[int, int] = {}
        for topic, info in channels.items():
            if info.schema_id not in sids:
                sids[info.schema_id] = w.add_schema(info.schema_name, fds, id=info.schema_id)
            w.add_channel(topic, info.schema_id, metadata=info.metadata, id=info.id)
        used_ids = set(sids) | {i.id for i in channels.values()} | st["old_replay_ids"]
        next_id = max(used_ids, default=0) + 1
        rnames = ["time_s"] + [s.name for s in REPLAY_SIGNALS[1:]
                               if m != "off" or s.name not in _CONTROLLER_ONLY]
        rsid = w.add_schema(schema.REPLAY, fds, id=next_id)
        import json

        rmeta = {"fswlog.role": "replay", "fields": ",".join(rnames),
                 "units": json.dumps({n: REPLAY_BY_NAME[n].unit for n in rnames},
                                     ensure_ascii=False),
                 "mode": m, "controller_applied": "true" if m == "closed_loop" else "false"}
        if m == "shadow":
            rmeta["note"] = ("shadow mode: what the controller would have commanded; "
                             "NOT applied to the plant")
        st["replay_names"] = rnames
        st["replay_channel"] = w.add_channel(REPLAY_TOPIC, rsid, metadata=rmeta, id=next_id)
        out_records = {k: v for k, v in recs.items() if k not in PARAM_RECORDS
                       and k != "replay"}
        out_records.update(params_mod.to_metadata(exp))
        for name in sorted(out_records):
            w.add_metadata(name, out_records[name])
        st["writer"] = w
        for body, data in st["early_chunks"]:
            copy_chunk(body, data)
        st["early_chunks"].clear()

    def copy_chunk(body: bytes, data: bytes) -> None:
        try:
            st["writer"].add_raw_chunk(body, data, skip_channels=st["old_replay_ids"])
        except ValueError:
            raise _NotStreamable from None

    def on_chunk(body: bytes | None, data: bytes) -> None:
        if body is None:
            raise _NotStreamable  # a message outside chunks
        if f is None:
            return
        if st["writer"] is None:
            st["early_chunks"].append((body, data))
        else:
            copy_chunk(body, data)

    def process() -> None:
        if not st["buf"]:
            return
        blocks = st["buf"]
        st["buf"], st["rows"] = [], 0
        cols = {k: np.concatenate([b[k] for b in blocks]) if len(blocks) > 1 else blocks[0][k]
                for k in blocks[0]}
        if st["sess"] is None:
            start(cols)
        st["clock"].feed(cols["time_s"])
        if not st["clock"].ok():
            raise st["clock"].error()
        out = st["sess"].block(cols)
        if st["writer"] is not None:
            rnames = st["replay_names"]
            st["writer"].write_columns(
                st["replay_channel"], cols["log_time_ns"],
                [("time_s", 1, cols["time_s"])] + [
                    (n, REPLAY_BY_NAME[n].field_number, out[n]) for n in rnames[1:]])

    def on_block(topic: str, block: dict[str, np.ndarray]) -> None:
        if topic == BASE_TOPIC:
            st["buf"].append(block)
            st["rows"] += len(block["log_time_ns"])
            if st["rows"] >= block_rows:
                process()
            return
        # other channels travel as copied chunks (on_chunk)

    try:
        try:
            contents = mcapio.scan(in_path, on_block=on_block, on_metadata=on_metadata,
                                   on_channel=on_channel, on_chunk=on_chunk,
                                   topics={BASE_TOPIC})  # the rest is copied, not decoded
            process()
            if st["early_chunks"] and st["sess"] is None:
                raise _NotStreamable  # other channels but no base samples
        except _NotStreamable:
            if ctx:
                ctx.__exit__(_NotStreamable, _NotStreamable(), None)
                ctx = None
            return None
        sess = st["sess"]
        if sess is None:
            raise InputError(f"has no {BASE_TOPIC} samples to replay", path=in_path)
        rep = ReplayReport(mode=st["mode"], timebase=st["tb"], engine=engine,
                           n_steps=sess.k, held_steps=sess.held, skipped_steps=sess.skipped,
                           warnings=sess.warnings, online_max_abs_diff_c=sess.online_max)
        if contents.truncated_at is not None:
            rep.warnings.append(f"input truncated at byte {contents.truncated_at}: replayed "
                                "the complete chunks")
        ver = None
        ver_err = None
        if do_verify:
            try:
                ver = sess.verify_result()
            except VerificationError as err:
                ver_err, ver = err, getattr(err, "result", None)
            rep.verify = ver
        if st["writer"] is not None:
            st["writer"].add_metadata("replay", rep.record())
            st["writer"].finish()
        if ctx:
            ctx.__exit__(None, None, None)
            ctx = None
        return rep, st["exp"], ver, ver_err
    except BaseException as err:
        if ctx:
            ctx.__exit__(type(err), err, err.__traceback__)
        raise


_CONTROLLER_ONLY = frozenset({"spindle_speed_set_replay_rpm", "l1_sigma_hat_rpm",
                              "l1_predictor_c", "l1_filter_output_rpm",
                              "controller_active_replay"})


def write_replay(log: WeldLog, report: ReplayReport, output: str, *, force: bool = False) -> None:
    """Write the input channels, the replay channel and the metadata atomically."""
    from .mcapio import atomic_output

    check_not_input(output, [log.path])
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


@dataclass
class ReplayOutcome:
    """What :func:`replay_file` did (picklable, for the process pool)."""

    file: str
    output: str | None
    report: ReplayReport
    parameters: dict[str, Any]
    verify: dict[str, Any] | None = None
    verify_error: VerificationError | None = None
    streamed: bool = False

    def info(self) -> dict[str, Any]:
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
            "verify": self.verify, "warnings": rep.warnings, "parameters": self.parameters,
        }


def replay_file(file: str, output: str | None, *, meta: str | None = None,
                overrides: tuple[str, ...] | list[str] = (), engine: str = "compiled",
                mode: str | None = None, resample: bool = False, do_verify: bool = False,
                tolerance: float = 0.0, force: bool = False) -> ReplayOutcome:
    """Replay one file: an MCAP file streams block by block (constant memory); a raw log,
    ``resample`` or a layout the stream cannot take use the in-memory replay. Both give
    the same outputs to the bit. A verification failure is returned, not raised."""
    from .dataset import load

    if output is None and not do_verify:
        raise InputError("nothing to do: give an output file or ask to verify", path=file)
    res = None
    if str(file).lower().endswith(".mcap") and not resample:
        res = stream_replay(file, output, meta=meta, overrides=overrides, engine=engine,
                            mode=mode, do_verify=do_verify, tolerance=tolerance, force=force)
    if res is not None:
        rep, exp, ver, ver_err = res
        return ReplayOutcome(file, output, rep, params_mod.flat(exp), ver, ver_err, True)
    log = load(file, meta=meta, overrides=overrides)
    log, rep = replay_log(log, engine=engine, resample=resample, mode=mode)
    ver = ver_err = None
    if do_verify:
        try:
            ver = verify(log, tolerance)
        except VerificationError as err:
            ver_err, ver = err, getattr(err, "result", None)
        rep.verify = ver
    if output:
        write_replay(log, rep, output, force=force)
    return ReplayOutcome(file, output, rep, params_mod.flat(log.experiment), ver, ver_err)


def _replay_one(item: tuple[str, str | None], **kwargs: Any) -> ReplayOutcome | FswlogError:
    try:
        return replay_file(item[0], item[1], **kwargs)
    except FswlogError as err:
        return err


def replay_files(files: list[str], out_dir: str | None, *, jobs: int | None = 0,
                 progress: Any = None, **kwargs: Any) -> list[ReplayOutcome | FswlogError]:
    """Replay several files on *jobs* processes (0 = one per core) into *out_dir* as
    ``<stem>.replay.mcap``; results (or each file's error) in input order."""
    from functools import partial

    from .parallel import map_ordered

    items: list[tuple[str, str | None]] = []
    for f in files:
        out = None
        if out_dir is not None:
            name = os.path.basename(f)
            for ext in (".replay.mcap", ".mcap", ".csv.gz", ".csv", ".tsv", ".txt",
                        ".parquet", ".mat", ".mf4", ".mdf"):
                if name.lower().endswith(ext):
                    name = name[: -len(ext)]
                    break
            out = os.path.join(out_dir, name + ".replay.mcap")
        items.append((f, out))
    outs = [o for _f, o in items if o]
    if len(set(outs)) != len(outs):
        raise InputError("two inputs would write the same output name; replay them "
                         "separately", path=out_dir)
    done = [0]

    def finished(i: int, _r: Any) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], len(items), items[i][0])

    return map_ordered(partial(_replay_one, **kwargs), items, jobs=jobs, on_done=finished)
