"""What ``report rmspe`` reads of a replayed MCAP file, in memory that does not grow
with the log: one scan (:func:`fswlog.mcap.scan`) that keeps only what the report's
statistics need, then a few chunks read again.

The scan (:func:`survey`) checks every channel as :func:`fswlog.dataset.read_mcap`
would read it, reduces the weld phases' signals to the bin medians of the detection grid
(:class:`fswlog.phases.PhaseBinner`), keeps the sample period as a histogram of the time
steps and the thermocouple's native samples (10 Hz), and joins ``/weld`` and
``/replay`` row by row: T̂ and the replay flags are kept at the thermocouple's rows only,
and per run of joined rows (a *segment*, about one chunk) the n_set range, the largest
torque sensitivity and whether the observer saturated. Once the phases give the window,
:func:`window_values` reduces the segments inside it and reads again only the chunks of
the (at most two) segments the window cuts, and of any segment a thermocouple sample
arrived too late for (:func:`fswlog.mcap.read_chunks`).

Whenever a file is not the plain case (a channel :func:`~fswlog.dataset.read_mcap`
would leave out or warn about, a truncated file, a multi-rate phase signal, no stored
T̂, any warning) :attr:`Survey.odd` says why and the report reads the file whole
instead, as before (re-replaying it if it lacks T̂): the numbers are the same either
way.
"""

from __future__ import annotations

import math
import os
import warnings
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .. import mcap
from ..dataset import (
    BASE_TOPIC,
    EXTRA_TEXT_TOPIC,
    EXTRA_TOPIC,
    REPLAY_TOPIC,
    StrictScan,
    _column_names,
    bad_fields,
)
from ..errors import FswlogError
from ..mcap import ChannelInfo, read_chunks
from ..mcap.decode import Block
from ..phases import PHASE_SIGNALS, PhaseBinner, PhaseBins
from ..replay import PERIOD_ESTIMATE_ROWS
from ..sampling import StepHistogram

#: The replay outputs ``report rmspe`` reads (T̂, the flags, the loop-gain input).
T_HAT = "temperature_hat_replay_c"
REPLAY_FIELDS = (T_HAT, "input_held", "step_skipped", "soft_sensor_ill_conditioned",
                 "observer_saturated", "torque_sensitivity_nm_per_k")
#: The replay outputs read at the thermocouple's rows.
ROW_FIELDS = (T_HAT, "input_held", "step_skipped", "soft_sensor_ill_conditioned",
              "observer_saturated")
#: Logged signals the report reads on the base clock (as a multi-rate channel they
#: would be held onto it: the report then reads the file whole).
_BASE_CLOCK_SIGNALS = (*PHASE_SIGNALS, "spindle_speed_set_rpm")
_TC = "temperature_c"
#: Joined rows kept for thermocouple samples that arrive after their rows' chunks
#: (a later sample's rows are read again).
BUFFER_ROWS = 65536


@dataclass
class Survey:
    """Pass 1 over a replayed file (:func:`survey`).

    ``odd`` is None for a file the report can read block by block, else why not.
    """

    path: str
    odd: str | None = None
    n_rows: int = 0
    t_first: float = math.nan
    t_last: float = math.nan
    #: the first :data:`fswlog.replay.PERIOD_ESTIMATE_ROWS` times (nominal period) [s]
    first_times: np.ndarray = field(default_factory=lambda: np.empty(0))
    median_step_s: float = math.nan
    bins: PhaseBins | None = None
    #: canonical signals of the log (dense fields of /weld and multi-rate channels)
    signals: set[str] = field(default_factory=set)
    replay_fields: set[str] = field(default_factory=set)
    tc_time_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    tc_c: np.ndarray = field(default_factory=lambda: np.empty(0))
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    channels: list[ChannelInfo] = field(default_factory=list)
    #: per /weld and /replay: (chunk offset, first row of the topic in that chunk)
    chunks: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    segments: _Segments | None = None
    #: base-clock row of each thermocouple sample (−1: before the first row; −2: not
    #: placed yet, see ``late``)
    tc_rows: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    #: per replay field of :data:`ROW_FIELDS`: its values at ``tc_rows``
    at_rows: dict[str, np.ndarray] = field(default_factory=dict)
    #: thermocouple samples whose rows were no longer kept: (sample index, segment)
    late: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


