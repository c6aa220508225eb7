"""Weld logs and their replays on Rerun timelines, with a ready layout (``fswlog view``).

Every canonical signal of a log and every replay output goes to Rerun with
``send_columns`` (one call per entity, never a per-sample ``log``) on two timelines:

- ``weld_time`` — a duration timeline, ``round(time_s · 1e9)`` nanoseconds;
- ``sample`` — a sequence timeline, the base-clock row. A multi-rate signal (the 10 Hz
  thermocouple) keeps its native samples: each carries its own time and the base-clock
  row it was logged in (the last row at or before its time).

Entity paths come from the data model, one function for all of them
(:func:`entity_path`): ``/<experiment>/<Signal.group>/<Signal.label>[_<variant>]``, e.g.
``/exp01/temperature/measured``, ``/exp01/temperature/twin`` (the replay's T̂),
``/exp01/torque/model``, ``/exp01/temperature/twin_K_i_800`` (a ``--compare`` replay).
Two entities are derived here: ``temperature/error`` (T̂ − T at the thermocouple
samples) and, for a controller replay whose log has no set-point signal, ``temperature/set``
from ``[controller] T_set_c``. Besides the series each experiment gets
``/<experiment>/events`` (phases and controller on/off as a text log),
``/<experiment>/info`` and ``/<experiment>/parameters`` (static markdown).

Several files make ONE recording with a campaign layout: a tab per experiment
(``rrb.Tabs``). The blueprint travels inside the recording (``send_blueprint``); in an
``.rrd`` file it is a separate blueprint store next to the recording store.

Preparation (:func:`prepare_file`, :func:`prepare`) is separate from logging
(:func:`build_recording`): it returns a :class:`PreparedLog` of plain numpy arrays and
strings, so files can be prepared in a process pool and logged in the parent.
"""

from __future__ import annotations

import dataclasses
import os
import re
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import params as params_mod
from .dataset import WeldLog
from .errors import (
    FswlogError,
    FswlogWarning,
    InputError,
    ParameterError,
    warn,
)
from .signals import LOG_SIGNALS, REPLAY_SIGNALS, Signal

if TYPE_CHECKING:  # pragma: no cover
    import rerun as rr
    import rerun.blueprint as rrb

#: Application id of every recording fswlog writes.
APPLICATION_ID = "fswlog"
#: Timeline names.
TIME_TIMELINE = "weld_time"
SAMPLE_TIMELINE = "sample"

#: Derived entity: T̂ − T at the thermocouple's samples (not a stored signal).
TEMPERATURE_ERROR = Signal("temperature_error_k", "K", "temperature_difference", "temperature",
                           "error", 0, "Replayed T̂ minus the thermocouple T at T's samples.")
#: Derived entity: the experiment's constant set point when the log has no signal.
TEMPERATURE_SET_PARAM = Signal("temperature_set_c", "°C", "temperature", "temperature", "set", 0,
                               "Set point r from [controller] T_set_c (constant).")

_NOT_ENTITY = re.compile(r"[^A-Za-z0-9_\-]+")
_RAW_EXTENSIONS = (".replay.mcap", ".mcap", ".csv.gz", ".csv", ".tsv", ".txt", ".parquet",
                   ".mat", ".mf4", ".mdf")


# --- the entity-path mapping -----------------------------------------------------------


def sanitise(text: str) -> str:
    """*text* as one entity-path part: letters, digits, ``_`` and ``-``; every other run
    of characters becomes ``_`` (``"weld 3.replay"`` → ``"weld_3_replay"``)."""
    out = _NOT_ENTITY.sub("_", text).strip("_")
    return out or "log"


def entity_path(root: str, signal: Signal, variant: str | None = None) -> str:
    """The entity path of *signal* under experiment *root*: the one mapping of fswlog.

    ``/<root>/<signal.group>/<signal.label>``, with ``_<variant>`` appended to the label
    for a ``--compare`` replay (``/exp01/temperature/twin_K_i_800``).
    """
    return f"/{root}/{entity_leaf(signal, variant)}"


def entity_leaf(signal: Signal, variant: str | None = None) -> str:
    """The part of :func:`entity_path` below the experiment: ``group/label[_variant]``."""
    label = signal.label if not variant else f"{signal.label}_{variant}"
    return f"{signal.group}/{label}"


def experiment_root(log: WeldLog) -> str:
    """The experiment's entity root: ``[experiment] id``, else the file stem, sanitised."""
    info = log.experiment.experiment if log.experiment is not None else None
    if info is not None and info.id:
        return sanitise(str(info.id))
    if log.path:
        name = os.path.basename(log.path)
        for ext in _RAW_EXTENSIONS:
            if name.lower().endswith(ext) and len(name) > len(ext):
                name = name[: -len(ext)]
                break
        return sanitise(name)
    return "log"


# --- panels and series styles -------------------------------------------------------------


@dataclass(frozen=True)
class Panel:
    """One time-series view of the layout."""

    key: str
    title: str
    place: str  # "main", "internals" or "motion"
    y: str  # y-range rule: "data", "error", "flag"


