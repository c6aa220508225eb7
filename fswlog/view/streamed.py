"""A long MCAP weld log recorded block by block: read, (re-)replayed, reduced and sent to
Rerun as it comes, in memory that does not grow with the log.

:func:`plan` decides from the file's summary (channels, message counts, metadata
records) whether a log is long (more than :data:`fswlog.view.detail.SHORT_ROWS` rows)
and plain enough to stream; :func:`stream_into` then reads it with
:func:`fswlog.mcap.scan` and

- replays it, if it needs a replay here (no stored replay, a lean one — ``fswlog
  replay``'s default ``--outputs main`` — overrides or a mode), in blocks with the
  replay kernel's state carried (:class:`fswlog.replay.BlockReplay`, the blockwise replay of
  ``fswlog replay``: the same values to the bit as the in-memory replay), else takes
  the stored ``/replay`` rows as they come;
- sends every series recorded at full rate in slices of
  :data:`fswlog.view.send.SEND_ROWS` samples as soon as a slice is complete (the same
  slices as a whole-file recording), and keeps of the others only what is recorded:
  a step series' changes, a min/max envelope's bin extremes, the ``--window`` samples;
- keeps every series' min/max envelope for the layout's y ranges, the weld phases' bin
  medians (:class:`fswlog.phases.PhaseBinner`), the controller switches, and the base
  clock's times (for the rows of the multi-rate samples and the phase events); a
  multi-rate signal (the 10 Hz thermocouple, a hundredth of the rows) is kept whole and
  reduced at the end, as is T̂ − T at its samples.

The recording holds the same values as the whole-file one (:func:`~fswlog.view.
preparation.prepare`, a test compares them). What is not streamed — a short log, a raw
log, ``--compare``, a file without a summary, a multi-rate replay input or phase signal
— is read whole, as before.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import warnings
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa

from .. import mcap
from .. import params as params_mod
from ..dataset import (
    BASE_TOPIC,
    EXTRA_TEXT_TOPIC,
    EXTRA_TOPIC,
    PARAM_RECORDS,
    REPLAY_TOPIC,
    StrictScan,
    WeldLog,
    bad_fields,
    expected_schema,
)
from ..errors import FswlogError, FswlogWarning, InputError, warn
from ..io.suffixes import is_mcap
from ..phases import PHASE_SIGNALS, PhaseBinner, Phases, detect_phases_binned
from ..progress import Task
from ..replay import (
    PERIOD_ESTIMATE_ROWS,
    STREAM_BLOCK_ROWS,
    TWIN_REQUIRED,
    BlockReplay,
    ClockCheck,
    full_outputs,
    mode_for,
    nominal_period,
)
from ..sampling import StepHistogram
from ..signals import LOG_BY_NAME, LOG_SIGNALS, REPLAY_SIGNALS, Signal
from . import detail as detail_mod
from . import send as send_mod
from .detail import (
    DEFAULT_DETAIL,
    ENVELOPE_BINS,
    Detail,
    reduce_one,
    reduction_notes,
    series_kind,
)
from .documents import info_markdown_of, parameters_markdown
from .paths import TEMPERATURE_ERROR, TEMPERATURE_SET_PARAM, experiment_root
from .records import Event, PreparedLog, ReplaySource, Series, phase_events, rows_of, series_of
from .send import Clocks, arrow_times, send_columns, send_series, send_style

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr

#: Multi-rate signals that would be held onto the base clock (replay inputs, phase
#: signals, the logged controller flag): such a log is read whole.
_HELD = frozenset((*TWIN_REQUIRED, "spindle_speed_set_rpm", "controller_active",
                   "temperature_set_c", "temperature_hat_c", *PHASE_SIGNALS))


#: Rows per block (rounded up to whole envelope bins): at least the replay's period
#: estimate, which sees the first block.
BLOCK_ROWS = max(STREAM_BLOCK_ROWS, PERIOD_ESTIMATE_ROWS)


@dataclass(frozen=True, slots=True)
class StreamPlan:
    """A long MCAP log to be read and sent block by block (:func:`plan`): picklable, so
    a worker can plan and the process that holds the recording stream sends.

    Attributes
    ----------
    path
        The MCAP file.
    experiment
        Its parameters (the experiment file, else the stored ones), overrides applied.
    overrides
        ``section.key=value`` overrides (``--set``): the stored replay is recomputed.
    mode
        Controller mode asked for (None: automatic).
    engine
        Replay engine.
    detail
        What to record at full rate (:class:`fswlog.view.detail.Detail`).
    n_rows
        Base-clock rows (the ``/weld`` message count of the summary).
    records
        The metadata records of the file (from its summary).
    """

    path: str
    experiment: params_mod.Experiment
    overrides: tuple[str, ...]
    mode: str | None
    engine: str
    detail: Detail
    n_rows: int
    records: dict[str, dict[str, str]]

    def send(self, rec: rr.RecordingStream, p: PreparedLog,
             bar: Task | None = None) -> PreparedLog:
        """:func:`stream_into` *rec* (the protocol :func:`fswlog.view.recording.log_prepared`
        calls)."""
        return stream_into(rec, p, self, bar)


def _summary(path: str) -> tuple[dict[str, tuple[int, str, str, str, dict[str, str]]],
                                 dict[int, int], dict[str, dict[str, str]]] | None:
    """(topic → (id, schema, schema encoding, message encoding, metadata), channel id →
    messages, metadata records) of an MCAP file's summary; None without one."""
    from mcap.exceptions import McapError as LibMcapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            channels: dict[str, tuple[int, str, str, str, dict[str, str]]] = {}
            for ch in summary.channels.values():
                sch = summary.schemas.get(ch.schema_id)
                if ch.topic in channels or sch is None:
                    return None
                channels[ch.topic] = (ch.id, sch.name, sch.encoding, ch.message_encoding,
                                      dict(ch.metadata))
            records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            return channels, dict(summary.statistics.channel_message_counts), records
    except (OSError, LibMcapError, ValueError, EOFError, struct.error, KeyError):
        return None


