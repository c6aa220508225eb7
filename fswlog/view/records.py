"""The prepared data of a recording: plain numpy arrays and strings, picklable, so files
can be prepared in a process pool (:mod:`fswlog.view.preparation`) and logged in the parent
(:mod:`fswlog.view.recording`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .compare import Variant
from .styles import Colour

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
