"""Weld logs and their replays on Rerun timelines, with a ready layout (``fswlog view``).

Every canonical signal of a log and every replay output goes to Rerun with
``send_columns`` on two timelines, ``weld_time`` (a duration) and ``sample`` (the
base-clock row); a multi-rate signal keeps its native samples. A long weld records its
main signals at full rate and the rest reduced (:mod:`~fswlog.view.detail`). Several files make ONE
recording with a tab per experiment; the blueprint travels inside the recording (in an
``.rrd`` file it is a separate blueprint store next to the recording store).

One module per concern:

- :mod:`~fswlog.view.paths` — application id, timelines, the entity-path mapping
  ``/<experiment>/<Signal.group>/<Signal.label>[_<variant>]``;
- :mod:`~fswlog.view.styles` — the layout's panels and how each entity is drawn;
- :mod:`~fswlog.view.compare` — ``--compare`` texts as replay :class:`Variant` items;
- :mod:`~fswlog.view.records` — :class:`PreparedLog`, :class:`Series`, :class:`Event`:
  plain arrays and strings, so files can be prepared in a process pool;
- :mod:`~fswlog.view.preparation` — a weld log and its replays as a :class:`PreparedLog`
  (:func:`prepare`, :func:`prepare_file`);
- :mod:`~fswlog.view.detail` — what a long weld's recording keeps at full rate
  (:class:`Detail`, :func:`reduce`: main signals, step changes, min/max envelopes);
- :mod:`~fswlog.view.documents` — the ``info`` and ``parameters`` markdown documents;
- :mod:`~fswlog.view.recording` — prepared logs into one ``rr.RecordingStream``
  (:func:`build_recording`, :func:`log_prepared`);
- :mod:`~fswlog.view.send` — ``send_columns`` slices over Arrow columns made once, styles;
- :mod:`~fswlog.view.streamed` — a long MCAP log read, re-replayed, reduced and sent
  block by block (flat memory, the same recording);
- :mod:`~fswlog.view.layout` — the default blueprint (:func:`blueprint`);
- :mod:`~fswlog.view.sinks` — :func:`save` (``.rrd``, written as the files are prepared:
  :class:`RrdStream`), :func:`spawn`, :func:`serve`.

Rerun is imported only where a stream or blueprint is made.
"""

from __future__ import annotations

from .compare import Variant, parse_compare
from .detail import SHORT_ROWS, Detail, parse_signals, parse_window, reduce
from .layout import blueprint, experiment_layout
from .paths import (
    APPLICATION_ID,
    SAMPLE_TIMELINE,
    TEMPERATURE_ERROR,
    TEMPERATURE_SET_PARAM,
    TIME_TIMELINE,
    entity_leaf,
    entity_path,
    experiment_root,
    sanitise,
)
from .preparation import prepare, prepare_file
from .recording import build_recording, log_prepared
from .records import Event, PreparedLog, Series
from .sinks import RrdStream, save, serve, spawn, write_rrd
from .styles import PANEL_BY_KEY, PANELS, VARIANT_COLOURS, Panel

__all__ = [
    "APPLICATION_ID",
    "TIME_TIMELINE",
    "SAMPLE_TIMELINE",
    "TEMPERATURE_ERROR",
    "TEMPERATURE_SET_PARAM",
    "PANELS",
    "PANEL_BY_KEY",
    "VARIANT_COLOURS",
    "Panel",
    "Series",
    "Event",
    "Variant",
    "Detail",
    "SHORT_ROWS",
    "parse_signals",
    "parse_window",
    "reduce",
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
    "RrdStream",
    "save",
    "spawn",
    "serve",
]