@dataclass
class _Segments:
    """Runs of joined /weld and /replay rows ``[a, b)`` with their first and last time
    [s] and the reductions the window needs (NaN / −inf / False where none)."""

    a: np.ndarray
    b: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    n_lo: np.ndarray
    n_hi: np.ndarray
    sens: np.ndarray
    sat: np.ndarray


class _Join:
    """/weld and /replay joined row by row as their blocks arrive (either may run ahead:
    its blocks wait), reduced per segment; the thermocouple samples placed on their
    rows."""

    def __init__(self, out: Survey) -> None:
        self.out = out
        self.fields: list[str] | None = None
        self.weld: deque[tuple[np.ndarray, np.ndarray | None]] = deque()
        self.rep: deque[dict[str, np.ndarray]] = deque()
        self.done = 0
        self.t_done = -math.inf
        self.seg: dict[str, list[float]] = {k: [] for k in
                                            ("a", "b", "t0", "t1", "n_lo", "n_hi", "sens",
                                             "sat")}
        self.buffer: deque[tuple[int, int, np.ndarray, dict[str, np.ndarray]]] = deque()
        self.buffered = 0
        self.pending_t: list[np.ndarray] = []
        self.n_tc = 0
        self.placed: list[tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]] = []

    def weld_block(self, t: np.ndarray, nset: np.ndarray | None) -> None:
        self.weld.append((np.array(t, dtype=float),
                          None if nset is None else np.array(nset, dtype=float)))
        self._advance()

    def replay_block(self, columns: Block) -> None:
        if self.fields is None:
            self.fields = [f for f in REPLAY_FIELDS if f in columns]
        n = len(columns["log_time_ns"])
        self.rep.append({f: (np.array(columns[f], dtype=float) if f in columns
                             else np.full(n, np.nan)) for f in self.fields}
                        | {"_n": np.empty(n)})
        self._advance()

    def tc_block(self, t: np.ndarray) -> None:
        self.pending_t.append(np.arange(self.n_tc, self.n_tc + t.size))
        self.pending_t.append(np.array(t, dtype=float))
        self.n_tc += t.size
        self._place(final=False)

    def _advance(self) -> None:
        moved = False
        while self.weld and self.rep:
            t, nset = self.weld[0]
            rep = self.rep[0]
            m = min(t.size, rep["_n"].size)
            self._segment(t[:m], None if nset is None else nset[:m],
                          {f: v[:m] for f, v in rep.items() if f != "_n"})
            if m == t.size:
                self.weld.popleft()
            else:
                self.weld[0] = (t[m:], None if nset is None else nset[m:])
            if m == rep["_n"].size:
                self.rep.popleft()
            else:
                self.rep[0] = {f: v[m:] for f, v in rep.items()}
            moved = True
        if moved:
            self._place(final=False)

    def _segment(self, t: np.ndarray, nset: np.ndarray | None,
                 rep: dict[str, np.ndarray]) -> None:
        a = self.done
        seg = self.seg
        seg["a"].append(a)
        seg["b"].append(a + t.size)
        seg["t0"].append(float(t[0]))
        seg["t1"].append(float(t[-1]))
        lo, hi = _finite_range(nset)
        seg["n_lo"].append(lo)
        seg["n_hi"].append(hi)
        sens = rep.get("torque_sensitivity_nm_per_k")
        seg["sens"].append(_finite_max(sens))
        sat = rep.get("observer_saturated")
        seg["sat"].append(float(sat is not None and bool(np.any(sat == 1.0))))
        index = len(seg["a"]) - 1
        self.buffer.append((index, a, t, {f: rep[f] for f in ROW_FIELDS if f in rep}))
        self.buffered += t.size
        while self.buffered - self.buffer[0][2].size >= BUFFER_ROWS:
            self.buffered -= self.buffer.popleft()[2].size
        self.done = a + t.size
        self.t_done = float(t[-1])

    def _place(self, *, final: bool) -> None:
        """Place the pending thermocouple samples whose row is known (at or before the
        last joined row; every one if *final*)."""
        if not self.pending_t or not self.seg["a"]:
            return
        idx = np.concatenate(self.pending_t[0::2])
        tt = np.concatenate(self.pending_t[1::2])
        cut = tt.size if final else int(np.searchsorted(tt, self.t_done, side="right"))
        self.pending_t = [idx[cut:], tt[cut:]] if cut < tt.size else []
        if not cut:
            return
        idx, tt = idx[:cut], tt[:cut]
        t0 = np.asarray(self.seg["t0"])
        which = np.searchsorted(t0, tt, side="right") - 1
        before = which < 0
        if before.any():
            self.placed.append((idx[before], np.full(int(before.sum()), -1, dtype=np.int64),
                                {}))
        first_kept = self.buffer[0][0] if self.buffer else len(t0)
        late = (which >= 0) & (which < first_kept)
        if late.any():
            self.out.late.append((idx[late], which[late]))
        for index, a, t, vals in self.buffer:
            sel = which == index
            if not sel.any():
                continue
            j = np.searchsorted(t, tt[sel], side="right") - 1
            self.placed.append((idx[sel], a + j, {f: v[j] for f, v in vals.items()}))

    def finish(self, n_rows: int) -> bool:
        """Place the last samples; False if /weld and /replay did not join row by row."""
        if self.weld or self.rep or self.done != n_rows or self.fields is None:
            return False
        if set(self.fields) != set(REPLAY_FIELDS) & self.out.replay_fields:
            return False  # a field missing from the first messages: read it whole
        self._place(final=True)
        out = self.out
        rows = np.full(self.n_tc, -2, dtype=np.int64)
        at = {f: np.full(self.n_tc, np.nan) for f in ROW_FIELDS if f in self.fields}
        for idx, r, vals in self.placed:
            rows[idx] = r
            for f, v in vals.items():
                at[f][idx] = v
        out.tc_rows, out.at_rows = rows, at
        seg = self.seg
        out.segments = _Segments(
            a=np.asarray(seg["a"], dtype=np.int64), b=np.asarray(seg["b"], dtype=np.int64),
            t0=np.asarray(seg["t0"]), t1=np.asarray(seg["t1"]),
            n_lo=np.asarray(seg["n_lo"]), n_hi=np.asarray(seg["n_hi"]),
            sens=np.asarray(seg["sens"]), sat=np.asarray(seg["sat"], dtype=bool))
        return True


