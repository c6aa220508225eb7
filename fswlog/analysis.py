"""The analysis step every consumer of a weld log shares (``report``, ``view``,
``campaign``): find the weld phases, and make sure the log has the replay outputs it
needs.

- :func:`phases` — :func:`fswlog.phases.detect_phases` on a loaded log's signals and its
  experiment file's weld window.
- :func:`ensure_replay` — use the stored replay or replay the log, by a
  :class:`ReplayPolicy`; says where T̂ came from in a :class:`ReplayInfo`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .dataset import WeldLog
from .errors import InputError, ParameterError, warn
from .phases import Phases, PhaseSettings, detect_phases
from .replay import ReplayReport, full_outputs, replay_log

#: What :func:`ensure_replay` does when a replay here fails with an
#: :class:`~fswlog.errors.InputError` (e.g. the controller needs a signal the log
#: lacks), see :attr:`ReplayPolicy.fallback`.
Fallback = Literal["raise", "twin", "twin_or_stored"]
FALLBACKS: tuple[Fallback, ...] = ("raise", "twin", "twin_or_stored")

#: Values of :attr:`ReplayInfo.source`.
SOURCES = ("stored", "recomputed", "replayed", "none")


def phases(log: WeldLog, settings: PhaseSettings | None = None) -> Phases:
    """The weld phases of *log*: :func:`~fswlog.phases.detect_phases` on its base-clock
    welding speed, tool position, axial force and spindle speed (those it has), with
    its experiment's ``weld_start_s`` / ``weld_end_s`` as the fallback window.

    Raises
    ------
    InputError, ParameterError
        As :func:`~fswlog.phases.detect_phases` (fewer than two samples, an empty
        experiment window). Its warnings (a short force plateau) are not caught.
    """

    def sig(name: str) -> np.ndarray | None:
        return log.signal(name)[0] if log.has(name) else None

    info = log.experiment.experiment if log.experiment is not None else None
    return detect_phases(
        log.time_s,
        welding_speed_mm_min=sig("welding_speed_mm_min"),
        tool_position_mm=sig("tool_position_mm"),
        axial_force_n=sig("axial_force_n"),
        spindle_speed_rpm=sig("spindle_speed_rpm"),
        weld_start_s=None if info is None else info.weld_start_s,
        weld_end_s=None if info is None else info.weld_end_s,
        settings=settings,
    )


@dataclass(frozen=True, slots=True)
class ReplayPolicy:
    """When :func:`ensure_replay` uses the stored replay and what it does otherwise.

    The stored replay is used if the log has one, it holds every output in *need*, no
    *overrides* are given and *recompute* is false; otherwise the log is replayed here.

    Attributes
    ----------
    need
        Replay outputs the stored replay must hold to be used (e.g.
        ``("temperature_hat_replay_c",)``; empty: any stored replay will do).
    overrides
        ``section.key=value`` parameter overrides already applied to the log's
        experiment (``--set``): a stored replay was made without them, so the log is
        replayed; they are named in :attr:`ReplayInfo.text`.
    mode
        Controller mode of a replay here (``off``, ``closed_loop``, ``shadow``); None:
        :func:`fswlog.replay.controller_mode` of the log.
    recompute
        Replay even if a stored replay would do (``view --mode``).
    engine
        Replay engine (``compiled`` or ``reference``).
    complete
        The stored replay must also hold every output of its mode that ``fswlog replay
        --outputs all`` writes (``view``, which shows them all): a replay file written
        with the default ``--outputs main`` is then replayed here (deterministic: the
        same values to the bit). A stored replay without a ``replay`` record (mode
        unknown) is taken as complete.
    fallback
        If the replay here fails with an InputError: ``raise`` it (report; also
        ``view --mode``); ``twin`` — replay the twin alone (mode ``off``) and raise the
        first error only if that fails too (``view`` of a file named on the command
        line); ``twin_or_stored`` — as ``twin``, but if the twin fails as well keep
        the stored replay, or none, with a warning (``view`` of a folder's files).
    """

    need: tuple[str, ...] = ()
    overrides: tuple[str, ...] = ()
    mode: str | None = None
    recompute: bool = False
    engine: str = "compiled"
    fallback: Fallback = "raise"
    complete: bool = False

    def __post_init__(self) -> None:
        if self.fallback not in FALLBACKS:
            raise ParameterError(f"unknown replay fallback {self.fallback!r}; expected one "
                                 f"of {', '.join(FALLBACKS)}")


@dataclass(frozen=True, slots=True)
class ReplayRun:
    """How a replay made here ran (see :class:`fswlog.replay.ReplayReport`)."""

    engine: str
    sample_period_s: float
    held_input_steps: int
    skipped_steps: int

    @classmethod
    def of(cls, rep: ReplayReport) -> ReplayRun:
        return cls(engine=rep.engine, sample_period_s=rep.timebase.sample_period_s,
                   held_input_steps=rep.held_steps, skipped_steps=rep.skipped_steps)


@dataclass(frozen=True, slots=True)
class ReplayInfo:
    """Where a log's replay outputs came from.

    Attributes
    ----------
    source
        One of :data:`SOURCES`: ``stored`` (the file's replay), ``recomputed`` (a stored
        replay replaced by a replay here), ``replayed`` (replayed here, nothing stored
        or not enough), ``none`` (no replay outputs, or none needed).
    mode
        Controller mode of the replay (None if unknown or no replay).
    text
        One line for people, e.g. ``stored replay recomputed with --set twin.K_i=800``.
    run
        How the replay here ran; None if none ran.
    notes
        What a fallback left out (empty unless :attr:`ReplayPolicy.fallback` was used).
    """

    source: str
    mode: str | None
    text: str
    run: ReplayRun | None = None
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, object]:
        """``source``, ``mode``, ``text`` and, after a replay here, ``engine``,
        ``sample_period_s``, ``held_input_steps``, ``skipped_steps`` (in this order)."""
        d: dict[str, object] = {"source": self.source, "mode": self.mode, "text": self.text}
        if self.run is not None:
            d.update(dataclasses.asdict(self.run))
        return d


def _check_stored(log: WeldLog) -> None:
    short = sorted(k for k, v in (log.replay or {}).items() if len(v) != log.n_rows)
    if short:
        raise InputError(f"replay output(s) {', '.join(short)} do not have one value per "
                         f"row ({log.n_rows} rows)", path=log.path)


def _needed(log: WeldLog, policy: ReplayPolicy) -> tuple[str, ...]:
    """The outputs a stored replay must hold for *policy*: its ``need`` and, when it asks
    for a complete replay, every output of the stored replay's mode."""
    if not policy.complete:
        return policy.need
    rec = log.metadata.get("replay", {}) if isinstance(log.metadata, dict) else {}
    mode = rec.get("mode") if isinstance(rec, dict) else None
    if mode is None:
        return policy.need
    return (*policy.need, *(n for n in full_outputs(mode) if n not in policy.need))


def _replayed_text(log: WeldLog, policy: ReplayPolicy, rep: ReplayReport) -> tuple[str, str]:
    stored = log.replay or {}
    sets = " ".join(f"--set {o}" for o in policy.overrides)
    if stored and (policy.overrides or policy.recompute):
        how = f"with {sets}" if sets else f"in mode {rep.mode}"
        source, text = "recomputed", f"stored replay recomputed {how}"
    elif stored and any(k not in stored for k in policy.need):
        missing = ", ".join(k for k in policy.need if k not in stored)
        source, text = "replayed", f"stored replay lacks {missing}: replayed on the fly"
    elif stored:
        source, text = "replayed", ("stored replay holds the main outputs only (fswlog "
                                    "replay --outputs all stores every one): replayed on "
                                    "the fly")
    else:
        source = "replayed"
        text = "replayed on the fly" + (f" with {sets}" if sets else "")
    if rep.mode == "shadow":
        text += " (controller in shadow mode: not applied)"
    return source, text


def ensure_replay(log: WeldLog, policy: ReplayPolicy) -> tuple[WeldLog, ReplayInfo]:
    """*log* with the replay outputs *policy* asks for, and where they came from.

    The stored replay is used as :class:`ReplayPolicy` says; otherwise the log (without
    its stored replay) is replayed by :func:`fswlog.replay.replay_log` with the policy's
    mode and engine, and a failure is handled by ``policy.fallback``. The log passed in
    is not changed; the one returned holds the outputs in ``log.replay`` (None if there
    are none, after the ``twin_or_stored`` fallback).

    Raises
    ------
    InputError
        A stored replay output without one value per row; a replay here that fails
        (and, with a ``twin`` fallback, whose twin-only replay fails too).
    """
    _check_stored(log)
    stored = log.replay or {}
    rec = log.metadata.get("replay", {}) if isinstance(log.metadata, dict) else {}
    if (stored and all(k in stored for k in _needed(log, policy)) and not policy.overrides
            and not policy.recompute):
        return log, ReplayInfo("stored", rec.get("mode"), "T̂ from the stored replay")
    bare = dataclasses.replace(log, replay=None)
    mode = policy.mode
    if mode is None and stored and policy.complete and not policy.overrides:
        mode = rec.get("mode")  # completing a stored replay: in the mode it was made in
    try:
        work, rep = replay_log(bare, engine=policy.engine, mode=mode)
    except InputError as err:
        if policy.fallback == "raise":
            raise
        try:
            work, rep = replay_log(dataclasses.replace(log, replay=None),
                                   engine=policy.engine, mode="off")
        except InputError:
            if policy.fallback == "twin":
                raise err from None
            warn(f"not replayed, showing the logged signals only: {err.message}",
                 path=log.path)
            return log, ReplayInfo("stored" if stored else "none", rec.get("mode"),
                                   f"not replayed: {err.message}",
                                   notes=(f"not replayed: {err.message}",))
        warn(f"controller not replayed, showing the twin only: {err.message}",
             path=log.path)
        source, text = _replayed_text(log, policy, rep)
        note = f"controller not replayed ({err.message}); twin only"
        return work, ReplayInfo(source, rep.mode, f"{text}; {note}", ReplayRun.of(rep),
                                notes=(note,))
    source, text = _replayed_text(log, policy, rep)
    return work, ReplayInfo(source, rep.mode, text, ReplayRun.of(rep))


__all__ = [
    "FALLBACKS",
    "SOURCES",
    "phases",
    "ReplayPolicy",
    "ReplayRun",
    "ReplayInfo",
    "ensure_replay",
]
