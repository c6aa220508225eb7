"""fswlog.report.stream: ``report rmspe`` of a replayed MCAP file read block by block
gives the same report as reading the file whole (the numbers to the bit, the notes),
and every file that is not the plain case is read whole."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from fswlog import mcap, report
from fswlog.dataset import load, read_mcap
from fswlog.errors import McapError
from fswlog.report import compute, stream
from fswlog.sampling import binned_median
from tests.report.builders import hand_log, write


@pytest.fixture(scope="module")
def replayed(simulated, tmp_path_factory):
    """The two simulated welds ingested and replayed (what ``campaign`` reports)."""
    from fswlog.replay import replay_file

    d = tmp_path_factory.mktemp("replayed")
    out = []
    for stem in ("exp01", "exp11"):
        src = d / f"{stem}.mcap"
        log = load(os.fspath(simulated / f"{stem}.csv.gz"))
        write(log, src)
        dst = d / f"{stem}.replay.mcap"
        replay_file(os.fspath(src), os.fspath(dst))
        out.append(os.fspath(dst))
    return out


def _whole(monkeypatch) -> None:
    monkeypatch.setattr(compute, "_rmspe_stream", lambda path, options: None)


def _doc(rep: report.CampaignReport) -> str:
    return json.dumps(report.to_dict(rep), sort_keys=True, default=str)


def _streamed(monkeypatch) -> list[str]:
    """Record the files the block-by-block path reported."""
    used: list[str] = []
    real = compute._rmspe_stream

    def spy(path, options):
        out = real(path, options)
        if out is not None:
            used.append(path)
        return out

    monkeypatch.setattr(compute, "_rmspe_stream", spy)
    return used


@pytest.mark.parametrize("kwargs", [{}, {"kelvin": True}, {"window": (20.0, 30.0)},
                                    {"window": (None, 12.5)}, {"window": (33.3, None)}])
def test_same_report_as_the_whole_file(replayed, monkeypatch, kwargs):
    with monkeypatch.context() as m:
        used = _streamed(m)
        lean = report.rmspe(replayed, **kwargs)
        assert used == replayed  # both files went block by block
    with monkeypatch.context() as m:
        _whole(m)
        whole = report.rmspe(replayed, **kwargs)
    assert lean.ok and _doc(lean) == _doc(whole)
    for a, b in zip(lean.files, whole.files, strict=True):
        assert a.error_stats is not None and b.error_stats is not None
        assert a.error_stats.rmspe_percent == b.error_stats.rmspe_percent  # bit for bit
        assert a.notes == b.notes and a.observer == b.observer


def test_late_thermocouple_samples_are_read_again(replayed, monkeypatch):
    """With no joined rows kept, every thermocouple sample's rows are read again from
    their chunks: the same report."""
    with monkeypatch.context() as m:
        _whole(m)
        whole = report.rmspe(replayed)
    monkeypatch.setattr(stream, "BUFFER_ROWS", 1)
    s = stream.survey(replayed[0])
    assert s.odd is None and s.late and np.any(s.tc_rows == -2)
    used = _streamed(monkeypatch)
    lean = report.rmspe(replayed)
    assert used == replayed and _doc(lean) == _doc(whole)


def test_hand_log_and_its_notes(tmp_path, monkeypatch):
    paths = [write(hand_log(), tmp_path / "a.mcap"),
             write(hand_log(flags=False, exp_id="hand-02"), tmp_path / "b.mcap")]
    with monkeypatch.context() as m:
        used = _streamed(m)
        lean = report.rmspe(paths)
        assert used == paths
    with monkeypatch.context() as m:
        _whole(m)
        whole = report.rmspe(paths)
    assert _doc(lean) == _doc(whole)
    assert any("no input_held/step_skipped flags" in n for n in lean.files[1].notes)


def test_replay_without_t_hat_is_replayed(replayed, tmp_path, monkeypatch):
    """A /replay without T̂ (``replay --outputs`` leaving it out): the file is read whole
    and replayed on the fly, not refused."""
    log = read_mcap(replayed[0])
    assert log.replay is not None
    log.replay = {k: v for k, v in log.replay.items() if k != stream.T_HAT}
    path = write(log, tmp_path / "no_that.replay.mcap")
    assert stream.survey(path).odd == "no stored T̂"
    used = _streamed(monkeypatch)
    rep = report.rmspe([path])
    assert rep.ok and not used
    assert rep.files[0].replay.source == "replayed"
    assert "stored replay lacks temperature_hat_replay_c" in rep.files[0].replay.text


def test_files_that_are_not_the_plain_case_are_read_whole(replayed, tmp_path):
    raw = open(replayed[0], "rb").read()
    cut = tmp_path / "cut.replay.mcap"
    cut.write_bytes(raw[: len(raw) * 2 // 3])
    assert stream.survey(os.fspath(cut)).odd is not None
    no_replay = write(load(replayed[0].replace(".replay.mcap", ".mcap")), tmp_path / "x.mcap")
    assert stream.survey(no_replay).odd == "no stored T̂"
    multi = hand_log()
    multi.sparse["axial_force_n"] = (multi.time_s[::10].copy(),
                                     np.full(multi.time_s[::10].size, 7800.0))
    assert stream.survey(write(multi, tmp_path / "m.mcap")).odd == "axial_force_n is multi-rate"
    assert (stream.survey(os.fspath(tmp_path / "missing.mcap")).odd or "").startswith("error")


def test_survey_keeps_no_column(replayed):
    """What the survey keeps is the thermocouple, the bins, the segments and at most
    BUFFER_ROWS joined rows, never a base-clock column."""
    s = stream.survey(replayed[1])
    assert s.odd is None and s.n_rows > 0
    assert s.bins is not None
    assert s.tc_time_s.size < s.n_rows // 50
    for v in s.bins.medians.values():
        assert v.size <= s.n_rows // 25
    assert s.segments is not None and s.segments.a.size < s.n_rows // 100


@pytest.mark.parametrize("seed", range(6))
def test_phase_binner_matches_binned_median(seed):
    from fswlog.phases import PhaseBinner, PhaseSettings

    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 3000))
    t = np.cumsum(rng.choice([0.001, 0.002, 0.0005, 0.03, 0.2], size=n,
                             p=[0.8, 0.05, 0.05, 0.05, 0.05]))
    x = rng.normal(size=n)
    x[rng.random(n) < 0.1] = np.nan
    if seed % 2:
        t = np.round(np.arange(n) * 0.001, 3)  # uniform: the equal-bins path
    binner = PhaseBinner(PhaseSettings())
    cuts = np.sort(rng.choice(np.arange(1, n), size=min(n - 1, 7), replace=False))
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, n], strict=True):
        binner.feed(t[a:b], {"axial_force_n": x[a:b], "spindle_speed_rpm": x[a:b] * 2})
    bins = binner.finish(0.001)
    assert bins is not None
    _, want = binned_median(t, x, 0.05)
    np.testing.assert_array_equal(bins.medians["axial_force_n"], want)
    _, want2 = binned_median(t, x * 2, 0.05)
    np.testing.assert_array_equal(bins.medians["spindle_speed_rpm"], want2)
    assert PhaseBinner().finish(0.1) is None  # a coarse clock: bin the columns instead


def test_phases_from_bins_equal_detect_phases():
    from fswlog.phases import PhaseBinner, detect_phases, detect_phases_binned

    t = np.round(np.arange(20000) * 0.001, 3)
    v = np.where((t > 5) & (t < 15), 100.0, 0.0)
    f = np.where((t > 2) & (t < 17), 8000.0, 0.0)
    b = PhaseBinner()
    for a in range(0, t.size, 3000):
        b.feed(t[a:a + 3000], {"welding_speed_mm_min": v[a:a + 3000],
                               "axial_force_n": f[a:a + 3000]})
    bins = b.finish(0.001)
    assert bins is not None
    assert detect_phases_binned(bins) == detect_phases(t, welding_speed_mm_min=v,
                                                        axial_force_n=f)


def test_read_chunks_gives_the_blocks_of_a_scan(replayed):
    s = stream.survey(replayed[0])
    off, row = s.chunks["/replay"][1]
    (blocks,) = mcap.read_chunks(replayed[0], [off], s.channels,
                                 {"/replay": {stream.T_HAT}})
    assert blocks and all(t == "/replay" for t, _ in blocks)
    got = np.concatenate([b[stream.T_HAT] for _, b in blocks])
    assert set(blocks[0][1]) == {"log_time_ns", stream.T_HAT}
    whole = read_mcap(replayed[0])
    assert whole.replay is not None
    np.testing.assert_array_equal(got, whole.replay[stream.T_HAT][row: row + got.size])
    with pytest.raises(McapError, match="no Chunk record"):
        mcap.read_chunks(replayed[0], [8], s.channels)


def test_field_selection_in_read(replayed):
    full = mcap.read(replayed[0])
    lean = mcap.read(replayed[0], fields={"/replay": {stream.T_HAT}})
    assert set(lean.columns["/replay"]) == {"log_time_ns", stream.T_HAT}
    np.testing.assert_array_equal(lean.columns["/replay"][stream.T_HAT],
                                  full.columns["/replay"][stream.T_HAT])
    assert set(lean.columns["/weld"]) == set(full.columns["/weld"])
