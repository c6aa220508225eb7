"""fswlog.report.compute: one file reported, against hand-worked numbers and the replay
engine (the hand log is described in tests/report/builders.py)."""

from __future__ import annotations

import json
import math
import os
import pickle

import numpy as np
import pytest

from fswlog import params, report
from fswlog.dataset import WeldLog
from fswlog.errors import ParameterError
from tests.report.builders import (
    T_BASE,
    control_log,
    hand_log,
    lag_signal,
    step_log,
    write,
)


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


def test_missing_thermocouple_is_an_error(tmp_path):
    log = hand_log()
    log.sparse = {}
    rep = report.rmspe([write(log, tmp_path / "not.mcap")])
    assert "has no thermocouple signal temperature_c" in rep.errors[0].message


def test_per_file_result_is_picklable(hand_path):
    r = report.report_file(report.Source(hand_path), report.ReportOptions(plot=True))
    back = pickle.loads(pickle.dumps(r))
    assert isinstance(back, report.FileReport)
    assert back.error_stats.rmspe_percent == r.error_stats.rmspe_percent
    assert back.series is not None
    err = report.report_file(report.Source("/nonexistent/x.mcap"), report.ReportOptions())
    assert isinstance(pickle.loads(pickle.dumps(err)), report.FileError)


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


def test_unknown_controller_mode_is_a_parameter_error(hand_path):
    with pytest.raises(ParameterError, match="unknown controller mode 'nope'"):
        report.report_file(hand_path, report.ReportOptions(kind="control", mode="nope"))