#: The views, in layout order. The main column mirrors the paper's Figs. 4–6.
PANELS: tuple[Panel, ...] = (
    Panel("temperature", "Temperature T, T̂ [°C]", "main", "data"),
    Panel("error", "Error T̂ − T [K]", "main", "error"),
    Panel("speed", "Spindle speed n, n_set [1/min]", "main", "data"),
    Panel("torque", "Spindle torque: measured vs model [N·m]", "main", "data"),
    Panel("force", "Axial force F_z [N]", "main", "data"),
    Panel("flags", "Soft-sensor and controller flags [0/1]", "internals", "flag"),
    Panel("torque_terms", "Torque terms M_a, M_I and observer error e [N·m]", "internals",
          "data"),
    Panel("sensitivity", "Sensitivity |∂M_p/∂T| [N·m/K]", "internals", "data"),
    Panel("controller", "L1 controller σ̂, u [1/min]", "internals", "data"),
    Panel("welding_speed", "Welding speed v [mm/min]", "motion", "data"),
    Panel("tool_position", "Tool position [mm]", "motion", "data"),
)
PANEL_BY_KEY = {p.key: p for p in PANELS}

#: (group, label) → (panel, legend name, colour, kind, step, visible).
#: kind is ``line`` (rr.SeriesLines) or ``points`` (rr.SeriesPoints); step draws the line
#: as a staircase (commands and flags change at a step).
_STYLE: dict[tuple[str, str], tuple[str, str, tuple[int, int, int], str, bool, bool]] = {
    ("temperature", "measured"): ("temperature", "T (thermocouple)", (214, 39, 40), "line",
                                  False, True),
    ("temperature", "twin"): ("temperature", "T̂ (replay)", (31, 119, 180), "line", False, True),
    ("temperature", "online_twin"): ("temperature", "T̂ (online, logged)", (23, 190, 207),
                                     "line", False, True),
    ("temperature", "set"): ("temperature", "T_set", (40, 40, 40), "line", True, True),
    ("temperature", "error"): ("error", "T̂ − T", (148, 103, 189), "points", False, True),
    ("speed", "actual"): ("speed", "n (measured)", (44, 160, 44), "line", False, True),
    ("speed", "set"): ("speed", "n_set (logged)", (40, 40, 40), "line", True, True),
    ("speed", "replay_set"): ("speed", "n_set (replay)", (255, 127, 14), "line", True, True),
    ("torque", "measured"): ("torque", "M_s (measured)", (127, 127, 127), "line", False, True),
    ("torque", "model"): ("torque", "M̂_s (model)", (31, 119, 180), "line", False, True),
    ("torque", "process_model"): ("torque", "M_p (process model)", (140, 86, 75), "line",
                                  False, True),
    ("torque", "acceleration"): ("torque_terms", "M_a (acceleration)", (227, 119, 194), "line",
                                 False, True),
    ("torque", "idle"): ("torque_terms", "M_I (idle)", (188, 189, 34), "line", False, True),
    ("torque", "error"): ("torque_terms", "e = M̂_s − M_s", (148, 103, 189), "line", False,
                          True),
    ("force", "actual"): ("force", "F_z (measured)", (31, 119, 180), "line", False, True),
    ("force", "set"): ("force", "F_z,set", (40, 40, 40), "line", True, True),
    ("soft_sensor", "sensitivity"): ("sensitivity", "|∂M_p/∂T|", (140, 86, 75), "line", False,
                                     True),
    ("soft_sensor", "ill_conditioned"): ("flags", "ill-conditioned", (214, 39, 40), "line",
                                         True, True),
    ("soft_sensor", "saturated"): ("flags", "observer saturated", (255, 127, 14), "line", True,
                                   True),
    ("soft_sensor", "input_held"): ("flags", "input held", (127, 127, 127), "line", True, True),
    ("soft_sensor", "step_skipped"): ("flags", "step skipped", (188, 189, 34), "line", True,
                                      True),
    ("controller", "active"): ("flags", "controller on (logged)", (44, 160, 44), "line", True,
                               True),
    ("controller", "active_replay"): ("flags", "controller on (replay)", (31, 119, 180), "line",
                                      True, True),
    ("controller", "sigma_hat"): ("controller", "σ̂ (L1 estimate)", (148, 103, 189), "line",
                                  False, True),
    ("controller", "filter_output"): ("controller", "u (filter output)", (255, 127, 14), "line",
                                      False, True),
    ("controller", "predictor"): ("temperature", "ŷ (L1 predictor)", (188, 189, 34), "line",
                                  False, False),
    ("motion", "welding_speed"): ("welding_speed", "v", (31, 119, 180), "line", False, True),
    ("motion", "tool_position"): ("tool_position", "x", (31, 119, 180), "line", False, True),
}

