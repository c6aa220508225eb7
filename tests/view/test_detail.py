"""fswlog.view.detail: a long weld's main signals at full rate, step changes, min/max
envelopes, and --signals / --window / --all."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import view
from fswlog.errors import ParameterError
from fswlog.view import detail
from fswlog.view.records import Series
from tests.view.helpers import FORCE_PLATEAU_WARNING, hand_log, same, scalars

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def series(leaf: str, signal: str, values, *, step: bool = False) -> Series:
    v = np.asarray(values, dtype=float)
    t = np.arange(len(v)) * 0.001
    return Series(leaf=leaf, signal=signal, time_s=t, rows=np.arange(len(v)), values=v,
                  panel="flags", name=leaf, colour=(0, 0, 0), step=step)


def test_change_indices_keep_first_last_and_every_change():
    v = np.array([0, 0, 1, 1, 1, np.nan, np.nan, 0, 0])
    assert detail.change_indices(v).tolist() == [0, 2, 5, 7, 8]
    assert detail.change_indices(np.array([3.0])).tolist() == [0]


def test_envelope_keeps_each_bins_min_and_max():
    rng = np.random.default_rng(1)
    v = rng.normal(size=1000)
    v[500:510] = np.nan
    idx = detail.envelope_indices(v, bins=10)
    assert idx[0] == 0 and idx[-1] == 999 and np.all(np.diff(idx) > 0)
    for b in range(10):
        seg = v[b * 100:(b + 1) * 100]
        kept = v[idx[(idx >= b * 100) & (idx < (b + 1) * 100)]]
        assert np.nanmin(seg) in kept and np.nanmax(seg) in kept
    assert len(idx) <= 2 * 10 + 2
    assert detail.envelope_indices(v[:5], bins=10).tolist() == [0, 1, 2, 3, 4]


def test_short_log_keeps_every_sample_and_the_staircase_of_a_step_series():
    flag = series("soft_sensor/input_held", "input_held",
                  np.r_[np.zeros(40), np.ones(30), np.full(20, np.nan), np.zeros(10)], step=True)
    s = [series("controller/sigma_hat", "l1_sigma_hat_rpm", np.arange(100.0)), flag]
    kept, notes = detail.reduce(s, detail.SHORT_ROWS, detail.Detail())
    assert kept[0] is s[0] and notes == ()
    assert kept[1].rows.tolist() == [0, 40, 70, 90, 99]  # changes, first and last
    held = kept[1].values[np.searchsorted(kept[1].rows, np.arange(100), "right") - 1]
    assert np.array_equal(held, flag.values, equal_nan=True)  # the same line drawn
    note = detail.steps_note(s, kept)
    assert note is not None and "soft_sensor/input_held" in note and "--all" in note
    assert detail.steps_note(s, s) is None
    # every sample on request: --all, or the signal named
    kept, _ = detail.reduce(s, detail.SHORT_ROWS, detail.Detail(everything=True))
    assert kept[1] is flag
    kept, _ = detail.reduce(s, detail.SHORT_ROWS,
                            detail.Detail(signals=detail.parse_signals(["input_held"])))
    assert kept[1] is flag
    kept, _ = detail.reduce(s, detail.SHORT_ROWS, detail.Detail(window=(0.05, 0.06)))
    assert kept[1].rows.tolist() == [0, 40, *range(50, 61), 70, 90, 99]


def test_long_log_main_full_steps_changes_rest_envelope(monkeypatch):
    monkeypatch.setattr(detail, "ENVELOPE_BINS", 10)
    n = 1000
    main = series("torque/measured", "spindle_torque_nm", np.sin(np.arange(n)))
    flag = series("soft_sensor/input_held", "input_held", np.r_[np.zeros(500), np.ones(500)],
                  step=True)
    other = series("controller/sigma_hat", "l1_sigma_hat_rpm", np.cos(np.arange(n)))
    kept, notes = detail.reduce([main, flag, other], detail.SHORT_ROWS + 1)
    assert kept[0].values is main.values and kept[0].time_s is main.time_s
    # a long log's series carry their envelope for the y range: min and max are in it
    assert len(kept[0].y_values) <= 22
    assert kept[0].y_values.min() == main.values.min()
    assert kept[0].y_values.max() == main.values.max()
    assert kept[2].y_values.tolist() == kept[2].values.tolist()  # the envelope itself
    assert kept[1].rows.tolist() == [0, 500, 999]
    assert len(kept[2].values) <= 22
    text = " ".join(notes)
    assert "soft_sensor/input_held" in text and "controller/sigma_hat" in text
    assert "--signals" in text and "--window" in text and "--all" in text
    # on request: named signals, a window, everything
    kept, _ = detail.reduce([other], detail.SHORT_ROWS + 1,
                            detail.Detail(signals=detail.parse_signals(["l1_sigma_hat_rpm"])))
    assert kept[0].values is other.values
    kept, _ = detail.reduce([other], detail.SHORT_ROWS + 1, detail.Detail(window=(0.1, 0.2)))
    inside = (other.time_s >= 0.1) & (other.time_s <= 0.2)
    assert np.isin(other.rows[inside], kept[0].rows).all()
    assert len(kept[0].values) < n
    kept, notes = detail.reduce([flag, other], detail.SHORT_ROWS + 1,
                                detail.Detail(everything=True))
    assert kept[0].values is flag.values and kept[1].values is other.values and notes == ()
    kept, _ = detail.reduce([other], detail.SHORT_ROWS)  # short: as it is, no envelope
    assert kept[0] is other and other.y_values is None


def test_parse_signals_and_window():
    assert detail.parse_signals(["l1_sigma_hat_rpm,torque/idle", " input_held"]) == {
        "controller/sigma_hat", "torque/idle", "soft_sensor/input_held"}
    with pytest.raises(ParameterError, match="'nope': not a signal"):
        detail.parse_signals(["nope"])
    assert detail.parse_window("120:180.5") == (120.0, 180.5)
    for bad in ("120", "a:b", "5:5"):
        with pytest.raises(ParameterError, match="--window"):
            detail.parse_window(bad)


def test_prepared_long_log_says_what_was_left_out(monkeypatch, tmp_path):
    monkeypatch.setattr(detail, "SHORT_ROWS", 10)
    monkeypatch.setattr(detail, "ENVELOPE_BINS", 5)
    log = hand_log()
    p = view.prepare(log)
    assert p.reduced and any("torque/online_twin" not in x for x in p.reduced)
    assert "temperature/online_twin" in " ".join(p.reduced)
    assert "--all" in p.info_md
    out = tmp_path / "h.rrd"
    view.write_rrd(view.build_recording([p]), out)
    got = scalars(out)
    assert same(got["/hand/torque/measured"]["values"], log.signals["spindle_torque_nm"])
    assert len(got["/hand/temperature/online_twin"]["values"]) < log.n_rows
    full = view.prepare(log, detail=detail.Detail(everything=True))
    assert full.reduced == ()