def plan(path: str | os.PathLike[str], *, meta: str | None = None,
         overrides: tuple[str, ...] | list[str] = (), compare: object = (),
         mode: str | None = None, engine: str = "compiled",
         detail: Detail = DEFAULT_DETAIL) -> StreamPlan | None:
    """A :class:`StreamPlan` for *path* if it is a long MCAP log this module can stream
    (see the module text), else None (read it whole: :func:`fswlog.dataset.load`).
    Reads the summary only.

    Raises
    ------
    ParameterError
        A bad *meta* file or override.
    """
    p = os.fspath(path)
    if compare or not is_mcap(p) or not os.path.isfile(p):
        return None
    found = _summary(p)
    if found is None:
        return None
    channels, counts, records = found
    for topic, (_cid, schema, senc, menc, _meta) in channels.items():
        if expected_schema(topic) != schema or senc != "protobuf" or menc != "protobuf":
            return None
        name = topic[len(BASE_TOPIC) + 1:]
        if topic.startswith(BASE_TOPIC + "/") and name in _HELD:
            return None
    if BASE_TOPIC not in channels:
        return None
    n = counts.get(channels[BASE_TOPIC][0], 0)
    if n <= detail_mod.SHORT_ROWS:
        return None
    if REPLAY_TOPIC in channels and counts.get(channels[REPLAY_TOPIC][0], 0) != n:
        return None
    if meta:
        exp = params_mod.load(meta)
    else:
        params = {k: v for k, v in records.items() if k in PARAM_RECORDS}
        exp = params_mod.from_metadata(params, path=p) if params else params_mod.Experiment()
    if overrides:
        exp = params_mod.with_overrides(exp, list(overrides))
    return StreamPlan(path=p, experiment=exp, overrides=tuple(overrides), mode=mode,
                      engine=engine, detail=detail, n_rows=n, records=records)


def planned(sp: StreamPlan) -> PreparedLog:
    """The :class:`PreparedLog` that stands for *sp* until it is sent: root, title, path,
    rows and the plan."""
    root = experiment_root(WeldLog(time_s=np.empty(0), path=sp.path,
                                   experiment=sp.experiment))
    return PreparedLog(root=root, title=str(sp.experiment.experiment.id or root),
                       path=sp.path, n_rows=sp.n_rows, plan=sp)