#: Colours of the ``--compare`` replays, in order.
VARIANT_COLOURS: tuple[tuple[int, int, int], ...] = (
    (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)


def _style(signal: Signal) -> tuple[str, str, tuple[int, int, int], str, bool, bool]:
    key = (signal.group, signal.label)
    if key in _STYLE:
        return _STYLE[key]
    return ("torque_terms" if signal.group == "torque" else "flags", signal.name,
            (127, 127, 127), "line", False, True)


# --- prepared data (plain, picklable) ------------------------------------------------------


@dataclass
class Series:
    """One entity's samples and how to draw them.

    ``rows`` is the base-clock row of each sample (the ``sample`` timeline); -1 for a
    sample before the log's first row (it is logged on ``weld_time`` only).
    """

    leaf: str
    signal: str
    time_s: np.ndarray
    rows: np.ndarray
    values: np.ndarray
    panel: str
    name: str
    colour: tuple[int, int, int]
    kind: str = "line"
    step: bool = False
    visible: bool = True
    replayed: bool = False


@dataclass
class Event:
    """One annotation on the ``events`` text log."""

    time_s: float
    row: int
    text: str
    level: str


@dataclass(frozen=True)
class Variant:
    """One ``--compare`` replay: a parameter set and the suffix of its entities."""

    key: str
    value: str
    suffix: str

    @property
    def assignment(self) -> str:
        return f"{self.key}={self.value}"


@dataclass
class PreparedLog:
    """Everything :func:`build_recording` logs for one weld: plain arrays and strings."""

    root: str
    title: str
    path: str | None
    n_rows: int
    series: list[Series] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    info_md: str = ""
    parameters_md: str = ""
    replay_source: str = "none"  # stored, replayed, recomputed, none
    replay_mode: str | None = None
    variants: tuple[Variant, ...] = ()
    weld_window: tuple[float, float] | None = None
    notes: list[str] = field(default_factory=list)

    def leaves(self) -> list[str]:
        return [s.leaf for s in self.series]

    def describe(self) -> str:
        """One line for the command's output."""
        rep = {"stored": "stored replay", "replayed": "replayed on the fly",
               "recomputed": "stored replay recomputed", "none": "no replay"}[self.replay_source]
        if self.replay_mode:
            rep += f" ({self.replay_mode})"
        extra = f", {len(self.variants)} compared replay(s)" if self.variants else ""
        return (f"/{self.root}: {self.n_rows} rows, {len(self.series)} series, {rep}{extra}"
                + (f" [{self.path}]" if self.path else ""))


# --- --compare ----------------------------------------------------------------------------


def _value_suffix(text: str) -> str:
    return sanitise(text.replace("-", "m").replace(".", "p").replace("+", ""))


def parse_compare(spec: str | Sequence[str] | None) -> tuple[Variant, ...]:
    """Parse ``--compare KEY=V1,V2,...`` (one text or several) into replay variants.

    Each text sweeps one parameter; several texts give the union of their variants (not
    the product). The entity suffix is ``<key>_<value>`` with ``.`` → ``p`` and
    ``-`` → ``m`` in the value: ``twin.K_i=800,1200`` → ``K_i_800``, ``K_i_1200``.

    Raises
    ------
    ParameterError
        A malformed text, an unknown parameter, an invalid value or a duplicate variant.
    """
    if spec is None:
        return ()
    texts = [spec] if isinstance(spec, str) else list(spec)
    out: list[Variant] = []
    seen: set[str] = set()
    for text in texts:
        if "=" not in text:
            raise ParameterError(f"--compare {text!r}: expected section.key=V1,V2,... "
                                 "(e.g. twin.K_i=800,1200)")
        key, rhs = (s.strip() for s in text.split("=", 1))
        values = [v.strip() for v in rhs.split(",")]
        if "." not in key or not all(values):
            raise ParameterError(f"--compare {text!r}: expected section.key=V1,V2,... "
                                 "(e.g. twin.K_i=800,1200)")
        for v in values:
            try:
                params_mod.with_overrides(params_mod.Experiment(), [f"{key}={v}"])
            except ParameterError as err:
                msg = err.message
                prefix = f"--set {key + '=' + v!r}: "
                msg = msg[len(prefix):] if msg.startswith(prefix) else msg
                raise ParameterError(f"--compare {text!r}: {msg}") from err
            suffix = f"{sanitise(key.split('.', 1)[1])}_{_value_suffix(v)}"
            if suffix in seen:
                raise ParameterError(f"--compare {text!r}: {key}={v} is given twice")
            seen.add(suffix)
            out.append(Variant(key=key, value=v, suffix=suffix))
    return tuple(out)


# --- preparation -------------------------------------------------------------------------


def _rows_of(base_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The base-clock row each sample time falls in (last row at or before it; -1 before
    the first row)."""
    return (np.searchsorted(base_t, t, side="right") - 1).astype(np.int64)


def _series(signal: Signal, t: np.ndarray, rows: np.ndarray, values: np.ndarray,
            variant: Variant | None = None, variant_index: int = 0, *,
            replayed: bool = False) -> Series:
    panel, name, colour, kind, step, visible = _style(signal)
    if variant is not None:
        name = f"{name} [{variant.assignment}]"
        colour = VARIANT_COLOURS[variant_index % len(VARIANT_COLOURS)]
    return Series(leaf=entity_leaf(signal, variant.suffix if variant else None),
                  signal=signal.name, time_s=np.asarray(t, dtype=np.float64),
                  rows=np.asarray(rows, dtype=np.int64),
                  values=np.asarray(values, dtype=np.float64), panel=panel, name=name,
                  colour=colour, kind=kind, step=step, visible=visible,
                  replayed=replayed)


def _thermocouple(log: WeldLog) -> tuple[np.ndarray, np.ndarray] | None:
    if "temperature_c" in log.sparse:
        t, v = log.sparse["temperature_c"]
    elif "temperature_c" in log.signals:
        t, v = log.time_s, log.signals["temperature_c"]
    else:
        return None
    return np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64)


def _replay_series(log: WeldLog, replay: dict[str, np.ndarray], variant: Variant | None,
                   variant_index: int) -> list[Series]:
    rows = np.arange(log.n_rows, dtype=np.int64)
    out = []
    for s in REPLAY_SIGNALS[1:]:
        if s.name in replay:
            v = np.asarray(replay[s.name], dtype=np.float64)
            n = min(len(v), log.n_rows)
            out.append(_series(s, log.time_s[:n], rows[:n], v[:n], variant, variant_index,
                               replayed=True))
    tc = _thermocouple(log)
    if tc is not None and "temperature_hat_replay_c" in replay:
        t, v = tc
        r = _rows_of(log.time_s, t)
        keep = r >= 0
        t_hat = np.asarray(replay["temperature_hat_replay_c"], dtype=np.float64)
        r, t, v = r[keep], t[keep], v[keep]
        keep = r < len(t_hat)
        r, t, v = r[keep], t[keep], v[keep]
        out.append(_series(TEMPERATURE_ERROR, t, r, t_hat[r] - v, variant, variant_index,
                           replayed=True))
    return out


def _obtain_replay(log: WeldLog, *, recompute: bool, mode: str | None, engine: str,
                   explicit: bool) -> tuple[dict[str, np.ndarray] | None, str, str | None,
                                             list[str]]:
    """(replay outputs, source, mode, notes). Uses the stored replay unless *recompute*
    (overrides given), a *mode* is asked for, or the log has none."""
    from .replay import replay_log

    stored = log.replay or None
    rec = log.metadata.get("replay", {}) if isinstance(log.metadata, dict) else {}
    if stored and not recompute and mode is None:
        return stored, "stored", rec.get("mode"), []
    source = "recomputed" if stored else "replayed"
    work = dataclasses.replace(log, replay=None)
    notes: list[str] = []
    try:
        work, rep = replay_log(work, engine=engine, mode=mode)
    except InputError as err:
        if mode is not None:
            raise
        try:  # the controller needs what the log may lack: fall back to the twin alone
            work, rep = replay_log(dataclasses.replace(log, replay=None), engine=engine,
                                   mode="off")
        except InputError:
            if explicit:
                raise err from None
            notes.append(f"not replayed: {err.message}")
            warn(f"not replayed, showing the logged signals only: {err.message}",
                 path=log.path)
            return stored, "stored" if stored else "none", rec.get("mode"), notes
        notes.append(f"controller not replayed ({err.message}); twin only")
        warn(f"controller not replayed, showing the twin only: {err.message}", path=log.path)
    return work.replay, source, rep.mode, notes


def _detect_phases(log: WeldLog):
    from .phases import detect_phases

    def sig(name: str) -> np.ndarray | None:
        return log.signal(name)[0] if log.has(name) else None

    info = log.experiment.experiment if log.experiment is not None else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FswlogWarning)
        try:
            phases = detect_phases(
                log.time_s, welding_speed_mm_min=sig("welding_speed_mm_min"),
                tool_position_mm=sig("tool_position_mm"), axial_force_n=sig("axial_force_n"),
                spindle_speed_rpm=sig("spindle_speed_rpm"),
                weld_start_s=None if info is None else info.weld_start_s,
                weld_end_s=None if info is None else info.weld_end_s)
        except FswlogError as err:
            phases = None
            failure = err.message
    for w in caught:  # again, with the file named
        msg = w.message.message if isinstance(w.message, FswlogWarning) else str(w.message)
        warn(msg, path=log.path)
    if phases is None:
        warn(f"weld phases not found: {failure}", path=log.path)
    return phases


def _switches(t: np.ndarray, flag: np.ndarray) -> list[tuple[int, bool]]:
    """Rows where a 0/1 flag switches on (True) or off (False)."""
    a = np.asarray(flag, dtype=float)
    on = (np.isfinite(a) & (a != 0)).astype(np.int8)
    d = np.diff(np.concatenate(([0], on)))
    out = [(int(i), True) for i in np.flatnonzero(d == 1)]
    out += [(int(i), False) for i in np.flatnonzero(d == -1)]
    return sorted(out)


def _events(log: WeldLog, phases: Any, replay: dict[str, np.ndarray] | None,
            mode: str | None) -> list[Event]:
    t = log.time_s
    ev: list[Event] = []

    def row_at(x: float) -> int:
        return int(max(0, min(log.n_rows - 1, np.searchsorted(t, x, side="left"))))

    if phases is not None:
        how = {"welding_speed": "by welding speed", "tool_position": "by tool position",
               "force_speed": "by axial force and spindle speed",
               "experiment": "from the experiment file",
               "whole_log": "whole log"}.get(phases.method, phases.method)
        for name in ("plunge", "dwell", "weld", "retract"):
            iv = getattr(phases, name)
            if iv is None:
                continue
            suffix = f" ({how})" if name == "weld" else ""
            ev.append(Event(float(iv[0]), row_at(iv[0]), f"{name} begins{suffix}", "PHASE"))
            ev.append(Event(float(iv[1]), row_at(iv[1]), f"{name} ends", "PHASE"))
    if log.has("controller_active"):
        flag, who = log.signal("controller_active")[0], "logged"
    elif replay and "controller_active_replay" in replay:
        flag = replay["controller_active_replay"]
        who = "replay, shadow: not applied" if mode == "shadow" else "replay"
    else:
        flag = None
    if flag is not None and log.n_rows:
        for i, on in _switches(t, flag[: log.n_rows]):
            if i < log.n_rows:
                ev.append(Event(float(t[i]), i, f"controller {'on' if on else 'off'} ({who})",
                                "CONTROL"))
    ev.sort(key=lambda e: (e.time_s, e.row))
    return ev


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v).replace("|", "\\|").replace("\n", " ")


def _info_md(log: WeldLog, root: str, *, source: str, mode: str | None, notes: list[str],
             phases: Any, variants: Sequence[Variant], overrides: Sequence[str]) -> str:
    exp = log.experiment or params_mod.Experiment()
    e = exp.experiment
    t = log.time_s
    span = f"{t[0]:g}–{t[-1]:g} s" if log.n_rows else "empty"
    rep = {"stored": "stored replay", "replayed": "replayed on the fly",
           "recomputed": "stored replay recomputed", "none": "none"}[source]
    if mode:
        rep += f", controller mode {mode}"
        if mode == "shadow":
            rep += " (shadow: what the controller would have commanded, not applied)"
    rows = [
        ("file", os.path.basename(log.path) if log.path else "–"),
        ("experiment", e.id or root),
        ("alloy", e.alloy), ("joint type", e.joint_type),
        ("welding speed [mm/min]", e.welding_speed_mm_min),
        ("axial force [N]", e.axial_force_n),
        ("sample period [s]", e.sample_period_s or "median step"),
        ("rows", f"{log.n_rows} ({span})"),
        ("multi-rate signals", ", ".join(f"{k} ({len(v[0])} samples)"
                                         for k, v in log.sparse.items()) or "–"),
        ("replay", rep),
        ("overrides", " ".join(f"--set {o}" for o in overrides) or "–"),
        ("compared", ", ".join(v.assignment for v in variants) or "–"),
        ("phases", phases.describe() if phases is not None else "not found"),
        ("simulated", "yes" if e.simulated else "no"),
    ]
    lines = [f"# {e.id or root}", "", "| | |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in rows]
    if e.notes:
        lines += ["", "## Notes", "", str(e.notes)]
    if notes:
        lines += ["", "## View notes", ""] + [f"- {n}" for n in notes]
    for name, record in sorted(log.metadata.items()):
        if name.startswith("_") or not isinstance(record, dict) or not record:
            continue
        lines += ["", f"## {name}", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in sorted(record.items())]
    return "\n".join(lines) + "\n"


def _parameters_md(exp: params_mod.Experiment, title: str) -> str:
    lines = [f"# Parameters of {title}", "", "| parameter | value |", "|---|---|"]
    lines += [f"| `{k}` | {_fmt(v)} |" for k, v in params_mod.flat(exp).items()]
    return "\n".join(lines) + "\n"


def prepare(log: WeldLog, *, overrides: Sequence[str] = (),
            compare: str | Sequence[str] | Sequence[Variant] | None = None,
            mode: str | None = None, engine: str = "compiled") -> PreparedLog:
    """Everything to show of one weld log, as a :class:`PreparedLog`.

    The stored replay is used as it is unless *overrides* (``section.key=value``) or a
    *mode* is given: then, or when the log has no replay, the log is replayed with
    :func:`fswlog.replay.replay_log`. If the automatic replay cannot run the controller
    (no set point), the twin is replayed alone; if the twin cannot run either, the logged
    signals are shown alone (both with a warning). Each *compare* variant is a further
    replay with its parameter set, logged with the variant's suffix.

    *log* itself is not modified.

    Raises
    ------
    ParameterError
        A bad override or compare text.
    InputError
        A replay that was asked for (overrides, mode, compare) cannot run.
    """
    variants = _variants(compare)
    if mode is not None and mode == "auto":
        mode = None
    exp = log.experiment or params_mod.Experiment()
    if overrides:
        exp = params_mod.with_overrides(exp, list(overrides))
    log = dataclasses.replace(log, experiment=exp)
    root = experiment_root(log)
    title = exp.experiment.id or root
    explicit = bool(overrides or variants or mode)
    replay, source, rmode, notes = _obtain_replay(log, recompute=bool(overrides), mode=mode,
                                                  engine=engine, explicit=explicit)
    out = PreparedLog(root=root, title=str(title), path=log.path, n_rows=log.n_rows,
                      replay_source=source, replay_mode=rmode, variants=variants, notes=notes)
    rows = np.arange(log.n_rows, dtype=np.int64)
    for s in LOG_SIGNALS[1:]:
        if s.name in log.signals:
            out.series.append(_series(s, log.time_s, rows, log.signals[s.name]))
        elif s.name in log.sparse:
            t, v = log.sparse[s.name]
            out.series.append(_series(s, t, _rows_of(log.time_s, np.asarray(t, float)), v))
    if (replay and rmode in ("closed_loop", "shadow") and not log.has("temperature_set_c")
            and exp.controller.T_set_c is not None):
        s = _series(TEMPERATURE_SET_PARAM, log.time_s, rows,
                    np.full(log.n_rows, float(exp.controller.T_set_c)))
        s.name = "T_set ([controller] T_set_c)"
        out.series.append(s)
    if replay:
        out.series += _replay_series(log, replay, None, 0)
    for i, var in enumerate(variants):
        vexp = params_mod.with_overrides(exp, [var.assignment])
        vlog = dataclasses.replace(log, experiment=vexp, replay=None)
        vrep, _src, _m, vnotes = _obtain_replay(vlog, recompute=True, mode=mode or rmode,
                                                engine=engine, explicit=True)
        out.notes += [f"{var.assignment}: {n}" for n in vnotes]
        out.series += [s for s in _replay_series(log, vrep or {}, var, i)
                       if PANEL_BY_KEY[s.panel].place == "main"]
    phases = _detect_phases(log) if log.n_rows >= 2 else None
    if phases is not None:
        out.weld_window = (float(phases.weld[0]), float(phases.weld[1]))
    out.events = _events(log, phases, replay, rmode)
    out.info_md = _info_md(log, root, source=source, mode=rmode, notes=out.notes,
                           phases=phases, variants=variants, overrides=overrides)
    out.parameters_md = _parameters_md(exp, str(title))
    return out


def _variants(compare: str | Sequence[str] | Sequence[Variant] | None) -> tuple[Variant, ...]:
    if compare is None:
        return ()
    if isinstance(compare, str):
        return parse_compare(compare)
    items = list(compare)
    if items and all(isinstance(v, Variant) for v in items):
        return tuple(items)  # type: ignore[arg-type]
    return parse_compare([str(v) for v in items])


def prepare_file(path: str | os.PathLike[str], *, meta: str | None = None,
                 overrides: Sequence[str] = (),
                 compare: str | Sequence[str] | Sequence[Variant] | None = None,
                 mode: str | None = None, engine: str = "compiled") -> PreparedLog:
    """Load *path* (MCAP or a raw log, :func:`fswlog.dataset.load`) and :func:`prepare`
    it. A plain top-level function with picklable arguments and result, for a process
    pool."""
    from .dataset import load

    log = load(path, meta=meta)
    return prepare(log, overrides=overrides, compare=compare, mode=mode, engine=engine)


# --- logging to Rerun ----------------------------------------------------------------------


def _unique_roots(prepared: Sequence[PreparedLog]) -> list[PreparedLog]:
    used: set[str] = set()
    out = []
    for p in prepared:
        root, k = p.root, 2
        while root in used:
            root, k = f"{p.root}_{k}", k + 1
        used.add(root)
        out.append(p if root == p.root else dataclasses.replace(p, root=root))
    return out


def _send_series(rec: rr.RecordingStream, root: str, s: Series) -> None:
    import rerun as rr

    path = f"/{root}/{s.leaf}"
    if not len(s.values):
        return
    ns = np.round(s.time_s * 1e9).astype(np.int64).astype("timedelta64[ns]")
    inside = s.rows >= 0
    if inside.all():
        rec.send_columns(path, indexes=[rr.TimeColumn(TIME_TIMELINE, duration=ns),
                                        rr.TimeColumn(SAMPLE_TIMELINE, sequence=s.rows)],
                         columns=rr.Scalars.columns(scalars=s.values))
    else:  # samples before the log's first row have no row: weld_time only
        if inside.any():
            rec.send_columns(path, indexes=[
                rr.TimeColumn(TIME_TIMELINE, duration=ns[inside]),
                rr.TimeColumn(SAMPLE_TIMELINE, sequence=s.rows[inside])],
                columns=rr.Scalars.columns(scalars=s.values[inside]))
        rec.send_columns(path, indexes=[rr.TimeColumn(TIME_TIMELINE, duration=ns[~inside])],
                         columns=rr.Scalars.columns(scalars=s.values[~inside]))
    if s.kind == "points":
        style: Any = rr.SeriesPoints(names=[s.name], colors=[s.colour], markers=["circle"],
                                     marker_sizes=[2.5], visible_series=[s.visible])
    else:
        style = rr.SeriesLines(
            names=[s.name], colors=[s.colour], widths=[1.5], visible_series=[s.visible],
            interpolation_mode="StepAfter" if s.step else "Linear")
    rec.log(path, style, static=True)


def log_prepared(rec: rr.RecordingStream, p: PreparedLog) -> None:
    """Send one prepared weld to *rec*: series, styles, events, documents."""
    import rerun as rr

    for s in p.series:
        _send_series(rec, p.root, s)
    if p.events:
        ns = np.round(np.array([e.time_s for e in p.events]) * 1e9).astype(np.int64)
        rec.send_columns(f"/{p.root}/events", indexes=[
            rr.TimeColumn(TIME_TIMELINE, duration=ns.astype("timedelta64[ns]")),
            rr.TimeColumn(SAMPLE_TIMELINE, sequence=[e.row for e in p.events])],
            columns=rr.TextLog.columns(text=[e.text for e in p.events],
                                       level=[e.level for e in p.events]))
    rec.log(f"/{p.root}/info", rr.TextDocument(p.info_md, media_type=rr.MediaType.MARKDOWN),
            static=True)
    rec.log(f"/{p.root}/parameters",
            rr.TextDocument(p.parameters_md, media_type=rr.MediaType.MARKDOWN), static=True)


def build_recording(logs: Iterable[WeldLog | PreparedLog], *,
                    compare: str | Sequence[str] | Sequence[Variant] | None = None,
                    overrides: Sequence[str] = (), mode: str | None = None,
                    engine: str = "compiled", recording_id: str | None = None,
                    send_blueprint: bool = True) -> rr.RecordingStream:
    """One Rerun recording of *logs*, with the default blueprint, and no sink yet.

    A :class:`WeldLog` is prepared here (:func:`prepare` with *compare*, *overrides*,
    *mode*); a :class:`PreparedLog` is logged as it is. The stream buffers everything in
    memory until a sink is attached (:func:`write_rrd`, ``rec.spawn()``,
    ``rec.serve_grpc()``), which receives the buffer; nothing is shown or written before.
    Experiments with the same root get ``_2``, ``_3`` ... appended.
    """
    rec, _prepared = _build(logs, compare=compare, overrides=overrides, mode=mode,
                            engine=engine, recording_id=recording_id,
                            send_blueprint=send_blueprint)
    return rec


def _build(logs: Iterable[WeldLog | PreparedLog], *, compare: Any = None,
           overrides: Sequence[str] = (), mode: str | None = None, engine: str = "compiled",
           recording_id: str | None = None,
           send_blueprint: bool = True) -> tuple[rr.RecordingStream, list[PreparedLog]]:
    import rerun as rr

    prepared = [x if isinstance(x, PreparedLog) else
                prepare(x, overrides=overrides, compare=compare, mode=mode, engine=engine)
                for x in logs]
    if not prepared:
        raise InputError("no weld log to show")
    prepared = _unique_roots(prepared)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)
    rec.send_recording_name("fswlog view: " + ", ".join(p.title for p in prepared))
    for p in prepared:
        log_prepared(rec, p)
    if send_blueprint:
        rec.send_blueprint(blueprint(prepared), make_active=True, make_default=True)
    return rec, prepared


# --- the blueprint ----------------------------------------------------------------------


def _y_range(panel: Panel, series: Sequence[Series],
             window: tuple[float, float] | None) -> tuple[float, float] | None:
    """The y range of a view: flags 0–1; the error symmetric, 1.2 × its 99th percentile
    |T̂ − T| in the weld phase (at least ±5 K); other views the full range of the logged
    series and the 1st–99th percentiles of the replayed ones (an observer's start-up
    transient does not squash the plot), 5 % margin, from zero for magnitudes near it."""
    if panel.y == "flag":
        return (-0.05, 1.05)
    if panel.y == "error":
        parts = []
        for s in series:
            m = np.isfinite(s.values)
            if window is not None and np.any(m & (s.time_s >= window[0])
                                             & (s.time_s <= window[1])):
                m &= (s.time_s >= window[0]) & (s.time_s <= window[1])
            parts.append(np.abs(s.values[m]))
        a = np.concatenate(parts) if parts else np.array([])
        if not a.size:
            return None
        b = max(5.0, 1.2 * float(np.percentile(a, 99)))
        return (-b, b)
    lows, highs = [], []
    for s in series:
        if not s.visible:
            continue
        v = s.values[np.isfinite(s.values)]
        if not v.size:
            continue
        if s.replayed:
            lo_s, hi_s = np.percentile(v, [1.0, 99.0])
        else:
            lo_s, hi_s = v.min(), v.max()
        lows.append(float(lo_s))
        highs.append(float(hi_s))
    if not lows:
        return None
    lo_d, hi_d = min(lows), max(highs)
    pad = 0.05 * (hi_d - lo_d) if hi_d > lo_d else max(1.0, 0.05 * abs(hi_d))
    lo, hi = lo_d - pad, hi_d + pad
    if lo_d >= 0 and lo < 0.3 * (hi - lo):
        lo = 0.0  # non-negative data starting near zero: start the axis at zero
    return (lo, hi)


def experiment_layout(p: PreparedLog) -> rrb.Container:
    """The layout of one weld: the paper's panels left, information and internals right."""
    import rerun.blueprint as rrb

    by_panel: dict[str, list[Series]] = {}
    for s in p.series:
        by_panel.setdefault(s.panel, []).append(s)
    views: dict[str, list[Any]] = {"main": [], "internals": [], "motion": []}
    for panel in PANELS:
        members = by_panel.get(panel.key)
        if not members:
            continue
        rng = _y_range(panel, members, p.weld_window)
        views[panel.place].append(rrb.TimeSeriesView(
            origin=f"/{p.root}", contents=[f"/{p.root}/{s.leaf}" for s in members],
            name=panel.title, axis_y=rrb.ScalarAxis(range=rng) if rng else None,
            plot_legend=rrb.PlotLegend(corner="RightTop", visible=True)))
    info = rrb.Vertical(
        rrb.TextDocumentView(origin=f"/{p.root}/info", contents="$origin", name="Experiment"),
        rrb.TextLogView(origin=f"/{p.root}/events", contents="$origin",
                        name="Phases and controller"),
        row_shares=[3, 1], name="Info")
    side: list[Any] = [info]
    if views["internals"]:
        side.append(rrb.Vertical(*views["internals"], name="Internals"))
    if views["motion"]:
        side.append(rrb.Vertical(*views["motion"], name="Motion"))
    side.append(rrb.TextDocumentView(origin=f"/{p.root}/parameters", contents="$origin",
                                     name="Parameters"))
    right = rrb.Tabs(*side, active_tab=0, name="Details")
    if not views["main"]:
        return rrb.Horizontal(right, name=p.title)
    shares = [2.0 if v.name == "Temperature T, T̂ [°C]" else 1.0 for v in views["main"]]
    main = rrb.Vertical(*views["main"], row_shares=shares, name="Figures")
    return rrb.Horizontal(main, right, column_shares=[3, 1], name=p.title)


def blueprint(prepared: Sequence[PreparedLog]) -> rrb.Blueprint:
    """The default blueprint: one experiment's layout, or a tab per experiment."""
    import rerun.blueprint as rrb

    layouts = [experiment_layout(p) for p in prepared]
    root: Any = layouts[0] if len(layouts) == 1 else rrb.Tabs(*layouts, active_tab=0,
                                                              name="Campaign")
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIME_TIMELINE, state="expanded"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"),
                         auto_views=False, auto_layout=False)


# --- sinks -----------------------------------------------------------------------------------


def _check_output(out: str | os.PathLike[str], *, force: bool) -> str:
    from .outputs import check_output

    return check_output(out, force=force)


def write_rrd(rec: rr.RecordingStream, out: str | os.PathLike[str], *,
              force: bool = False) -> None:
    """Write *rec* (and its buffered data) to *out* and close it, so the ``.rrd`` footer
    is written. Atomic: a temporary file next to *out* is renamed over it at the end.

    Raises
    ------
    OutputExistsError
        *out* exists and not *force*, or its folder does not exist.
    FswlogError
        The file cannot be written (disk full, read-only folder).
    """
    from .outputs import atomic_path

    # rerun creates the temporary file itself; it is renamed over *out* at the end
    with atomic_path(out, force=force) as tmp:
        rec.save(tmp)
        rec.flush()
        rec.disconnect()
        if not os.path.exists(tmp):
            raise FswlogError("Rerun wrote nothing: logging is disabled (environment "
                              "variable RERUN=off?)", path=os.fspath(out))


def _open(paths: Sequence[str | os.PathLike[str]], *, meta: str | None,
          overrides: Sequence[str], compare: Any, mode: str | None,
          engine: str, recording_id: str | None = None, jobs: int | None = 1,
          progress: Any = None) -> tuple[rr.RecordingStream, list[PreparedLog]]:
    if not paths:
        raise InputError("no weld log to show")
    variants = _variants(compare)
    if overrides:
        params_mod.with_overrides(params_mod.Experiment(), list(overrides))  # fail early
    from functools import partial

    from .parallel import map_ordered

    done = [0]

    def finished(i: int, _r: Any) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], len(paths), str(paths[i]))

    prepared = map_ordered(partial(prepare_file, meta=meta, overrides=overrides,
                                   compare=variants, mode=mode, engine=engine),
                           list(paths), jobs=jobs, on_done=finished)
    return _build(prepared, recording_id=recording_id)


