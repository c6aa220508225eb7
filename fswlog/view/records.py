"""The prepared data of a recording: plain numpy arrays and strings, picklable, so files
can be prepared in a process pool (:mod:`fswlog.view.preparation`) and logged in the parent
(:mod:`fswlog.view.recording`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from ..phases import Phases
from ..signals import Signal
from .compare import Variant
from .paths import entity_leaf
from .styles import VARIANT_COLOURS, Colour, style_of

#: Where a prepared log's replay outputs came from.
ReplaySource = Literal["stored", "replayed", "recomputed", "none"]

#: Each source in words.
REPLAY_TEXT: dict[str, str] = {
    "stored": "stored replay", "replayed": "replayed on the fly",
    "recomputed": "stored replay recomputed", "none": "no replay",
}


@dataclass(frozen=True, slots=True, eq=False)
class Series:
    """One entity's samples and how to draw them.

    Attributes
    ----------
    leaf
        Entity path below the experiment (:func:`fswlog.view.paths.entity_leaf`).
    signal
        Canonical signal name.
    time_s
        Sample times. [s]
    rows
        Base-clock row of each sample (the ``sample`` timeline); -1 for a sample before
        the log's first row (it is logged on ``weld_time`` only).
    values
        Samples, in the signal's unit.
    panel, name, colour, kind, step, visible
        As :class:`fswlog.view.styles.SeriesStyle`.
    replayed
        A replay output (its y range ignores the 1 % tails).
    y_time_s, y_values
        The samples its view's y range is computed from, if not its own: in a long log
        the min/max envelope of all its samples (:mod:`fswlog.view.detail`). [s], unit
    """

    leaf: str
    signal: str
    time_s: np.ndarray
    rows: np.ndarray
    values: np.ndarray
    panel: str
    name: str
    colour: Colour
    kind: Literal["line", "points"] = "line"
    step: bool = False
    visible: bool = True
    replayed: bool = False
    y_time_s: np.ndarray | None = None
    y_values: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Event:
    """One annotation on the ``events`` text log.

    Attributes
    ----------
    time_s
        When it happens. [s]
    row
        The base-clock row it is logged in.
    text
        What happens (``weld begins (by welding speed)``, ``controller on (logged)``).
    level
        ``PHASE`` or ``CONTROL``.
    """

    time_s: float
    row: int
    text: str
    level: Literal["PHASE", "CONTROL"]


class Sendable(Protocol):
    """A log sent when it is logged (:class:`fswlog.view.streamed.StreamPlan`)."""

    def send(self, rec: Any, p: PreparedLog, bar: Any = None) -> PreparedLog:
        """Send *p* to the Rerun stream *rec* (*bar* counts the samples); returns *p* as
        sent."""
        ...  # pragma: no cover


@dataclass(frozen=True, slots=True, eq=False)
class PreparedLog:
    """Everything :func:`fswlog.view.recording.log_prepared` logs for one weld.

    Attributes
    ----------
    root
        Entity root of the experiment (:func:`fswlog.view.paths.experiment_root`).
    title
        Tab name: the experiment id, else the root.
    path
        The file it was read from, if any.
    n_rows
        Rows of the base clock.
    series
        The entities, in logging order.
    events
        Phases and controller switches, by time.
    info_md, parameters_md
        The ``info`` and ``parameters`` markdown documents.
    replay_source
        Where the replay outputs came from.
    replay_mode
        Controller mode of the replay (``off``, ``closed_loop``, ``shadow``), if known.
    variants
        The ``--compare`` replays overlaid.
    weld_window
        (start, end) of the weld phase, if found. [s]
    notes
        What the preparation fell back to or left out (shown in ``info``).
    reduced
        What a long log's recording leaves out and how to get it
        (:func:`fswlog.view.detail.reduce`); empty when every sample is recorded.
    plan
        A long MCAP log to be read and sent block by block when it is logged (a
        :class:`fswlog.view.streamed.StreamPlan`; :func:`fswlog.view.streamed.plan`):
        then only ``root``, ``title``, ``path`` and ``n_rows`` are filled in, and
        :func:`fswlog.view.recording.log_prepared` returns the log as it was sent.
    sent
        Its series were sent while the file was read (:mod:`fswlog.view.streamed`):
        ``series`` then hold their y-range samples only (full-rate ones no values).
    """

    root: str
    title: str
    path: str | None
    n_rows: int
    series: tuple[Series, ...] = ()
    events: tuple[Event, ...] = ()
    info_md: str = ""
    parameters_md: str = ""
    replay_source: ReplaySource = "none"
    replay_mode: str | None = None
    variants: tuple[Variant, ...] = ()
    weld_window: tuple[float, float] | None = None
    notes: tuple[str, ...] = ()
    reduced: tuple[str, ...] = ()
    plan: Sendable | None = None
    sent: bool = False

    def leaves(self) -> list[str]:
        """The entity leaves of :attr:`series`, in order."""
        return [s.leaf for s in self.series]

    def describe(self) -> str:
        """One line for the command's output."""
        rep = REPLAY_TEXT[self.replay_source]
        if self.replay_mode:
            rep += f" ({self.replay_mode})"
        extra = f", {len(self.variants)} compared replay(s)" if self.variants else ""
        return (f"/{self.root}: {self.n_rows} rows, {len(self.series)} series, {rep}{extra}"
                + (f" [{self.path}]" if self.path else ""))


def rows_of(base_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The base-clock row each sample time falls in (last row at or before it; -1 before
    the first row)."""
    return (np.searchsorted(base_t, t, side="right") - 1).astype(np.int64)


def series_of(signal: Signal, t: np.ndarray, rows: np.ndarray, values: np.ndarray,
               variant: Variant | None = None, variant_index: int = 0, *,
               replayed: bool = False, name: str | None = None) -> Series:
    """*signal*'s samples as a :class:`Series` in its style (:func:`style_of`); a
    *variant*'s series gets its suffix, its assignment in the legend and its colour.
    *name* replaces the legend name."""
    style = style_of(signal)
    legend, colour = name or style.name, style.colour
    if variant is not None:
        legend = f"{legend} [{variant.assignment}]"
        colour = VARIANT_COLOURS[variant_index % len(VARIANT_COLOURS)]
    return Series(leaf=entity_leaf(signal, variant.suffix if variant else None),
                  signal=signal.name, time_s=np.asarray(t, dtype=np.float64),
                  rows=np.asarray(rows, dtype=np.int64),
                  values=np.asarray(values, dtype=np.float64), panel=style.panel,
                  name=legend, colour=colour, kind=style.kind, step=style.step,
                  visible=style.visible, replayed=replayed)



#: How the weld phases were found, in words.
PHASE_METHOD = {"welding_speed": "by welding speed", "tool_position": "by tool position",
                 "force_speed": "by axial force and spindle speed",
                 "experiment": "from the experiment file", "whole_log": "whole log"}


def phase_events(phases: Phases | None, row_at: Callable[[float], int]) -> list[Event]:
    """The begin and end of each phase found as ``PHASE`` events (*row_at*: the
    base-clock row of a time [s])."""
    ev: list[Event] = []
    if phases is None:
        return ev
    how = PHASE_METHOD.get(phases.method, phases.method)
    for name in ("plunge", "dwell", "weld", "retract"):
        iv = getattr(phases, name)
        if iv is None:
            continue
        suffix = f" ({how})" if name == "weld" else ""
        ev.append(Event(float(iv[0]), row_at(iv[0]), f"{name} begins{suffix}", "PHASE"))
        ev.append(Event(float(iv[1]), row_at(iv[1]), f"{name} ends", "PHASE"))
    return ev