# --- reductions of a base-clock series, block by block ------------------------------------


def _envelope_picks(v: np.ndarray, width: int, g0: int, n: int) -> np.ndarray:
    """:func:`fswlog.view.detail.envelope_indices` of a series of *n* samples, for its
    samples ``g0 … g0 + len(v)`` (*g0* a multiple of *width*; *v* whole bins unless it
    ends the series): the global indices picked there."""
    m = len(v)
    ends = ([0] if g0 == 0 else []) + ([m - 1] if g0 + m == n else [])
    picked = np.concatenate((detail_mod.bin_extreme_indices(v, width),
                             np.array(ends, dtype=np.int64)))
    return np.unique(picked[picked < m]) + g0


def _change_picks(v: np.ndarray, prev: float | None, g0: int, n: int) -> np.ndarray:
    """:func:`fswlog.view.detail.change_indices` of a series of *n* samples, for its
    samples ``g0 …`` (*prev*: the sample before, None at the start)."""
    w = v if prev is None else np.concatenate(([prev], v))
    nan = np.isnan(w)
    changed = np.flatnonzero((w[1:] != w[:-1]) & ~(nan[1:] & nan[:-1]))
    keep = changed + 1 if prev is None else changed
    ends = ([0] if g0 == 0 else []) + ([len(v) - 1] if g0 + len(v) == n else [])
    return np.unique(np.concatenate((keep, np.array(ends, dtype=np.int64)))) + g0


class _Base:
    """One series on the base clock: what is kept of it (all but ``full``) and its
    envelope (the y range)."""

    def __init__(self, template: Series, kind: str, n: int, width: int,
                 window: tuple[float, float] | None,
                 value: Callable[..., np.ndarray]) -> None:
        self.template, self.kind, self.n, self.width, self.window = (template, kind, n,
                                                                     width, window)
        self.value = value
        self.prev: float | None = None
        self.parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.y: list[tuple[np.ndarray, np.ndarray]] = []
        self.kept = 0

    def feed(self, g0: int, t: np.ndarray, v: np.ndarray) -> None:
        env = _envelope_picks(v, self.width, g0, self.n)
        self.y.append((t[env - g0], v[env - g0]))
        if self.kind == "full":
            return
        idx = env if self.kind == "envelope" else _change_picks(v, self.prev, g0, self.n)
        self.prev = float(v[-1])
        if self.window is not None:
            lo, hi = self.window
            idx = np.union1d(idx, g0 + np.flatnonzero((t >= lo) & (t <= hi)))
        local = idx - g0
        self.parts.append((t[local], idx.astype(np.int64), v[local]))
        self.kept += len(idx)

    def series(self) -> tuple[Series, bool]:
        """The series as recorded (full-rate: no samples, they were sent) with its y
        samples, and whether it was shortened."""
        yt = np.concatenate([p[0] for p in self.y])
        yv = np.concatenate([p[1] for p in self.y])
        if self.kind == "full" or self.kept == self.n:
            s = dataclasses.replace(self.template, y_time_s=yt, y_values=yv)
            return s, False
        s = dataclasses.replace(
            self.template, time_s=np.concatenate([p[0] for p in self.parts]),
            rows=np.concatenate([p[1] for p in self.parts]),
            values=np.concatenate([p[2] for p in self.parts]), y_time_s=yt, y_values=yv)
        return s, True


def _take_rows(q: deque[dict[str, np.ndarray]], m: int) -> dict[str, np.ndarray]:
    """The first *m* rows of the blocks in *q* (removed from it), as one block."""
    parts: list[dict[str, np.ndarray]] = []
    got = 0
    while got < m:
        b = q[0]
        nb = len(b["log_time_ns"])
        if got + nb <= m:
            parts.append(q.popleft())
            got += nb
        else:
            k = m - got
            parts.append({key: v[:k] for key, v in b.items()})
            q[0] = {key: v[k:] for key, v in b.items()}
            got = m
    if len(parts) == 1:
        return parts[0]
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


