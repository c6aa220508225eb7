"""Where things go in a recording: the application id, the two timelines and the entity
paths, one mapping from the data model (:mod:`fswlog.signals`) for every signal.

``/<experiment>/<Signal.group>/<Signal.label>[_<variant>]``, e.g.
``/exp01/temperature/measured``, ``/exp01/temperature/twin`` (the replay's T̂),
``/exp01/temperature/twin_K_i_800`` (a ``--compare`` replay).
"""

from __future__ import annotations

import os
import re

from ..dataset import WeldLog
from ..io.suffixes import is_mcap, is_raw_log, log_stem
from ..signals import Signal

#: Application id of every recording fswlog writes.
APPLICATION_ID = "fswlog"
#: Duration timeline: ``round(time_s · 1e9)`` nanoseconds.
TIME_TIMELINE = "weld_time"
#: Sequence timeline: the base-clock row.
SAMPLE_TIMELINE = "sample"

#: Derived entity: T̂ − T at the thermocouple's samples (not a stored signal).
TEMPERATURE_ERROR = Signal("temperature_error_k", "K", "temperature_difference", "temperature",
                           "error", 0, "Replayed T̂ minus the thermocouple T at T's samples.")
#: Derived entity: the experiment's constant set point when the log has no signal.
TEMPERATURE_SET_PARAM = Signal("temperature_set_c", "°C", "temperature", "temperature", "set", 0,
                               "Set point r from [controller] T_set_c (constant).")

_NOT_ENTITY = re.compile(r"[^A-Za-z0-9_\-]+")


def sanitise(text: str) -> str:
    """*text* as one entity-path part: letters, digits, ``_`` and ``-``; every other run
    of characters becomes ``_`` (``"weld 3.replay"`` → ``"weld_3_replay"``)."""
    out = _NOT_ENTITY.sub("_", text).strip("_")
    return out or "log"


def entity_leaf(signal: Signal, variant: str | None = None) -> str:
    """The part of :func:`entity_path` below the experiment: ``group/label[_variant]``."""
    label = signal.label if not variant else f"{signal.label}_{variant}"
    return f"{signal.group}/{label}"


def entity_path(root: str, signal: Signal, variant: str | None = None) -> str:
    """The entity path of *signal* under experiment *root*: the one mapping of fswlog.

    ``/<root>/<signal.group>/<signal.label>``, with ``_<variant>`` appended to the label
    for a ``--compare`` replay (``/exp01/temperature/twin_K_i_800``).
    """
    return f"/{root}/{entity_leaf(signal, variant)}"


def experiment_root(log: WeldLog) -> str:
    """The experiment's entity root: ``[experiment] id``, else the file name without its
    weld-log ending (:func:`fswlog.io.suffixes.log_stem`), sanitised."""
    info = log.experiment.experiment if log.experiment is not None else None
    if info is not None and info.id:
        return sanitise(str(info.id))
    if log.path:
        name = os.path.basename(log.path)
        if is_raw_log(name) or is_mcap(name):
            name = log_stem(name) or name
        return sanitise(name)
    return "log"
