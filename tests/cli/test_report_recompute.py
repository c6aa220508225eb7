"""`fswlog report rmspe` on the sample campaign: every Table-1 weld below 8 % RMSPE, and
its numbers equal an independent recomputation from `fswlog export`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
import pytest

from tests.helpers import cli_ok

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


run = cli_ok  # tests/conftest.py


@pytest.fixture(scope="module")
def campaign_json():
    # every digit: the numbers are compared with a recomputation to 1e-12
    return json.loads(run("report", "rmspe", SAMPLES, "--format", "json", "--precision",
                          "full").stdout)


def test_all_table_1_experiments_below_8_percent(campaign_json):
    rows = {e["id"]: e for e in campaign_json["experiments"]}
    table1 = [f"paper-exp-{n:02d}-simulated" for n in range(1, 11)]
    assert set(table1) <= set(rows)
    for i in table1:
        assert 0 < rows[i]["rmspe_percent"] < 8.0, (i, rows[i]["rmspe_percent"])
        assert rows[i]["window_source"] == "weld_phase"
    assert campaign_json["campaign"]["pooled"]["n_used"] == sum(
        e["n_used"] for e in campaign_json["experiments"])


@pytest.mark.parametrize("number", [3, 12])
def test_numbers_agree_with_an_independent_recomputation(tmp_path, campaign_json, number):
    stem = f"exp{number:02d}_simulated"
    row = next(e for e in campaign_json["experiments"]
               if e["id"] == f"paper-exp-{number:02d}-simulated")
    run("ingest", SAMPLES / f"{stem}.csv.gz", "-o", tmp_path / "w.mcap")
    run("replay", tmp_path / "w.mcap", "-o", tmp_path / "r.mcap")
    run("export", tmp_path / "r.mcap", "-o", tmp_path / "r.csv", "--no-hold")
    t = pacsv.read_csv(tmp_path / "r.csv")
    time = t["time_s"].to_numpy()
    T = t["temperature_c"].to_numpy(zero_copy_only=False)  # native samples, NaN between
    T_hat = t["temperature_hat_replay_c"].to_numpy()
    held = t["input_held"].to_numpy() + t["step_skipped"].to_numpy()
    a, b = row["window_start_s"], row["window_end_s"]
    use = (time >= a) & (time <= b) & np.isfinite(T) & (held == 0)
    e = T_hat[use] - T[use]
    assert use.sum() == row["n_used"]
    assert np.sqrt(np.mean((e / T[use]) ** 2)) * 100 == pytest.approx(row["rmspe_percent"],
                                                                      rel=1e-12)
    assert e.mean() == pytest.approx(row["bias_k"], rel=1e-12)
    assert np.abs(e).mean() == pytest.approx(row["mae_k"], rel=1e-12)
    assert np.sqrt(np.mean(e ** 2)) == pytest.approx(row["rmse_k"], rel=1e-12)
    assert e.std() == pytest.approx(row["std_k"], rel=1e-9)
    assert (e.min(), e.max()) == (pytest.approx(row["min_k"]), pytest.approx(row["max_k"]))
    assert np.percentile(e, 95) == pytest.approx(row["p95_k"], rel=1e-12)