@dataclass
class _Replay:
    """Where the replay outputs come from, as :func:`fswlog.analysis.ensure_replay`
    decides it: ``use`` is ``replay`` (a session here), ``stored`` or None."""

    use: str | None
    source: ReplaySource
    mode: str | None
    notes: tuple[str, ...] = ()
    session: BlockReplay | None = None
    clock: ClockCheck | None = None


class _Run:
    """The state of one streamed log (see the module text)."""

    def __init__(self, rec: rr.RecordingStream, root: str, sp: StreamPlan,
                 bar: Task | None) -> None:
        self.rec, self.root, self.sp, self.bar = rec, root, sp, bar
        self.n = sp.n_rows
        self.width = -(-self.n // ENVELOPE_BINS)
        self.block_rows = -(-BLOCK_ROWS // self.width) * self.width
        self.base_q: deque[dict[str, np.ndarray]] = deque()
        self.rep_q: deque[dict[str, np.ndarray]] = deque()
        self.base_avail = self.rep_avail = 0
        self.has_replay_channel = False
        self.metadata: dict[str, dict[str, str]] = {}
        self.sparse_topics: list[str] = []  # multi-rate channels, in channel order
        self.multi_rate: list[str] = []  # channels marked multi_rate (kept if empty)
        self.sparse_channels: set[str] = set()  # every multi-rate channel's signal
        self.sparse: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self.time_s = np.empty(self.n)
        self.k = 0
        self.replay: _Replay | None = None
        self.fields: tuple[str, ...] = ()
        self.outputs: tuple[str, ...] = ()
        self.specs: list[tuple[str, _Base]] = []  # (key in the final order, series)
        self.t_hat: np.ndarray | None = None  # T̂ on every row (T̂ − T of a multi-rate T)
        self.binner = PhaseBinner()
        self.steps = StepHistogram()
        self.switch_on = False
        self.switches: list[tuple[int, float, bool]] = []
        self.switch_who = ""
        self.send_t: list[np.ndarray] = []
        self.send_v: list[list[np.ndarray]] = []
        self.send_rows = 0
        self.offsets = pa.array(np.arange(send_mod.SEND_ROWS + 1, dtype=np.int32))

    # --- input ---------------------------------------------------------------------------

    def channel(self, info: mcap.ChannelInfo) -> None:
        topic = info.topic
        if topic == REPLAY_TOPIC:
            self.has_replay_channel = True
        elif topic.startswith(BASE_TOPIC + "/") and topic not in (EXTRA_TOPIC,
                                                                  EXTRA_TEXT_TOPIC):
            name = topic[len(BASE_TOPIC) + 1:]
            self.sparse_channels.add(name)
            if info.metadata.get("fswlog.role") == "multi_rate" and name in LOG_BY_NAME:
                self.multi_rate.append(name)

    def base(self, columns: dict[str, np.ndarray]) -> None:
        self.base_q.append({k: np.array(v) for k, v in columns.items()})
        self.base_avail += len(columns["log_time_ns"])
        self.pump(final=False)

    def stored(self, columns: dict[str, np.ndarray]) -> None:
        if self.replay is not None and self.replay.use != "stored":
            return
        self.rep_q.append({k: np.array(v) for k, v in columns.items()})
        self.rep_avail += len(columns["log_time_ns"])
        self.pump(final=False)

    def sparse_block(self, name: str, t: np.ndarray, v: np.ndarray) -> None:
        if name not in self.sparse:
            self.sparse[name] = ([], [])
            self.sparse_topics.append(name)
        self.sparse[name][0].append(np.array(t, dtype=np.float64))
        self.sparse[name][1].append(np.array(v, dtype=np.float64))

    def pump(self, *, final: bool) -> None:
        """Process the rows that are ready, in blocks of :attr:`block_rows` (the last one
        shorter, when *final*)."""
        while True:
            if self.replay is None and not final and (
                    self.base_avail < self.block_rows
                    or (self.has_replay_channel and not self.rep_avail)):
                return
            stored = self.has_replay_channel and (self.replay is None
                                                  or self.replay.use == "stored")
            ready = min(self.base_avail, self.rep_avail) if stored else self.base_avail
            m = min(ready, self.block_rows)
            if m <= 0 or (m < self.block_rows and not final):
                return
            cols = _take_rows(self.base_q, m)
            self.base_avail -= m
            rep: dict[str, np.ndarray] = {}
            if stored:
                rep = _take_rows(self.rep_q, m)
                self.rep_avail -= m
            self.process(cols, rep)

    # --- one block ---------------------------------------------------------------------

    def start(self, first: dict[str, np.ndarray], rep_keys: set[str]) -> None:
        """Decide the replay (as :func:`fswlog.analysis.ensure_replay` with
        ``complete=True``) and the series, from the first block."""
        sp, exp = self.sp, self.sp.experiment
        self.fields = tuple(k for k in first if k not in ("log_time_ns", "time_s"))
        present = {k for k in first if k != "log_time_ns"} | self.sparse_channels
        stored_fields = {k for k in rep_keys if k not in ("log_time_ns", "time_s")}
        rec = sp.records.get("replay", {})
        stored_mode = rec.get("mode")
        needed = full_outputs(stored_mode) if stored_mode is not None else ()
        recompute = bool(sp.overrides) or sp.mode is not None
        explicit = bool(sp.overrides or sp.mode)
        if (stored_fields and all(k in stored_fields for k in needed) and not recompute):
            self.replay = _Replay("stored", "stored", stored_mode)
        else:
            mode = sp.mode
            if mode is None and stored_fields:
                mode = stored_mode  # completing or recomputing it: in its stored mode
            source: ReplaySource = ("recomputed" if stored_fields and recompute
                                    else "replayed")
            try:
                self.replay = self._session(first, mode or mode_for(present, exp),
                                            present, source)
            except InputError as err:
                if sp.mode is not None:
                    raise
                try:
                    self.replay = self._session(first, "off", present, source)
                except InputError:
                    if explicit:
                        raise err from None
                    warn(f"not replayed, showing the logged signals only: {err.message}",
                         path=sp.path)
                    self.replay = _Replay("stored" if stored_fields else None,
                                          "stored" if stored_fields else "none",
                                          stored_mode, (f"not replayed: {err.message}",))
                else:
                    warn(f"controller not replayed, showing the twin only: {err.message}",
                         path=sp.path)
                    self.replay.notes = (f"controller not replayed ({err.message}); twin "
                                         "only",)
        if self.replay.use != "stored":
            self.rep_q.clear()
            self.rep_avail = 0
        self.outputs = ()
        if self.replay.use == "stored":
            self.outputs = tuple(s.name for s in REPLAY_SIGNALS[1:] if s.name in stored_fields)

    def _session(self, first: dict[str, np.ndarray], mode: str, present: set[str],
                 source: ReplaySource) -> _Replay:
        sp = self.sp
        ts, how = nominal_period(sp.experiment, first["time_s"], sp.path)
        session = BlockReplay(sp.experiment, ts, mode, sp.engine, present, sp.path)
        return _Replay("replay", source, mode, (), session, ClockCheck(ts, how, sp.path))

    def make_specs(self, first: dict[str, np.ndarray], out: dict[str, np.ndarray]) -> None:
        """The base-clock series, in the order of the whole-file preparation."""
        sp, n = self.sp, self.n
        assert self.replay is not None
        if self.replay.use == "replay":
            self.outputs = tuple(s.name for s in REPLAY_SIGNALS[1:] if s.name in out)
        rows0 = np.empty(0, dtype=np.int64)
        t0 = np.empty(0)

        def add(key: str, sig: Signal, value: Callable[..., np.ndarray], *,
                replayed: bool = False, name: str | None = None) -> None:
            tpl = series_of(sig, t0, rows0, t0, replayed=replayed, name=name)
            kind = series_kind(tpl, n, sp.detail, n_values=n)
            self.specs.append((key, _Base(tpl, kind, n, self.width, sp.detail.window, value)))

        for s in LOG_SIGNALS[1:]:
            if s.name in first:
                add(f"log:{s.name}", s, lambda c, r, k=s.name: c[k])
        mode = self.replay.mode
        has_set = "temperature_set_c" in first or "temperature_set_c" in self.sparse_channels
        t_set = sp.experiment.controller.T_set_c
        if (self.outputs and mode in ("closed_loop", "shadow") and not has_set
                and t_set is not None):
            add("tset", TEMPERATURE_SET_PARAM,
                lambda c, r, x=float(t_set): np.full(len(c["time_s"]), x),
                name="T_set ([controller] T_set_c)")
        for name in self.outputs:
            add(f"rep:{name}", next(s for s in REPLAY_SIGNALS if s.name == name),
                lambda c, r, k=name: r[k], replayed=True)
        if "temperature_hat_replay_c" in self.outputs:
            if "temperature_c" in self.sparse_channels:
                self.t_hat = np.empty(n)  # T̂ − T at the multi-rate samples, at the end
            elif "temperature_c" in first:
                add("error", TEMPERATURE_ERROR,
                    lambda c, r: r["temperature_hat_replay_c"] - c["temperature_c"],
                    replayed=True)
        self.send_v = [[] for _ in self.specs]
        if "controller_active" in first:
            self.switch_who = "logged"
        elif "controller_active_replay" in self.outputs:
            self.switch_who = ("replay, shadow: not applied" if mode == "shadow"
                               else "replay")

    def process(self, cols: dict[str, np.ndarray], rep: dict[str, np.ndarray]) -> None:
        g0, m = self.k, len(cols["time_s"])
        if g0 + m > self.n:
            raise InputError(f"holds more {BASE_TOPIC} messages than its summary counts "
                             f"({self.n})", path=self.sp.path)
        if self.replay is None:
            self.start(cols, set(rep))
        assert self.replay is not None
        if tuple(k for k in cols if k not in ("log_time_ns", "time_s")) != self.fields:
            raise InputError(f"{BASE_TOPIC} messages with other fields than the first",
                             path=self.sp.path)
        t = cols["time_s"]
        out = rep
        if self.replay.use == "replay":
            assert self.replay.session is not None and self.replay.clock is not None
            self.replay.clock.feed(t)
            if not self.replay.clock.ok():
                raise self.replay.clock.error()
            out = self.replay.session.block(cols)
        if not self.specs:
            self.make_specs(cols, out)
        self.time_s[g0:g0 + m] = t
        if self.t_hat is not None:
            self.t_hat[g0:g0 + m] = out["temperature_hat_replay_c"]
        if g0:
            self.steps.add(np.array([t[0] - self.time_s[g0 - 1]]))
        self.steps.add(np.diff(t))
        self.binner.feed(t, {k: cols[k] for k in PHASE_SIGNALS if k in cols})
        self.track_switches(g0, t, cols, out)
        self.send_t.append(t)
        for i, (_key, b) in enumerate(self.specs):
            v = np.asarray(b.value(cols, out), dtype=np.float64)
            b.feed(g0, t, v)
            if b.kind == "full":
                self.send_v[i].append(v)
        self.send_rows += m
        self.k = g0 + m
        while self.send_rows >= send_mod.SEND_ROWS:
            self.flush(send_mod.SEND_ROWS)

    def track_switches(self, g0: int, t: np.ndarray, cols: dict[str, np.ndarray],
                       out: dict[str, np.ndarray]) -> None:
        if not self.switch_who:
            return
        flag = cols["controller_active"] if self.switch_who == "logged" else (
            out["controller_active_replay"])
        a = np.asarray(flag, dtype=float)
        on = np.isfinite(a) & (a != 0)
        prev = np.concatenate(([self.switch_on], on[:-1]))
        for i in np.flatnonzero(on != prev):
            self.switches.append((g0 + int(i), float(t[i]), bool(on[i])))
        self.switch_on = bool(on[-1])

    def flush(self, m: int) -> None:
        """Send the first *m* buffered rows of every full-rate series (one slice)."""
        t = np.concatenate(self.send_t) if len(self.send_t) > 1 else self.send_t[0]
        g0 = self.k - self.send_rows
        ns, rows = arrow_times(t[:m], np.arange(g0, g0 + m, dtype=np.int64))
        sent = 0
        for i, (_key, b) in enumerate(self.specs):
            if b.kind != "full":
                continue
            v = np.concatenate(self.send_v[i]) if len(self.send_v[i]) > 1 else self.send_v[i][0]
            send_columns(self.rec, f"/{self.root}/{b.template.leaf}", ns, rows, v[:m],
                         self.offsets)
            self.send_v[i] = [v[m:]] if len(v) > m else []
            sent += m
        self.send_t = [t[m:]] if len(t) > m else []
        self.send_rows -= m
        # wait for Rerun to encode and write what was sent: its queue would otherwise
        # grow with the log when the values come faster than it writes (--all)
        self.rec.flush()
        if self.bar is not None:
            self.bar.update(sent)

    # --- the end -----------------------------------------------------------------------

    def finish(self, p: PreparedLog) -> PreparedLog:
        self.pump(final=True)
        sp, n = self.sp, self.n
        if self.k != n or self.replay is None:
            raise InputError(f"holds {self.k} {BASE_TOPIC} messages where its summary counts "
                             f"{n}", path=sp.path)
        if self.send_rows:
            self.flush(self.send_rows)
        clocks = Clocks()
        by_key = {key: b for key, b in self.specs}
        series: list[Series] = []
        steps: list[str] = []
        envelopes: list[str] = []

        def note(s: Series, kind: str, shortened: bool) -> None:
            if shortened:
                (steps if kind == "step" else envelopes).append(s.leaf)

        def sparse_series(s: Series) -> None:
            kind = series_kind(s, n, sp.detail)
            out, shortened = reduce_one(s, n, sp.detail)
            send_series(self.rec, self.root, out, clocks)
            note(s, kind, shortened)
            series.append(out)

        def base_series(key: str) -> None:
            b = by_key[key]
            s, shortened = b.series()
            if b.kind == "full":
                send_style(self.rec, f"/{self.root}/{s.leaf}", s)
            else:
                send_series(self.rec, self.root, s, clocks)
            note(s, b.kind, shortened)
            series.append(s)

        sparse = self._sparse()
        for s in LOG_SIGNALS[1:]:
            if f"log:{s.name}" in by_key:
                base_series(f"log:{s.name}")
            elif s.name in sparse:
                t, v = sparse[s.name]
                sparse_series(series_of(s, t, rows_of(self.time_s, t), v))
        if "tset" in by_key:
            base_series("tset")
        for name in self.outputs:
            base_series(f"rep:{name}")
        if "error" in by_key:
            base_series("error")
        elif self.t_hat is not None and "temperature_c" in sparse:
            t, v = sparse["temperature_c"]
            r = rows_of(self.time_s, t)
            keep = r >= 0
            r, t, v = r[keep], t[keep], v[keep]
            sparse_series(series_of(TEMPERATURE_ERROR, t, r, self.t_hat[r] - v,
                                    replayed=True))
        reduced = reduction_notes(steps, envelopes, sp.detail.window)
        phases = self._phases()
        notes = (*self.replay.notes, *reduced)
        meta = {k: v for k, v in self.metadata.items() if k not in PARAM_RECORDS}
        exp = sp.experiment
        done = dataclasses.replace(
            p, n_rows=n, series=tuple(series), events=tuple(self._events(phases)),
            info_md=info_markdown_of(
                sp.path, exp, p.root, n_rows=n, span_s=(float(self.time_s[0]),
                                                        float(self.time_s[-1])),
                sparse_counts={k: len(sparse[k][0]) for k in sparse}, metadata=meta,
                source=self.replay.source, mode=self.replay.mode, notes=notes,
                phases=phases, variants=(), overrides=sp.overrides),
            parameters_md=parameters_markdown(exp, p.title),
            replay_source=self.replay.source, replay_mode=self.replay.mode,
            weld_window=None if phases is None else (float(phases.weld[0]),
                                                     float(phases.weld[1])),
            notes=notes, reduced=reduced, plan=None, sent=True)
        self.send_events(done)
        return done

    def _sparse(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The multi-rate signals, as :func:`fswlog.dataset.read_mcap` keeps them: those
        with samples in channel order, then the empty ones marked multi-rate."""
        out = {name: (np.concatenate(self.sparse[name][0]),
                      np.concatenate(self.sparse[name][1])) for name in self.sparse_topics}
        for name in self.multi_rate:
            if name not in out:
                out[name] = (np.empty(0), np.empty(0))
        return out

    def _phases(self) -> Phases | None:
        """The weld phases from the streamed bins, their warnings repeated with the file
        named; None (and a warning) when they are not found."""
        path = self.sp.path
        info = self.sp.experiment.experiment
        failure = "the sample period is longer than the phase grid's resolution"
        phases: Phases | None = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", FswlogWarning)
            bins = self.binner.finish(self.steps.median())
            if bins is not None:
                try:
                    phases = detect_phases_binned(bins, weld_start_s=info.weld_start_s,
                                                  weld_end_s=info.weld_end_s)
                except FswlogError as err:
                    failure = err.message
        for w in caught:
            msg = w.message.message if isinstance(w.message, FswlogWarning) else str(w.message)
            warn(msg, path=path)
        if phases is None:
            warn(f"weld phases not found: {failure}", path=path)
        return phases

    def _events(self, phases: Phases | None) -> list[Event]:
        t, n = self.time_s, self.n

        def row_at(x: float) -> int:
            return max(0, min(n - 1, int(np.searchsorted(t, x, side="left"))))

        ev = phase_events(phases, row_at)
        ev += [Event(time, row, f"controller {'on' if on else 'off'} ({self.switch_who})",
                     "CONTROL") for row, time, on in self.switches]
        ev.sort(key=lambda e: (e.time_s, e.row))
        return ev

    def send_events(self, p: PreparedLog) -> None:
        send_mod.send_documents(self.rec, p)


class _ViewScan(StrictScan):
    """The scan's hooks: channels, order and fields checked as
    :func:`fswlog.dataset.read_mcap` checks them; every block handed to the run."""

    def __init__(self, run: _Run) -> None:
        super().__init__()
        self.run = run

    def channel(self, info: mcap.ChannelInfo) -> None:
        if self.check_channel(info):
            self.run.channel(info)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self.run.metadata[name] = values

    def chunk(self, body: bytes | None, data: bytes) -> None:
        if body is None:
            self.fail("a message outside any chunk")

    def block(self, topic: str, columns: dict[str, np.ndarray]) -> None:
        if topic not in self.topics:
            return self.fail(f"messages on {topic} without a channel")
        if bad_fields(columns):
            return self.fail(f"a field of {topic} does not match its schema")
        if not self.in_order(topic, columns["log_time_ns"]):
            return None
        if topic == BASE_TOPIC:
            if "time_s" not in columns:
                return self.fail(f"{BASE_TOPIC} has no time_s")
            if self.increasing(topic, columns["time_s"]) and len(columns["time_s"]):
                self.run.base(columns)
        elif topic == REPLAY_TOPIC:
            if len(columns["log_time_ns"]):
                self.run.stored(columns)
        elif topic not in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC):
            name = topic[len(BASE_TOPIC) + 1:]
            if "time_s" not in columns or name not in columns:
                return self.fail(f"{topic} lacks a field")
            if self.increasing(topic, columns["time_s"]):
                self.run.sparse_block(name, columns["time_s"], columns[name])
        return None


def stream_into(rec: rr.RecordingStream, p: PreparedLog, sp: StreamPlan,
                bar: Task | None = None) -> PreparedLog:
    """Read *sp*'s file block by block and send it to *rec* under ``p.root`` (see the
    module text); returns the log as sent (``sent``: its full-rate series hold their
    y-range samples only).

    Raises
    ------
    InputError, McapError
        The file is not what its summary says (another count, a channel fswlog does not
        read, messages out of order), or a replay asked for cannot run. Nothing of it is
        left half-sent in a file: the ``.rrd`` is written atomically and removed on an
        error.
    """
    run = _Run(rec, p.root, sp, bar)
    hooks = _ViewScan(run)
    contents = mcap.scan(sp.path, hooks)
    if hooks.odd is not None or contents is None:
        raise InputError(f"cannot be read block by block: {hooks.odd or 'the scan stopped'}",
                         path=sp.path)
    return run.finish(p)


__all__ = ["StreamPlan", "plan", "planned", "stream_into"]
