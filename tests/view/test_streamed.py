"""fswlog.view.streamed: a long MCAP log read, replayed, reduced and sent block by block
makes the same recording as the whole-file path (values, times, rows, styles, documents,
events, the blueprint's views and y ranges). The fixture is short — the long-weld
threshold, the block and the send slice are lowered — so several blocks, slices and
envelope bins meet at their edges; real Rerun, read back with ``RrdReader``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fswlog import view
from fswlog.errors import FswlogWarning
from fswlog.ingest import ingest
from fswlog.replay import stream_replay
from fswlog.view import detail, send, streamed
from tests.view.helpers import same, scalars, static_components, views

N_ROWS = 30_011  # not a multiple of the block, the slice or the envelope bin


def _write_csv(path, n: int, *, set_point: bool = True) -> None:
    """A seeded weld at 1 kHz: plunge, dwell, weld (welding speed on), retract; a 10 Hz
    thermocouple with empty cells; the controller on in the weld."""
    rng = np.random.default_rng(14)
    t = np.round(np.arange(n) * 0.001, 3)
    dur = n * 0.001
    weld = (t >= 6.0) & (t < dur - 4.0)
    n_set = np.where(weld, 600.0 + 100.0 * (np.floor((t - 6.0) / 3.0) % 3), 1000.0)
    n_act = np.round(n_set + rng.normal(0, 0.3, n), 1)
    f_set = np.round(np.interp(t, [0, 1, 4, dur - 4, dur - 2, dur + 1],
                               [0, 0, 8300, 8300, 0, 0]), 0)
    force = np.round(np.clip(f_set + rng.normal(0, 12, n), 0, None), 0)
    torque = np.round(64.0 * (400.0 / n_act) ** 1.1 * f_set / 8300 + 1.6
                      + rng.normal(0, 0.4, n), 2)
    v = np.where(weld, 100.0 + rng.normal(0, 0.4, n), 0.0).round(1)
    tc = np.full(n, np.nan)
    at = np.arange(3, n, 100)
    tc[at] = np.round(300 + 150 * (1 - np.exp(-t[at] / 5)) + rng.normal(0, 1.5, at.size), 1)
    cols = {"time_s": t, "spindle_torque_nm": torque, "spindle_speed_rpm": n_act,
            "spindle_speed_set_rpm": n_set, "axial_force_n": force, "axial_force_set_n": f_set,
            "temperature_c": tc, "temperature_set_c": np.full(n, 500.0),
            "controller_active": (weld & (t >= 9.0)).astype(float),
            "welding_speed_mm_min": v, "tool_position_mm": np.round(np.cumsum(v) / 6e4, 3)}
    if not set_point:
        del cols["temperature_set_c"]
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join("" if np.isnan(c[i]) else repr(float(c[i]))
                             for c in cols.values()) + "\n")


@pytest.fixture(scope="module")
def long_files(tmp_path_factory):
    """The weld ingested, and replayed lean (``fswlog replay``'s default outputs) and
    with every output."""
    d = tmp_path_factory.mktemp("streamed")
    csv = d / "long.csv"
    _write_csv(csv, N_ROWS)
    mcap = d / "long.mcap"
    ingest(str(csv), str(mcap), overrides=["experiment.id=long",
                                           "experiment.sample_period_s=0.001"])
    lean, full = d / "long.replay.mcap", d / "long_all.replay.mcap"
    assert stream_replay(str(mcap), str(lean)) is not None
    assert stream_replay(str(mcap), str(full), outputs="all") is not None
    _write_csv(d / "noset.csv", N_ROWS, set_point=False)
    noset = d / "noset.mcap"
    ingest(str(d / "noset.csv"), str(noset), overrides=["experiment.id=noset"])
    return {"dir": d, "mcap": mcap, "lean": lean, "full": full, "noset": noset}


@pytest.fixture
def small(monkeypatch):
    """A long weld from 10 000 rows on, blocks of 4 096 rows, slices of 7 000 samples."""
    monkeypatch.setattr(detail, "SHORT_ROWS", 10_000)
    monkeypatch.setattr(streamed, "BLOCK_ROWS", 4096)
    monkeypatch.setattr(send, "SEND_ROWS", 7_000)


def _both(path, out_dir, monkeypatch, **kw):
    """The recording of *path* streamed and read whole: (.rrd, prepared) each."""
    a, b = out_dir / "streamed.rrd", out_dir / "whole.rrd"
    pa_ = view.save([path], a, force=True, **kw)
    with monkeypatch.context() as m:
        m.setattr(streamed, "plan", lambda *args, **kwargs: None)
        pb = view.save([path], b, force=True, **kw)
    return (a, pa_[0]), (b, pb[0])


def _same_recording(a, b) -> None:
    sa, sb = scalars(a), scalars(b)
    assert sorted(sa) == sorted(sb)
    for e in sa:
        x, y = sa[e], sb[e]
        assert np.array_equal(x["weld_time"], y["weld_time"]), e
        assert np.array_equal(x["sample"], y["sample"]), e
        assert same(x["values"], y["values"]), e
    ca, cb = static_components(a), static_components(b)
    ca.pop("/__properties", None)
    cb.pop("/__properties", None)
    assert ca == cb
    assert views(a) == views(b)


CASES = {
    "lean replay (re-replayed block by block)": ("lean", {}),
    "complete stored replay": ("full", {}),
    "not replayed": ("mcap", {}),
    "--set": ("lean", {"overrides": ("twin.K_i=900",)}),
    "--signals and --window": ("lean", {"detail": view.Detail(
        signals=view.parse_signals(["l1_sigma_hat_rpm,motion/welding_speed"]),
        window=(12.0, 14.5))}),
    "--all": ("lean", {"detail": view.Detail(everything=True)}),
    "controller cannot run: the twin alone": ("noset", {}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_streamed_recording_is_the_whole_file_one(case, long_files, small, tmp_path,
                                                      monkeypatch):
    which, kw = CASES[case]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FswlogWarning)
        (a, pa_), (b, pb) = _both(long_files[which], tmp_path, monkeypatch, **kw)
    said = sorted({str(w.message) for w in caught})
    if which == "noset":
        assert any("controller not replayed, showing the twin only" in m for m in said)
        assert pa_.replay_mode == "off"
    assert pa_.sent and not pb.sent  # one streamed, one read whole
    _same_recording(a, b)
    assert pa_.describe() == pb.describe()
    assert pa_.reduced == pb.reduced and pa_.notes == pb.notes
    assert pa_.info_md == pb.info_md and pa_.events == pb.events
    assert pa_.weld_window == pb.weld_window is not None


def test_what_is_streamed_is_reduced_and_said(long_files, small, tmp_path):
    p = view.save([long_files["lean"]], tmp_path / "o.rrd")[0]
    assert p.replay_source == "replayed" and p.replay_mode == "closed_loop"
    got = scalars(tmp_path / "o.rrd")
    assert len(got["/long/temperature/twin"]["values"]) == N_ROWS  # main: full rate
    env = got["/long/controller/sigma_hat"]
    assert 2 < len(env["values"]) <= 2 * detail.ENVELOPE_BINS + 2
    assert any("min/max envelope" in r and "controller/sigma_hat" in r for r in p.reduced)
    assert "## View notes" in p.info_md
    assert "weld begins (by welding speed)" in [e.text for e in p.events]
    assert any(e.text == "controller on (logged)" for e in p.events)


def test_only_long_mcap_logs_without_compare_are_planned(long_files, small, monkeypatch):
    assert streamed.plan(long_files["lean"]) is not None
    assert streamed.plan(long_files["lean"], compare=("x",)) is None
    monkeypatch.setattr(detail, "SHORT_ROWS", N_ROWS)  # now short
    assert streamed.plan(long_files["lean"]) is None


def test_envelope_and_change_picks_match_the_whole_column():
    rng = np.random.default_rng(3)
    v = rng.normal(size=10_007)
    v[100:400] = np.nan
    v[5000:5003] = 7.0
    s = np.round(v, 0)
    width = -(-len(v) // 400)
    whole_env = detail.envelope_indices(v, 400)
    whole_chg = detail.change_indices(s)
    env, chg, prev = [], [], None
    for g0 in range(0, len(v), 3 * width):
        env.append(streamed._envelope_picks(v[g0:g0 + 3 * width], width, g0, len(v)))
        chg.append(streamed._change_picks(s[g0:g0 + 3 * width], prev, g0, len(v)))
        prev = float(s[min(g0 + 3 * width, len(v)) - 1])
    assert np.array_equal(np.concatenate(env), whole_env)
    assert np.array_equal(np.concatenate(chg), whole_chg)