def _finite_range(v: np.ndarray | None) -> tuple[float, float]:
    """(min, max) of the finite values of *v*; NaN, NaN if none."""
    if v is None:
        return math.nan, math.nan
    v = v[np.isfinite(v)]
    return (float(v.min()), float(v.max())) if v.size else (math.nan, math.nan)


def _finite_max(v: np.ndarray | None) -> float:
    """The largest finite value of *v*; −inf if none."""
    if v is None:
        return -math.inf
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else -math.inf


class _Survey(StrictScan):
    def __init__(self, out: Survey) -> None:
        super().__init__()
        self.out = out
        self.rows: dict[str, int] = {}
        self.binner = PhaseBinner()
        self.bin_names: tuple[str, ...] | None = None
        self.steps = StepHistogram()
        self.first: list[np.ndarray] = []
        self.n_first = 0
        self.tc_t: list[np.ndarray] = []
        self.tc_v: list[np.ndarray] = []
        self.extra_width: int | None = None
        self.sparse: set[str] = set()  # multi-rate signals
        self.join = _Join(out)
        self.offset: int | None = None  # of the chunk being delivered (None: loose)
        self.chunk_of: dict[str, int | None] = {}

    def channel(self, info: ChannelInfo) -> None:
        if not self.check_channel(info):
            return
        topic = info.topic
        name = topic[len(BASE_TOPIC) + 1:]
        if topic.startswith(BASE_TOPIC + "/") and topic not in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC):
            if name in _BASE_CLOCK_SIGNALS:
                return self.fail(f"{name} is multi-rate")
            if info.metadata.get("fswlog.role") == "multi_rate":
                self.sparse.add(name)  # kept by read_mcap even without a sample
        if topic == EXTRA_TOPIC:
            names = _column_names(info.metadata)
            if names is None:
                return self.fail("no column names for /weld/extra")
            self.extra_width = len(names)
        if topic == EXTRA_TEXT_TOPIC and _column_names(info.metadata) is None:
            return self.fail("no column names for /weld/extra_text")

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self.out.metadata[name] = values

    def chunk_record(self, offset: int) -> None:
        self.offset = offset

    def chunk(self, body: bytes | None, data: bytes) -> None:
        if body is None:
            self.offset = None

    def _chunk_start(self, topic: str, row: int) -> None:
        """Note where the rows of *topic* in the current chunk start (to read it again)."""
        if self.offset is None:
            return self.fail(f"a {topic} message outside any chunk")
        if self.chunk_of.get(topic, -1) != self.offset:
            self.chunk_of[topic] = self.offset
            self.out.chunks.setdefault(topic, []).append((self.offset, row))

    def block(self, topic: str, columns: Block) -> None:
        if topic not in self.topics:
            return self.fail(f"messages on {topic} without a channel")
        if bad_fields(columns):
            return self.fail(f"a field of {topic} does not match its schema")
        if not self.in_order(topic, columns["log_time_ns"]):
            return
        n = len(columns["log_time_ns"])
        row = self.rows.get(topic, 0)
        self.rows[topic] = row + n
        if topic == BASE_TOPIC:
            self._chunk_start(topic, row)
            self._weld(columns)
        elif topic == REPLAY_TOPIC:
            self._chunk_start(topic, row)
            self.out.replay_fields.update(k for k in columns if k != "log_time_ns")
            if n:
                self.join.replay_block(columns)
        elif topic == EXTRA_TOPIC:
            vals = columns.get("values")
            if vals is None or vals.ndim != 2 or vals.shape[1] != self.extra_width:
                self.fail("/weld/extra values do not fit its column names")
        else:
            name = topic[len(BASE_TOPIC) + 1:]
            if "time_s" not in columns or name not in columns:
                return self.fail(f"{topic} lacks a field")
            t = columns["time_s"]
            if not self.increasing(topic, t):
                return
            self.sparse.add(name)
            if name == _TC:
                self.tc_t.append(np.array(t, dtype=float))
                self.tc_v.append(np.array(columns[name], dtype=float))
                self.join.tc_block(t)

    def _weld(self, columns: Block) -> None:
        if "time_s" not in columns:
            return self.fail("/weld has no time_s")
        t = columns["time_s"]
        prev = self.last_t.get(BASE_TOPIC)
        if not self.increasing(BASE_TOPIC, t) or not t.size:
            return
        self.out.signals.update(k for k in columns if k not in ("log_time_ns", "time_s"))
        if prev is None:
            self.out.t_first = float(t[0])
        else:
            self.steps.add(np.array([t[0] - prev]))
        self.steps.add(np.diff(t))
        self.out.t_last = float(t[-1])
        if self.n_first < PERIOD_ESTIMATE_ROWS:
            take = t[:PERIOD_ESTIMATE_ROWS - self.n_first]
            self.first.append(np.array(take, dtype=float))
            self.n_first += take.size
        names = tuple(k for k in PHASE_SIGNALS if k in columns)
        if self.bin_names is None:
            self.bin_names = names
        elif names != self.bin_names:
            return self.fail("a phase signal is missing from some /weld messages")
        self.binner.feed(t, {k: columns[k] for k in names})
        self.join.weld_block(t, columns.get("spindle_speed_set_rpm"))

    def text(self, topic: str, log_time_ns: int, values: list[str]) -> None:
        if not self.in_order(topic, np.array([log_time_ns], dtype=np.uint64)):
            return
        self.rows[topic] = self.rows.get(topic, 0) + 1

    def finish(self, contents: mcap.McapContents | None) -> None:
        out = self.out
        if out.odd is not None:
            return
        if contents is None:
            out.odd = "scan stopped"
            return
        if contents.truncated_at is not None:
            out.odd = "truncated"
            return
        if contents.unknown:
            out.odd = "channels fswlog does not read"
            return
        n = self.rows.get(BASE_TOPIC, 0)
        out.n_rows = n
        if n < 2:
            out.odd = "fewer than two rows"
            return
        for topic in (EXTRA_TOPIC, EXTRA_TEXT_TOPIC, REPLAY_TOPIC):
            if topic in self.rows and self.rows[topic] != n:
                out.odd = f"{topic} has {self.rows[topic]} rows for {n} of /weld"
                return
        if REPLAY_TOPIC not in self.rows or T_HAT not in out.replay_fields:
            out.odd = "no stored T̂"  # replayed on the fly (analysis.ensure_replay)
            return
        if _TC not in self.sparse:
            out.odd = "no multi-rate thermocouple"
            return
        out.signals |= self.sparse
        out.median_step_s = self.steps.median()
        out.first_times = (np.concatenate(self.first) if self.first else np.empty(0))
        out.bins = self.binner.finish(out.median_step_s)
        if out.bins is None:
            out.odd = "coarse clock"
            return
        if self.tc_t:
            out.tc_time_s = np.concatenate(self.tc_t)
            out.tc_c = np.concatenate(self.tc_v)
        if not self.join.finish(n):
            out.odd = "/weld and /replay do not join row by row"
            return
        out.channels = [self.topics[k] for k in (BASE_TOPIC, REPLAY_TOPIC)]


