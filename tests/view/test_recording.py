"""fswlog.view.recording: a saved recording read back from its .rrd file, sample for
sample against the WeldLog (or MCAP file) it came from."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from fswlog import view
from fswlog.dataset import load
from fswlog.ingest import ingest
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS
from fswlog.view.styles import style_of
from tests.view.helpers import (
    CANONICAL,
    FORCE_PLATEAU_WARNING,
    hand_log,
    ns,
    same,
    scalars,
    staircase,
    static_components,
)

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def test_every_signal_sample_for_sample(saved):
    log, got = saved["log"], scalars(saved["rrd"])
    rows = np.arange(log.n_rows)
    for s in LOG_SIGNALS[1:]:
        path = view.entity_path("exp01", s)
        if s.name in log.signals and style_of(s).step:  # at its changes: the same staircase
            e = got[path]
            assert same(staircase(e["sample"], e["values"], log.n_rows),
                        log.signals[s.name]), s.name
            assert np.array_equal(e["weld_time"], ns(log.time_s[e["sample"]]))
        elif s.name in log.signals:
            e = got[path]
            assert same(e["values"], log.signals[s.name]), s.name
            assert np.array_equal(e["sample"], rows)
            assert np.array_equal(e["weld_time"], ns(log.time_s))
        elif s.name in log.sparse:
            t, v = log.sparse[s.name]
            e = got[path]
            assert len(e["values"]) == len(v) == 10  # native samples, not held rows
            assert same(e["values"], v)
            assert np.array_equal(e["weld_time"], ns(t))
            assert np.array_equal(e["sample"], np.searchsorted(log.time_s, t, "right") - 1)
        elif s.name == "temperature_set_c":  # not logged: [controller] T_set_c, constant
            assert np.all(got[path]["values"] == 500.0)  # a step series: first and last row
            assert got[path]["sample"].tolist() == [0, log.n_rows - 1]
        else:
            assert path not in got
    for s in REPLAY_SIGNALS[1:]:
        e = got[view.entity_path("exp01", s)]
        if style_of(s).step:
            assert same(staircase(e["sample"], e["values"], log.n_rows),
                        log.replay[s.name]), s.name
        else:
            assert same(e["values"], log.replay[s.name]), s.name
            assert np.array_equal(e["sample"], rows)

def test_temperature_error_at_the_thermocouple_samples(saved):
    log, got = saved["log"], scalars(saved["rrd"])
    t, T = log.sparse["temperature_c"]
    r = np.searchsorted(log.time_s, t, "right") - 1
    e = got["/exp01/temperature/error"]
    assert np.array_equal(e["sample"], r)
    assert same(e["values"], log.replay["temperature_hat_replay_c"][r] - T)

def test_both_timelines_on_every_series(saved):
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if not ch.is_static:
            assert sorted(ch.timeline_names) == ["sample", "weld_time"], ch.entity_path
    kinds = {}
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if not ch.is_static:
            sch = ch.to_record_batch().schema
            kinds = {n: str(sch.field(n).type) for n in ("weld_time", "sample")}
            break
    assert kinds == {"weld_time": "duration[ns]", "sample": "int64"}

def test_styles_documents_and_events(saved):
    st = static_components(saved["rrd"])
    twin = st["/exp01/temperature/twin"]
    assert twin["SeriesLines:names"] == ["T̂ (replay)"]
    assert twin["SeriesLines:colors"] and twin["SeriesLines:widths"]
    assert st["/exp01/temperature/error"]["SeriesPoints:names"] == ["T̂ − T"]
    assert "SeriesLines:interpolation_mode" in st["/exp01/speed/replay_set"]
    info = st["/exp01/info"]
    assert info["TextDocument:media_type"] == ["text/markdown"]
    assert info["TextDocument:text"][0].startswith("# exp01")
    assert "stored replay, controller mode closed_loop" in info["TextDocument:text"][0]
    assert "| `twin.K_i` | 1000 |" in st["/exp01/parameters"]["TextDocument:text"][0]
    texts = []
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if ch.entity_path == "/exp01/events":
            b = ch.to_record_batch()
            texts += [x[0] for x in b.column("TextLog:text").to_pylist()]
            assert sorted(ch.timeline_names) == ["sample", "weld_time"]
    assert any(t.startswith("weld begins") for t in texts)
    assert "controller on (logged)" in texts

def test_build_recording_from_a_weldlog(tmp_path):
    log = hand_log()
    rec = view.build_recording([log])
    assert isinstance(rec, rr.RecordingStream)
    out = tmp_path / "hand.rrd"
    view.write_rrd(rec, out)
    got = scalars(out)
    assert same(got["/hand/temperature/online_twin"]["values"], log.signals["temperature_hat_c"])
    assert same(got["/hand/temperature/twin"]["values"], log.replay["temperature_hat_replay_c"])
    tc = got["/hand/temperature/measured"]
    assert same(tc["values"], log.sparse["temperature_c"][1])
    assert list(tc["sample"]) == [-1, 0, 10, 20, 30, 40]  # -1: weld_time only
    assert np.array_equal(tc["weld_time"], ns(log.sparse["temperature_c"][0]))
    err = got["/hand/temperature/error"]
    assert list(err["sample"]) == [0, 10, 20, 30, 40]
    t_hat = log.replay["temperature_hat_replay_c"]
    assert same(err["values"], t_hat[[0, 10, 20, 30, 40]] - [400, 410, 420, np.nan, 440])
    assert "/hand/speed/replay_set" not in got  # only what the stored replay has

# --- the alternative to a recording: fswlog's MCAP file straight into Rerun --------------


def test_rerun_mcap_convert_decodes_the_weld_samples(tmp_path):
    mcap, rrd = tmp_path / "c.mcap", tmp_path / "c.rrd"
    ingest(str(CANONICAL), str(mcap))
    exe = Path(sys.executable).parent / "rerun"
    res = subprocess.run([str(exe), "mcap", "convert", str(mcap), "-o", str(rrd),
                          "--application-id", "fswlog_mcap"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    log = load(mcap)
    msgs: dict[str, list[dict]] = {}
    for ch in RrdReader(str(rrd)).stream().to_chunks():
        b = ch.to_record_batch()
        if "fswlog.WeldSample:message" in b.schema.names:
            msgs.setdefault(ch.entity_path, []).extend(
                x[0] for x in b.column("fswlog.WeldSample:message").to_pylist())
    weld = msgs["/weld"]
    assert len(weld) == log.n_rows == 20
    assert weld[0]["spindle_torque_nm"] == log.signals["spindle_torque_nm"][0]
    assert [m["spindle_speed_rpm"] for m in weld] == list(log.signals["spindle_speed_rpm"])
    assert weld[0]["temperature_c"] is None  # multi-rate: its own channel
    t, v = log.sparse["temperature_c"]
    tc = msgs["/weld/temperature_c"]
    assert [m["time_s"] for m in tc] == list(t)
    assert same([np.nan if m["temperature_c"] is None else m["temperature_c"] for m in tc], v)


def test_a_long_series_goes_in_slices_sample_for_sample(monkeypatch, tmp_path):
    from fswlog.view import recording

    log = hand_log()
    whole, sliced = tmp_path / "whole.rrd", tmp_path / "sliced.rrd"
    view.write_rrd(view.build_recording([log]), whole)
    monkeypatch.setattr(recording, "SEND_ROWS", 7)
    view.write_rrd(view.build_recording([log]), sliced)
    a, b = scalars(whole), scalars(sliced)
    assert a.keys() == b.keys()
    for ent in a:
        for col in ("weld_time", "sample", "values"):
            assert same(a[ent][col], b[ent][col]), (ent, col)
    tc = b["/hand/temperature/measured"]
    assert tc["sample"][0] == -1  # the sample before the log: weld_time only


def test_series_columns_are_the_chunks_rerun_makes_itself(tmp_path):
    """The Arrow columns made once per clock give the chunks of ``rr.Scalars.columns`` and
    ``rr.TimeColumn``: the same column types and values, slice by slice."""
    from fswlog.view import recording
    from fswlog.view.records import Series

    n = recording.SEND_ROWS + 5  # two slices
    t = np.arange(n) * 1e-3
    v = np.sin(t)
    v[7] = np.nan
    s = Series(leaf="torque/measured", signal="spindle_torque_nm", time_s=t,
               rows=np.arange(n), values=v, panel="torque", name="M", colour=(0, 0, 0))
    ours, theirs = tmp_path / "ours.rrd", tmp_path / "theirs.rrd"
    rec = rr.RecordingStream("t")
    rec.save(ours)
    recording._send_series(rec, "w", s)
    rec.flush()
    rec.disconnect()
    rec = rr.RecordingStream("t")
    rec.save(theirs)
    for lo in range(0, n, recording.SEND_ROWS):
        sl = slice(lo, lo + recording.SEND_ROWS)
        ns_ = np.round(t[sl] * 1e9).astype(np.int64).astype("timedelta64[ns]")
        rec.send_columns("/w/torque/measured", indexes=[
            rr.TimeColumn("weld_time", duration=ns_), rr.TimeColumn("sample", sequence=s.rows[sl])],
            columns=rr.Scalars.columns(scalars=v[sl]))
    rec.flush()
    rec.disconnect()

    def batches(path):
        out = []
        for ch in RrdReader(str(path)).stream().to_chunks():
            b = ch.to_record_batch()
            if not ch.is_static and "Scalars:scalars" in b.schema.names:
                col = b.column("Scalars:scalars")
                out.append((col.type, b.column("weld_time").type, b.column("sample").type,
                            np.asarray(col.value_lengths()), np.asarray(col.flatten()),
                            np.asarray(b.column("weld_time").cast("int64")),
                            np.asarray(b.column("sample"))))
        return out

    got, want = batches(ours), batches(theirs)
    assert len(got) == len(want) == 2
    for g, w in zip(got, want, strict=True):
        assert g[:3] == w[:3]
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(g[3:], w[3:],
                                                                         strict=True))