def save(paths: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str], *,
         meta: str | None = None, overrides: Sequence[str] = (),
         compare: str | Sequence[str] | None = None, mode: str | None = None,
         engine: str = "compiled", force: bool = False,
         recording_id: str | None = None, jobs: int | None = 1,
         progress: Any = None) -> list[PreparedLog]:
    """Prepare *paths* (on *jobs* worker processes; 0 = one per core), build one
    recording and write it to *out* (``.rrd``), headless. Returns the prepared logs
    (with the roots they were logged under)."""
    from .dataset import check_not_input

    check_not_input(out, list(paths))
    _check_output(out, force=force)  # before the replays, not after
    rec, prepared = _open(paths, meta=meta, overrides=overrides, compare=compare, mode=mode,
                          engine=engine, recording_id=recording_id, jobs=jobs,
                          progress=progress)
    write_rrd(rec, out, force=force)
    return prepared


def spawn(paths: Sequence[str | os.PathLike[str]], *, meta: str | None = None,
          overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
          mode: str | None = None, engine: str = "compiled",
          port: int = 9876) -> list[PreparedLog]:
    """Prepare *paths* and show them in a Rerun viewer started for them (needs a
    screen); the data is sent and the stream closed, the viewer keeps running."""
    rec, prepared = _open(paths, meta=meta, overrides=overrides, compare=compare, mode=mode,
                          engine=engine)
    rec.spawn(port=port, connect=True)
    rec.flush()
    rec.disconnect()
    return prepared


