"""Helpers of the fswlog.view tests: a recording read back from its ``.rrd`` file with
``rerun.chunk.RrdReader`` (nothing is shown, headless), and a weld log built by hand.

Import them: ``from tests.view.helpers import scalars``.
"""

from __future__ import annotations

import numpy as np
from rerun.chunk import RrdReader

from fswlog import params
from fswlog.dataset import WeldLog
from tests.helpers import DATA

CANONICAL = DATA / "raw" / "canonical.csv"

#: the 0.2 s fixtures are shorter than any dwell: phases.py says so, rightly
FORCE_PLATEAU_WARNING = "ignore:.*the force plateau"


def scalars(path) -> dict[str, dict[str, np.ndarray]]:
    """entity → {"weld_time" (ns), "sample", "values"} of the recording's Scalars,
    sorted by weld_time (chunks concatenated)."""
    parts: dict[str, list] = {}
    for ch in RrdReader(str(path)).stream().to_chunks():
        b = ch.to_record_batch()
        if ch.is_static or "Scalars:scalars" not in b.schema.names:
            continue
        vals = np.array([x[0] for x in b.column("Scalars:scalars").to_pylist()], dtype=float)
        wt = np.array(b.column("weld_time").cast("int64").to_pylist(), dtype=np.int64)
        sm = (np.array(b.column("sample").to_pylist(), dtype=np.int64)
              if "sample" in b.schema.names else np.full(len(vals), -1))
        parts.setdefault(ch.entity_path, []).append((wt, sm, vals))
    out = {}
    for ent, ps in parts.items():
        wt = np.concatenate([p[0] for p in ps])
        sm = np.concatenate([p[1] for p in ps])
        vals = np.concatenate([p[2] for p in ps])
        order = np.lexsort((sm, wt))
        out[ent] = {"weld_time": wt[order], "sample": sm[order], "values": vals[order]}
    return out


def static_components(path) -> dict[str, dict[str, list]]:
    """entity → {component: first value} of the recording's static chunks."""
    out: dict[str, dict[str, list]] = {}
    for ch in RrdReader(str(path)).stream().to_chunks():
        if not ch.is_static:
            continue
        b = ch.to_record_batch()
        d = out.setdefault(ch.entity_path, {})
        for n in b.schema.names:
            if ":" in n:
                d[n] = b.column(n).to_pylist()[0]
    return out


def blueprint_rows(path) -> list[tuple[str, dict[str, list]]]:
    """(entity, {component: value}) of every chunk of the file's blueprint store."""
    r = RrdReader(str(path))
    bps = r.blueprints()
    assert len(bps) == 1, bps
    rows = []
    for ch in r.stream(store=bps[0]).to_chunks():
        b = ch.to_record_batch()
        rows.append((ch.entity_path, {n: b.column(n).to_pylist()[0]
                                      for n in b.schema.names if ":" in n}))
    return rows


def views(path) -> dict[str, dict[str, object]]:
    """Display name → {"class", "origin", "contents", "range"} of the blueprint's views."""
    rows = blueprint_rows(path)
    by_id: dict[str, dict[str, object]] = {}
    for ent, comp in rows:
        parts = ent.strip("/").split("/")
        if parts[0] != "view":
            continue
        d = by_id.setdefault(parts[1], {})
        if len(parts) == 2:
            d["name"] = comp["ViewBlueprint:display_name"][0]
            d["class"] = comp["ViewBlueprint:class_identifier"][0]
            d["origin"] = comp["ViewBlueprint:space_origin"][0]
        elif parts[2] == "ViewContents":
            d["contents"] = comp["ViewContents:query"]
        elif parts[2] == "ScalarAxis":
            d["range"] = comp["ScalarAxis:range"][0]
    return {d["name"]: d for d in by_id.values() if "name" in d}


def ns(t) -> np.ndarray:
    """Times [s] as ``weld_time`` nanoseconds."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def same(a, b) -> bool:
    """Equal as float arrays, NaN equal to NaN."""
    return bool(np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True))


def staircase(rows, values, n_rows: int) -> np.ndarray:
    """A step series recorded at its changes, held forward over rows 0 … n_rows − 1 (what
    the viewer draws with ``StepAfter`` and finds in force at each ``sample``)."""
    rows = np.asarray(rows)
    assert rows[0] == 0 and rows[-1] == n_rows - 1 and np.all(np.diff(rows) > 0)
    return np.asarray(values, float)[np.searchsorted(rows, np.arange(n_rows), "right") - 1]


def hand_log() -> WeldLog:
    """50 rows at 10 ms, a thermocouple with one sample before the log and a NaN, a
    stored twin replay; experiment ``hand``."""
    t = np.round(np.arange(50) * 0.01, 10)
    n = len(t)
    tc_t = np.array([-0.05, 0.0, 0.1, 0.2, 0.3, 0.4])  # one sample before the log
    return WeldLog(
        time_s=t,
        signals={"spindle_torque_nm": np.linspace(20, 30, n),
                 "spindle_speed_rpm": np.full(n, 1000.0),
                 "axial_force_n": np.full(n, 8000.0),
                 "temperature_hat_c": np.linspace(400, 450, n)},
        sparse={"temperature_c": (tc_t, np.array([390.0, 400, 410, 420, np.nan, 440]))},
        replay={"temperature_hat_replay_c": np.linspace(401, 451, n),
                "spindle_torque_model_nm": np.linspace(21, 31, n)},
        experiment=params.with_overrides(params.Experiment(), ["experiment.id=hand"]),
        path="hand.mcap")
