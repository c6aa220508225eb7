"""Tests of fswlog.report on synthetic logs whose numbers are worked out by hand.

The hand log (``hand_log``): base clock 0–3 s at 100 Hz (301 rows); a 10 Hz thermocouple
(multi-rate) at 0.0, 0.1, …, 3.0 s with a dropout (1.1–1.4 s missing) and a NaN value
at 1.7 s; T = 500 °C. T̂ is 900 °C on every row *except* the thermocouple's rows, where
T̂ = 500 + e with e = +15 K at 0.5 s, −15 K at 2.0 s, +30 K at 2.5 s and 0 elsewhere —
so any evaluation on the base clock (zero-order-held T) or at a held row gives wildly
different numbers. Row 1.6 s has input_held = 1 (T̂ 900 there), row 2.2 s step_skipped
= 1 (T̂ 900). The experiment's weld window is 0.5–2.5 s (no phase signal is logged, so
the ``experiment`` method applies).

In the window: 17 native samples (0.5–1.0 → 6, 1.5–2.5 → 11); missing 1 (1.7), masked
2 (1.6, 2.2) → 14 used with errors [+15, −15, +30, 0 × 11]:
    bias = 30/14; mean(e²) = 1350/14; RMSE = sqrt(1350/14); RMSPE = RMSE/500·100;
    MAE = 60/14; std = sqrt(1350/14 − (30/14)²); min −15, max 30;
    p05: position 0.05·13 = 0.65 → −15 + 0.65·15 = −5.25;
    p95: position 0.95·13 = 12.35 → 15 + 0.35·15 = 20.25.
Dropouts (finite samples only, gaps > 1.5·0.1 s): 1.0→1.5 (0.5 s) and 1.6→1.8 (0.2 s,
the NaN at 1.7) → 2 dropouts, (0.5 − 0.1) + (0.2 − 0.1) = 0.5 s, longest gap 0.5 s.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pickle

import numpy as np
import pytest

from fswlog import params, report
from fswlog.dataset import WeldLog, write_mcap
from fswlog.errors import ParameterError

T_BASE = np.round(np.arange(301) * 0.01, 10)
ERRORS_AT = {0.5: 15.0, 2.0: -15.0, 2.5: 30.0}
USED_ERRORS = [15.0, -15.0, 30.0] + [0.0] * 11


def _row(t: float) -> int:
    return int(round(t * 100))


def hand_log(*, offset_k: float = 0.0, flags: bool = True, exp_id: str = "hand-01",
             weld: tuple[float, float] = (0.5, 2.5)) -> WeldLog:
    t_tc = np.round(np.arange(31) * 0.1, 10)
    t_tc = t_tc[~((t_tc > 1.05) & (t_tc < 1.45))]
    T = np.full(t_tc.size, 500.0)
    T[np.isclose(t_tc, 1.7)] = np.nan
    T_hat = np.full(T_BASE.size, 900.0)
    for tt in t_tc:
        T_hat[_row(tt)] = 500.0 + ERRORS_AT.get(round(float(tt), 1), 0.0) + offset_k
    held = np.zeros(T_BASE.size)
    skipped = np.zeros(T_BASE.size)
    held[_row(1.6)] = 1.0
    skipped[_row(2.2)] = 1.0
    T_hat[_row(1.6)] = T_hat[_row(2.2)] = 900.0
    ill = np.zeros(T_BASE.size)
    ill[[_row(0.6), _row(0.7)]] = 1.0
    replay = {"temperature_hat_replay_c": T_hat}
    if flags:
        replay.update(input_held=held, step_skipped=skipped,
                      soft_sensor_ill_conditioned=ill, observer_saturated=np.zeros(T_BASE.size))
    n_set = np.where(T_BASE < 2.0, 800.0, 900.0)
    exp = params.from_dict({"experiment": {
        "id": exp_id, "alloy": "EN AW-5083-H111", "welding_speed_mm_min": 200.0,
        "axial_force_n": 7800.0, "weld_start_s": weld[0], "weld_end_s": weld[1]}})
    return WeldLog(time_s=T_BASE.copy(), signals={"spindle_speed_set_rpm": n_set},
                   sparse={"temperature_c": (t_tc, T)}, replay=replay, experiment=exp)


def write(log: WeldLog, path) -> str:
    with open(path, "wb") as f:
        write_mcap(log, f)
    return os.fspath(path)


@pytest.fixture
def hand_path(tmp_path):
    return write(hand_log(), tmp_path / "hand.mcap")


# --- the rmspe row against hand-worked numbers ----------------------------------------


def hand_expected(errors, T=500.0):
    n = len(errors)
    bias = sum(errors) / n
    ms = sum(e * e for e in errors) / n
    return dict(bias_k=bias, rmse_k=math.sqrt(ms), rmspe_percent=math.sqrt(ms) / T * 100,
                mae_k=sum(abs(e) for e in errors) / n, std_k=math.sqrt(ms - bias * bias),
                min_k=min(errors), max_k=max(errors))


def test_rmspe_row_by_hand(hand_path):
    rep = report.rmspe([hand_path])
    assert rep.ok and len(rep.files) == 1
    row = report.rows(rep)[0]
    assert row["id"] == "hand-01"
    assert row["alloy"] == "EN AW-5083-H111"
    assert row["welding_speed_mm_min"] == 200.0 and row["axial_force_n"] == 7800.0
    assert (row["n_set_min_rpm"], row["n_set_max_rpm"]) == (800.0, 900.0)
    assert (row["window_start_s"], row["window_end_s"]) == (0.5, 2.5)
    assert row["phase_method"] == "experiment" and row["window_source"] == "weld_phase"
    assert (row["n_used"], row["n_missing"], row["n_masked"]) == (14, 1, 2)
    assert row["n_excluded_in_window"] == 3
    assert row["rmspe_kelvin"] is False
    # by hand (module docstring): bias 30/14, RMSE sqrt(1350/14), RMSPE RMSE/500·100 …
    assert row["bias_k"] == pytest.approx(30 / 14, rel=1e-12)
    assert row["rmse_k"] == pytest.approx(math.sqrt(1350 / 14), rel=1e-12)
    assert row["rmspe_percent"] == pytest.approx(1.9639610121239315, rel=1e-12)
    assert row["mae_k"] == pytest.approx(60 / 14, rel=1e-12)
    assert row["std_k"] == pytest.approx(math.sqrt(1350 / 14 - (30 / 14) ** 2), rel=1e-12)
    assert (row["min_k"], row["max_k"]) == (-15.0, 30.0)
    assert row["p05_k"] == pytest.approx(-5.25, abs=1e-12)
    assert row["p95_k"] == pytest.approx(20.25, abs=1e-12)
    assert row["ill_conditioned_share"] == pytest.approx(2 / 14)
    assert row["saturated_share"] == 0.0
    assert row["lag_s"] is None  # T is constant: no cross-correlation
    # dropouts: two gaps (0.5 s and, over the NaN at 1.7 s, 0.2 s)
    assert row["thermocouple_samples_in_window"] == 17
    assert row["thermocouple_dropouts"] == 2
    assert row["thermocouple_dropout_s"] == pytest.approx(0.5, abs=1e-9)
    assert row["thermocouple_longest_gap_s"] == pytest.approx(0.5, abs=1e-9)
    assert row["thermocouple_median_period_s"] == pytest.approx(0.1, abs=1e-9)


def test_kelvin_variant_is_labelled(hand_path):
    rep = report.rmspe([hand_path], kelvin=True)
    row = report.rows(rep)[0]
    assert row["rmspe_kelvin"] is True
    assert row["rmspe_percent"] == pytest.approx(math.sqrt(1350 / 14) / 773.15 * 100,
                                                 rel=1e-12)
    assert row["bias_k"] == pytest.approx(30 / 14)  # the error itself does not change
    text = report.format_rows(rep, "table")
    assert "RMSPE_K" in text and "Kelvin variant" in text
    assert "Kelvin" in report.to_dict(rep)["rmspe_variant"].capitalize()


def test_without_replay_flags_nothing_is_excluded_for_held_inputs(tmp_path):
    path = write(hand_log(flags=False), tmp_path / "noflags.mcap")
    rep = report.rmspe([path])
    f = rep.files[0]
    row = report.rows(rep)[0]
    # 16 used: the held (1.6 s) and skipped (2.2 s) rows count, both with T̂ = 900 °C
    assert (row["n_used"], row["n_masked"]) == (16, 0)
    assert row["max_k"] == 400.0
    assert row["ill_conditioned_share"] is None and row["saturated_share"] is None
    assert any("no input_held" in n for n in f.notes)


def test_dense_thermocouple_uses_every_row(tmp_path):
    # A dense temperature_c (a value on every row) is native on the base clock; the
    # replay T̂ equals T + 2 K everywhere, so bias 2 K over the 201 window rows.
    log = hand_log()
    T = np.full(T_BASE.size, 500.0)
    log.sparse = {}
    log.signals["temperature_c"] = T
    log.replay = {"temperature_hat_replay_c": T + 2.0}
    rep = report.rmspe([write(log, tmp_path / "dense.mcap")])
    row = report.rows(rep)[0]
    assert row["n_used"] == 201 and row["bias_k"] == pytest.approx(2.0)
    assert row["thermocouple_dropouts"] == 0


def test_native_samples_between_rows_take_the_row_at_or_before(tmp_path):
    # thermocouple at 0.105, 0.205, …: its T̂ is that of the row 5 ms earlier (510 °C on
    # rows 0, 10, 20, …; 520 °C on every other row) → bias exactly 10 K.
    t = np.round(np.arange(301) * 0.01, 10)
    t_tc = np.round(0.005 + np.arange(1, 29) * 0.1, 10)
    T_hat = np.where(np.arange(t.size) % 10 == 0, 510.0, 520.0)
    log = WeldLog(time_s=t, sparse={"temperature_c": (t_tc, np.full(t_tc.size, 500.0))},
                  replay={"temperature_hat_replay_c": T_hat},
                  experiment=params.from_dict({"experiment": {"weld_start_s": 0.0,
                                                              "weld_end_s": 3.0}}))
    row = report.rows(report.rmspe([write(log, tmp_path / "off.mcap")]))[0]
    assert row["n_used"] == 28 and row["bias_k"] == pytest.approx(10.0, abs=1e-12)


def lag_signal(t):
    """A smooth, non-periodic temperature course [°C]."""
    return 400 + 30 * np.tanh((t - 8.0) / 1.5) + 10 * np.sin(2 * np.pi * t / 7.3)


def test_lag_at_native_samples(tmp_path):
    # T̂(t) = T(t − 0.3 s); the lag resolves one native period (0.1 s).
    t = np.round(np.arange(2001) * 0.01, 10)
    t_tc = t[::10]
    log = WeldLog(time_s=t, sparse={"temperature_c": (t_tc, lag_signal(t_tc))},
                  replay={"temperature_hat_replay_c": lag_signal(t - 0.3)},
                  experiment=params.from_dict({"experiment": {"weld_start_s": 2.0,
                                                              "weld_end_s": 18.0}}))
    row = report.rows(report.rmspe([write(log, tmp_path / "lag.mcap")]))[0]
    assert row["lag_s"] == pytest.approx(0.3, abs=1e-9)


def test_window_option_overrides_the_weld_phase(hand_path):
    rep = report.rmspe([hand_path], window=(1.5, None))
    row = report.rows(rep)[0]
    assert (row["window_start_s"], row["window_end_s"]) == (1.5, 3.0)
    assert row["window_source"] == "option"
    # natives 1.5–3.0: 16; minus 1.7 (NaN), 1.6 (held), 2.2 (skipped) → 13; e: −15, +30
    assert row["n_used"] == 13
    assert row["bias_k"] == pytest.approx(15 / 13)
    # the phases found are still reported
    assert rep.files[0].phases.weld == (0.5, 2.5)


def test_window_that_misses_the_log_is_a_file_error(hand_path):
    rep = report.rmspe([hand_path], window=(10.0, None))
    assert not rep.ok and not rep.files
    assert "empty for this log" in rep.errors[0].message
    assert hand_path in rep.errors[0].message


# --- campaign ---------------------------------------------------------------------------


def test_campaign_pooled_and_mean(tmp_path):
    a = write(hand_log(), tmp_path / "a.mcap")
    b = write(hand_log(offset_k=10.0, exp_id="hand-02"), tmp_path / "b.mcap")
    rep = report.rmspe([a, b])
    rs = report.rows(rep)
    assert [r["row_type"] for r in rs] == ["experiment", "experiment", "pooled",
                                           "mean_of_experiments"]
    eb = [e + 10 for e in USED_ERRORS]
    ha, hb = hand_expected(USED_ERRORS), hand_expected(eb)
    pooled, mean = rs[2], rs[3]
    assert pooled["n_used"] == 28 and pooled["n_experiments"] == 2
    assert pooled["rmspe_percent"] == pytest.approx(
        hand_expected(USED_ERRORS + eb)["rmspe_percent"], rel=1e-12)
    assert mean["rmspe_percent"] == pytest.approx(
        (ha["rmspe_percent"] + hb["rmspe_percent"]) / 2, rel=1e-12)
    assert mean["bias_k"] == pytest.approx((30 / 14 + 30 / 14 + 10) / 2, rel=1e-12)
    assert pooled["lag_s"] is None
    assert mean["n_experiments"] == 2
    text = report.format_rows(rep, "table")
    assert "POOLED" in text and "MEAN" in text and "unweighted mean of the 2" in text


# --- JSON, CSV, markdown ---------------------------------------------------------------


def test_json_document(hand_path):
    rep = report.rmspe([hand_path])
    doc = json.loads(report.format_rows(rep, "json"))
    assert doc["report"] == "rmspe" and doc["errors"] == [] and doc["skipped"] == []
    assert doc["rmspe_variant"].startswith("celsius")
    e = doc["experiments"][0]
    assert (e["window_start_s"], e["window_end_s"], e["window_source"]) == (0.5, 2.5,
                                                                            "weld_phase")
    assert e["phases"]["method"] == "experiment"
    assert e["phases"]["weld_start_s"] == 0.5 and e["phases"]["plunge_start_s"] is None
    assert e["parameters"]["experiment.id"] == "hand-01"
    assert e["parameters"]["twin.K_i"] == 1000.0
    assert e["replay"]["source"] == "stored"
    assert e["thermocouple"]["thermocouple_dropouts"] == 2
    assert e["rmspe_percent"] == pytest.approx(1.9639610121239315)
    assert e["n_used"] == 14 and e["lag_s"] is None
    for key in ("bias_k", "std_k", "mae_k", "rmse_k", "min_k", "max_k", "p05_k", "p95_k",
                "ill_conditioned_share", "saturated_share", "n_excluded_in_window"):
        assert key in e
    camp = doc["campaign"]
    assert camp["pooled"]["n_used"] == 14
    assert camp["mean_of_experiments"]["rmspe_percent"] == pytest.approx(e["rmspe_percent"])


def test_csv_parses_back(hand_path):
    rep = report.rmspe([hand_path])
    rows = list(csv.DictReader(io.StringIO(report.format_rows(rep, "csv"))))
    assert [r["row_type"] for r in rows] == ["experiment", "pooled", "mean_of_experiments"]
    assert float(rows[0]["rmspe_percent"]) == pytest.approx(1.9639610121239315, rel=1e-15)
    assert rows[0]["lag_s"] == ""
    assert int(rows[0]["n_used"]) == 14
    assert rows[0]["rmspe_kelvin"] == "false"


def test_markdown_has_a_header_row(hand_path):
    text = report.format_rows(report.rmspe([hand_path]), "markdown")
    lines = text.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("| id |"))
    assert lines[head + 1].startswith("|---|")
    assert "RMSPE [%]" in lines[head]
    assert any(ln.startswith("| hand-01 |") and "1.96" in ln for ln in lines)
    assert any(ln.startswith("| **POOLED** |") for ln in lines)


def test_table_has_units_and_values(hand_path):
    text = report.format_rows(report.rmspe([hand_path]), "table")
    assert "[mm/min]" in text and "[kN]" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("hand-01"))
    for cell in ("5083-H111", "200", "7.8", "800–900", "0.5–2.5", "14", "1.96", "2.1",
                 "-15.0", "30.0", "-5.2", "20.2", "1/2", "2/0.5"):
        assert cell in row.split(), cell


def test_unknown_format():
    with pytest.raises(ParameterError, match="unknown format 'xml'"):
        report.format_rows(report.CampaignReport("rmspe", report.ReportOptions()), "xml")


# --- --window parsing ------------------------------------------------------------------


@pytest.mark.parametrize("text, expected", [
    ("20:80", (20.0, 80.0)), ("20:", (20.0, None)), (":80", (None, 80.0)),
    (":", (None, None)), (" 1.5 : 2e1 ", (1.5, 20.0)), ("-5:10", (-5.0, 10.0)),
])
def test_parse_window(text, expected):
    assert report.parse_window(text) == expected


@pytest.mark.parametrize("text, match", [
    ("20", "expected START:END"), ("1:2:3", "expected START:END"),
    ("a:80", "START 'a' is not a number"), ("20:b", "END 'b' is not a number"),
    ("80:20", "END 20 s is not after START 80 s"), ("5:5", "not after"),
    ("nan:3", "START must be finite"), ("1:inf", "END must be finite"),
])
def test_parse_window_errors(text, match):
    with pytest.raises(ParameterError, match=match):
        report.parse_window(text)


# --- collecting files -------------------------------------------------------------------


def test_folder_collection_rules(tmp_path):
    names = ["b.csv", "a.mcap", "a.csv.gz", "c.parquet", "d.mat", "e.mf4", "F.CSV",
             "a.toml", "notes.txt", ".hidden.mcap", "g.replay.mcap", "g.csv",
             "h.mcap", "h.replay.mcap"]
    for n in names:
        (tmp_path / n).write_bytes(b"")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "x.mcap").write_bytes(b"")
    got = [os.path.basename(p) for p in report.folder_logs(tmp_path)]
    # a.csv.gz has an a.mcap twin; g.csv is replayed in g.replay.mcap; h.mcap is the
    # ingested input of h.replay.mcap: only the replayed file is taken
    assert got == ["F.CSV", "a.mcap", "b.csv", "c.parquet", "d.mat", "e.mf4",
                   "g.replay.mcap", "h.replay.mcap"]


def test_collect_paths_dedupes_and_keeps_explicit_files(tmp_path):
    (tmp_path / "a.mcap").write_bytes(b"")
    (tmp_path / "empty").mkdir()
    srcs, errs = report.collect_paths([tmp_path / "a.mcap", tmp_path, tmp_path / "empty",
                                       tmp_path / "missing.mcap"])
    assert [(os.path.basename(s.path), s.explicit) for s in srcs] == [
        ("a.mcap", True), ("missing.mcap", True)]
    assert len(errs) == 1 and "folder holds no weld logs" in errs[0].message


def test_a_failing_file_among_good_ones(tmp_path):
    write(hand_log(), tmp_path / "a.mcap")
    (tmp_path / "b.mcap").write_bytes(b"not an mcap file at all")
    write(hand_log(exp_id="hand-03"), tmp_path / "c.mcap")
    rep = report.rmspe([tmp_path, tmp_path / "nothere.mcap"])
    assert [f.id for f in rep.files] == ["hand-01", "hand-03"]
    assert [os.path.basename(e.path) for e in rep.errors] == ["b.mcap", "nothere.mcap"]
    assert all(os.path.basename(e.path) in e.message for e in rep.errors)
    assert "\n" not in rep.errors[0].message
    assert not rep.ok
    assert rep.summary["n_experiments"] == 2


def test_missing_thermocouple_is_an_error(tmp_path):
    log = hand_log()
    log.sparse = {}
    rep = report.rmspe([write(log, tmp_path / "not.mcap")])
    assert "has no thermocouple signal temperature_c" in rep.errors[0].message


def test_progress_callback(tmp_path):
    a = write(hand_log(), tmp_path / "a.mcap")
    b = write(hand_log(exp_id="x"), tmp_path / "b.mcap")
    seen = []
    report.rmspe([a, b], progress=lambda i, n, p: seen.append((i, n, os.path.basename(p))))
    assert seen == [(1, 2, "a.mcap"), (2, 2, "b.mcap")]


def test_per_file_result_is_picklable(hand_path):
    r = report.report_file(report.Source(hand_path), report.ReportOptions(plot=True))
    back = pickle.loads(pickle.dumps(r))
    assert isinstance(back, report.FileReport)
    assert back.error_stats.rmspe_percent == r.error_stats.rmspe_percent
    assert back.series is not None
    err = report.report_file(report.Source("/nonexistent/x.mcap"), report.ReportOptions())
    assert isinstance(pickle.loads(pickle.dumps(err)), report.FileError)


def test_bad_override_fails_once_before_any_file(hand_path):
    with pytest.raises(ParameterError, match="unknown key 'K_x' in \\[twin\\]"):
        report.rmspe([hand_path], overrides=["twin.K_x=1"])
    with pytest.raises(ParameterError, match="expected section.key=value"):
        report.rmspe([hand_path], overrides=["K_i"])


# --- steps and control on hand-built logs ----------------------------------------------


def step_log() -> WeldLog:
    # n_set 500 → 700 at 10 s; T and T̂ are first-order lags (τ = 1 s) from 450 to 500 °C
    # (T̂ 8 K above T), T sampled at 10 Hz. Steady states: last 3 s before the end.
    t = np.round(np.arange(2001) * 0.01, 10)
    n_set = np.where(t < 10.0, 500.0, 700.0)
    rise = np.where(t < 10.0, 0.0, 1.0 - np.exp(-(t - 10.0) / 1.0))
    T_true = 450.0 + 50.0 * rise
    t_tc = t[::10]
    exp = params.from_dict({"experiment": {"id": "step", "weld_start_s": 2.0,
                                           "weld_end_s": 20.0}})
    return WeldLog(time_s=t, signals={"spindle_speed_set_rpm": n_set},
                   sparse={"temperature_c": (t_tc, T_true[::10])},
                   replay={"temperature_hat_replay_c": T_true + 8.0,
                           "input_held": np.zeros(t.size), "step_skipped": np.zeros(t.size)},
                   experiment=exp)


def test_steps_by_hand(tmp_path):
    rep = report.steps([write(step_log(), tmp_path / "s.mcap")])
    assert rep.ok
    (s,) = rep.files[0].steps
    assert s.step_time_s == pytest.approx(10.0)
    assert (s.n_before_rpm, s.n_after_rpm) == (500.0, 700.0)
    # steady after: mean of 450 + 50(1 − e^{−(t−10)}) over 17 ≤ t ≤ 20 ≈ 499.97 °C
    assert s.T_after_c == pytest.approx(500.0, abs=0.1)
    # T̂ at every row, T at its 10 Hz samples: the means differ by the residual rise only
    assert s.steady_error_k == pytest.approx(8.0, abs=1e-3)
    # settling: band max(5 % of 50 K, 3 K) = 3 K → τ·ln(50/3) = 2.81 s (one bin)
    assert s.settling_time_T_hat_s == pytest.approx(math.log(50 / 3), abs=0.03)
    row = report.rows(rep)[0]
    assert row["row_type"] == "step" and row["step"] == 1 and row["delta_n_rpm"] == 200.0
    doc = json.loads(report.format_rows(rep, "json"))
    assert doc["experiments"][0]["steps"][0]["steady_start_s"] == pytest.approx(17.0)


def control_log(*, logged: bool = True) -> WeldLog:
    # controller on from 5 s; T = 495 °C, T̂ = 502 °C after it, T_set 500 °C; n_set 800
    # then 600 (dips to 450 at 6 s) → T − T_set = −5 K, T̂ − T_set = +2 K after 15 s.
    t = np.round(np.arange(3001) * 0.01, 10)
    active = (t >= 5.0).astype(float)
    n_set = np.where(t < 5.0, 800.0, 600.0)
    n_set[(t >= 6.0) & (t < 6.5)] = 450.0
    exp = params.from_dict({"experiment": {"id": "ctl", "weld_start_s": 1.0,
                                           "weld_end_s": 30.0},
                            "controller": {"enabled": True, "T_set_c": 500.0,
                                           "T_corr_k": -3.0}})
    sig = {"spindle_speed_set_rpm": n_set, "controller_active": active,
           "temperature_hat_c": np.full(t.size, 502.0)}
    return WeldLog(time_s=t, signals=sig if logged else {},
                   sparse={"temperature_c": (t[::10], np.full(t[::10].size, 495.0))},
                   experiment=exp)


def test_control_by_hand(tmp_path):
    rep = report.control([write(control_log(), tmp_path / "c.mcap")])
    assert rep.ok, rep.errors
    row = report.rows(rep)[0]
    assert row["mode"] == "closed_loop" and row["controller_applied"] is True
    assert (row["n_set_source"], row["T_hat_source"]) == ("logged", "logged")
    assert row["t_on_s"] == 5.0 and row["settled_start_s"] == 15.0
    assert row["deviation_T_mean_k"] == pytest.approx(-5.0)
    assert row["n_used_T"] == 151  # native samples 15.0–30.0 s only, no held values
    assert row["deviation_T_hat_mean_k"] == pytest.approx(2.0)
    assert row["deviation_controlled_mean_k"] == pytest.approx(-1.0)  # T̂ + T_corr − T_set
    assert row["n_set_undershoot_rpm"] == pytest.approx(150.0)
    assert row["T_corr_k"] == -3.0 and row["T_corr_applied"] is True
    assert "closed loop" in report.format_rows(rep, "table")


def test_control_on_an_open_loop_log(tmp_path):
    log = hand_log()
    path = write(log, tmp_path / "open.mcap")
    rep = report.control([path])  # named explicitly: an error
    assert "not a closed-loop weld" in rep.errors[0].message
    rep = report.control([tmp_path])  # in a folder: skipped
    assert rep.ok and not rep.files and "open-loop" in rep.skipped[0].reason


def test_steps_skip_closed_loop_welds_in_folders(tmp_path):
    write(control_log(), tmp_path / "c.mcap")
    rep = report.steps([tmp_path])
    assert rep.ok and not rep.files and "closed-loop" in rep.skipped[0].reason


# --- with the replay engine: simulated welds replayed on the fly -------------------------


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """Two simulated welds as raw logs at 1 kHz, cut short to keep the tests fast: exp. 1
    (step weld, the first two n_set steps) and exp. 11 (closed loop)."""
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("sim")
    write_raw(simulate(1, duration_s=45.0), d, stem="exp01")
    write_raw(simulate(11, duration_s=40.0), d, stem="exp11")
    return d


def test_replay_on_the_fly(simulated):
    rep = report.rmspe([simulated])
    assert rep.ok, rep.errors
    assert [f.id for f in rep.files] == ["paper-exp-01-simulated", "paper-exp-11-simulated"]
    for f in rep.files:
        assert f.replay.source == "replayed" and f.replay.mode == "off"
        assert f.phases.method == "welding_speed" and f.window_source == "weld_phase"
        es = f.error_stats
        assert es.n_used > 100 and 0 < es.rmspe_percent < 8  # the paper: below 8 %
        # every sample used is a native thermocouple sample: at most 10 Hz
        assert es.n_used <= (f.window[1] - f.window[0]) * 10 + 1
    assert rep.summary["n_experiments"] == 2


def test_stored_replay_recomputed_with_overrides(simulated, tmp_path):
    from fswlog.dataset import load
    from fswlog.replay import replay_log, write_replay

    log, rr = replay_log(load(simulated / "exp01.csv.gz"), mode="off")
    out = tmp_path / "exp01.replay.mcap"
    write_replay(log, rr, os.fspath(out))
    stored = report.rmspe([out]).files[0]
    assert stored.replay.source == "stored"
    again = report.rmspe([out], overrides=["twin.K_i=400", "material.mu=0.45"]).files[0]
    assert again.replay.source == "recomputed"
    assert "stored replay recomputed with --set twin.K_i=400 --set material.mu=0.45" in \
        again.replay.text
    assert again.parameters["twin.K_i"] == 400.0
    assert again.error_stats.bias_k != stored.error_stats.bias_k


def test_steps_and_control_on_simulated_welds(simulated):
    rep = report.steps([simulated])
    assert rep.ok and [f.id for f in rep.files] == ["paper-exp-01-simulated"]
    assert [os.path.basename(s.path) for s in rep.skipped] == ["exp11.csv.gz"]
    levels = [(s.n_before_rpm, s.n_after_rpm) for s in rep.files[0].steps]
    assert levels == [(400, 500), (500, 600)]
    rep = report.control([simulated])
    assert rep.ok and [f.id for f in rep.files] == ["paper-exp-11-simulated"]
    row = report.rows(rep)[0]
    assert row["mode"] == "closed_loop" and row["n_set_source"] == "logged"
    assert abs(row["deviation_T_mean_k"]) < 10  # the paper: below 10 K


def test_control_shadow_mode_is_labelled(simulated):
    rep = report.control([simulated / "exp01.csv.gz"],
                         overrides=["controller.T_set_c=520", "controller.t_on_s=20"])
    assert rep.ok, rep.errors
    f = rep.files[0]
    row = report.rows(rep)[0]
    assert row["mode"] == "shadow" and row["controller_applied"] is False
    assert row["n_set_source"] == "replay"
    assert f.control_info.mode_label == "shadow: not applied"
    assert "shadow: not applied" in report.format_rows(rep, "table")
    assert any(n.startswith("shadow: not applied") for n in f.notes)