def survey(path: str) -> Survey:
    """Pass 1 over a replayed MCAP file (see the module docstring). Never raises for a
    bad file: a file :func:`~fswlog.dataset.read_mcap` would reject or warn about comes
    back with :attr:`Survey.odd` set (reading it whole then says what is wrong)."""
    out = Survey(os.fspath(path))
    hooks = _Survey(out)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            contents = mcap.scan(out.path, hooks)
    except (FswlogError, OSError) as err:
        out.odd = f"error: {err}"
        return out
    out.odd = hooks.odd
    if caught:
        out.odd = out.odd or f"warning: {caught[0].message}"
        return out
    hooks.finish(contents)
    return out




@dataclass
class WindowValues:
    """What the report reduces over its window, and the thermocouple samples placed."""

    n_set_min_rpm: float | None
    n_set_max_rpm: float | None
    #: largest finite torque sensitivity in the window (NaN: none) [N·m/K]
    max_sensitivity_nm_per_k: float
    #: observer_saturated is 1.0 on some row of the window
    saturated: bool


def window_values(s: Survey, window: tuple[float, float]) -> WindowValues | None:
    """Reduce survey *s* (``odd`` None) over the evaluation *window* [s]: the segments
    inside it from the survey, the (at most two) it cuts — and those with late
    thermocouple samples, which are placed in ``s.tc_rows`` / ``s.at_rows`` — from their
    chunks, read again. None if the file changed since the survey."""
    seg = s.segments
    assert seg is not None
    w0, w1 = window
    inside = (seg.t0 >= w0) & (seg.t1 <= w1)
    cut = ~inside & ~((seg.t1 < w0) | (seg.t0 > w1))
    n_lo = seg.n_lo[inside]
    n_hi = seg.n_hi[inside]
    lo = float(np.nanmin(n_lo)) if np.isfinite(n_lo).any() else math.inf
    hi = float(np.nanmax(n_hi)) if np.isfinite(n_hi).any() else -math.inf
    sens = float(seg.sens[inside].max()) if inside.any() else -math.inf
    sat = bool(seg.sat[inside].any())
    late_idx = (np.concatenate([x[0] for x in s.late]) if s.late
                else np.empty(0, dtype=np.int64))
    late_seg = (np.concatenate([x[1] for x in s.late]) if s.late
                else np.empty(0, dtype=np.int64))
    need = sorted(set(np.flatnonzero(cut).tolist()) | set(late_seg.tolist()))
    if need:
        rows = _read_rows(s, [(int(seg.a[i]), int(seg.b[i])) for i in need])
        if rows is None:
            return None
        for i, (t, nset, rep) in zip(need, rows, strict=True):
            if cut[i]:
                win = (t >= w0) & (t <= w1)
                a, b = _finite_range(None if nset is None else nset[win])
                if math.isfinite(a):
                    lo, hi = min(lo, a), max(hi, b)
                sv = rep.get("torque_sensitivity_nm_per_k")
                sens = max(sens, _finite_max(None if sv is None else sv[win]))
                st = rep.get("observer_saturated")
                sat = sat or (st is not None and bool(np.any(st[win] == 1.0)))
            mine = late_idx[late_seg == i]
            if mine.size:
                j = np.searchsorted(t, s.tc_time_s[mine], side="right") - 1
                s.tc_rows[mine] = int(seg.a[i]) + j
                for f, v in s.at_rows.items():
                    v[mine] = rep[f][j]
    if np.any(s.tc_rows == -2):
        return None
    have = lo <= hi
    return WindowValues(n_set_min_rpm=lo if have else None, n_set_max_rpm=hi if have else None,
                        max_sensitivity_nm_per_k=sens if sens > -math.inf else math.nan,
                        saturated=sat)


