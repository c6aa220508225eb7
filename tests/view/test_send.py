"""fswlog.view.send: one ``send_columns`` slice over Arrow columns made once (what a
streamed log sends as its blocks come) gives the chunks Rerun makes itself
(``rr.Scalars.columns``, ``rr.TimeColumn``); each series' static style."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import RrdReader

from fswlog.view import send
from fswlog.view.records import Series
from tests.view.helpers import static_components


def _chunks(path):
    out = []
    for ch in RrdReader(str(path)).stream().to_chunks():
        b = ch.to_record_batch()
        if not ch.is_static and "Scalars:scalars" in b.schema.names:
            col = b.column("Scalars:scalars")
            out.append((ch.entity_path, col.type, b.column("weld_time").type,
                        b.column("sample").type, np.asarray(col.flatten()).tolist(),
                        np.asarray(b.column("weld_time").cast("int64")).tolist(),
                        np.asarray(b.column("sample")).tolist()))
    return out


def test_a_slice_is_the_chunk_rerun_makes(tmp_path):
    t = np.arange(10) * 1e-3 + 0.5
    rows = np.arange(100, 110)
    v = np.cos(t)
    v[3] = np.nan
    ours, theirs = tmp_path / "ours.rrd", tmp_path / "theirs.rrd"
    rec = rr.RecordingStream("t")
    rec.save(ours)
    ns, r = send.arrow_times(t, rows)
    offsets = pa.array(np.arange(send.SEND_ROWS + 1, dtype=np.int32))
    send.send_columns(rec, "/w/x", ns.slice(2, 6), r.slice(2, 6), v[2:8], offsets)
    rec.flush()
    rec.disconnect()
    rec = rr.RecordingStream("t")
    rec.save(theirs)
    rec.send_columns("/w/x", indexes=[
        rr.TimeColumn("weld_time", duration=np.round(t[2:8] * 1e9).astype(np.int64)
                      .astype("timedelta64[ns]")),
        rr.TimeColumn("sample", sequence=rows[2:8])],
        columns=rr.Scalars.columns(scalars=v[2:8]))
    rec.flush()
    rec.disconnect()
    a, b = _chunks(ours), _chunks(theirs)
    assert len(a) == 1
    assert str(a) == str(b)  # NaN compares by its text


def test_the_style_of_a_step_series_is_a_staircase(tmp_path):
    modes = []
    for step in (True, False):
        out = tmp_path / f"s{step}.rrd"
        s = Series(leaf="speed/set", signal="spindle_speed_set_rpm", time_s=np.empty(0),
                   rows=np.empty(0, dtype=np.int64), values=np.empty(0), panel="speed",
                   name="n_set", colour=(1, 2, 3), step=step)
        rec = rr.RecordingStream("t")
        rec.save(out)
        send.send_style(rec, "/w/speed/set", s)
        rec.flush()
        rec.disconnect()
        comp = static_components(out)["/w/speed/set"]
        assert comp["SeriesLines:names"] == ["n_set"]
        modes.append(comp["SeriesLines:interpolation_mode"])
    assert modes == [[rr.components.InterpolationMode.StepAfter.value],
                     [rr.components.InterpolationMode.Linear.value]]