def _port_free(port: int) -> None:
    """Refuse a port something already listens on (Rerun only logs that failure)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError as err:
            raise FswlogError(f"cannot serve on port {port}: {err.strerror or err}; "
                              "choose another with --port / --web-port") from err


def serve(paths: Sequence[str | os.PathLike[str]], *, meta: str | None = None,
          overrides: Sequence[str] = (), compare: str | Sequence[str] | None = None,
          mode: str | None = None, engine: str = "compiled", grpc_port: int | None = None,
          web: bool = False, web_port: int | None = None,
          open_browser: bool = False
          ) -> tuple[rr.RecordingStream, str, list[PreparedLog]]:
    """Prepare *paths* and serve the recording over gRPC (``rec.serve_grpc``); with *web*
    also host the web viewer (``rr.serve_web_viewer``) connected to it.

    Returns the stream, the server's URI (``rerun <URI>`` connects a viewer) and the
    prepared logs. The server lives as long as the stream: keep it, then
    ``rec.disconnect()``.
    """
    import rerun as rr

    _port_free(grpc_port or 9876)
    if web:
        _port_free(web_port or 9090)
    rec, prepared = _open(paths, meta=meta, overrides=overrides, compare=compare, mode=mode,
                          engine=engine)
    uri = rec.serve_grpc(grpc_port=grpc_port)
    if web:
        rr.serve_web_viewer(web_port=web_port, open_browser=open_browser, connect_to=uri)
    return rec, uri, prepared


__all__ = [
    "APPLICATION_ID",
    "TIME_TIMELINE",
    "SAMPLE_TIMELINE",
    "PANELS",
    "Series",
    "Event",
    "Variant",
    "PreparedLog",
    "sanitise",
    "entity_path",
    "entity_leaf",
    "experiment_root",
    "parse_compare",
    "prepare",
    "prepare_file",
    "log_prepared",
    "build_recording",
    "experiment_layout",
    "blueprint",
    "write_rrd",
    "save",
    "spawn",
    "serve",
]