_RowsOf = tuple[np.ndarray, np.ndarray | None, dict[str, np.ndarray]]


def _read_rows(s: Survey, ranges: list[tuple[int, int]]) -> list[_RowsOf] | None:
    """/weld time_s and n_set and the replay fields of the rows ``[a, b)`` of each range,
    from the chunks that hold them."""
    fields = {BASE_TOPIC: {"time_s", "spindle_speed_set_rpm"},
              REPLAY_TOPIC: set(REPLAY_FIELDS)}
    plan: dict[str, list[list[int]]] = {}
    offsets: list[int] = []
    for topic in (BASE_TOPIC, REPLAY_TOPIC):
        chunks = s.chunks.get(topic, [])
        starts = np.array([r for _o, r in chunks], dtype=np.int64)
        per: list[list[int]] = []
        for a, b in ranges:
            i0 = int(np.searchsorted(starts, a, side="right")) - 1
            i1 = int(np.searchsorted(starts, b, side="left"))
            per.append(list(range(max(i0, 0), i1)))
            offsets += [chunks[i][0] for i in per[-1]]
        plan[topic] = per
    order = sorted(set(offsets))
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            got = dict(zip(order, read_chunks(s.path, order, s.channels, fields),
                           strict=True))
    except (FswlogError, OSError):
        return None
    if caught:
        return None
    out: list[_RowsOf] = []
    for k, (a, b) in enumerate(ranges):
        cols: dict[str, dict[str, np.ndarray]] = {}
        for topic in (BASE_TOPIC, REPLAY_TOPIC):
            chunks = s.chunks[topic]
            parts: list[Block] = []
            first = None
            for i in plan[topic][k]:
                off, r0 = chunks[i]
                first = r0 if first is None else first
                parts += [blk for tp, blk in got[off] if tp == topic]
            if first is None or not parts:
                return None
            n = sum(len(p["log_time_ns"]) for p in parts)
            names = set().union(*parts)
            merged = {f: np.concatenate([p[f] if f in p else np.full(len(p["log_time_ns"]),
                                                                     np.nan)
                                         for p in parts]) for f in names}
            if first > a or first + n < b:
                return None
            cols[topic] = {f: v[a - first: b - first] for f, v in merged.items()}
        weld, rep = cols[BASE_TOPIC], cols[REPLAY_TOPIC]
        if "time_s" not in weld:
            return None
        out.append((weld["time_s"], weld.get("spindle_speed_set_rpm"),
                    {f: v for f, v in rep.items() if f != "log_time_ns"}))
    return out


__all__ = ["T_HAT", "REPLAY_FIELDS", "ROW_FIELDS", "BUFFER_ROWS", "Survey", "survey",
           "WindowValues", "window_values"]
