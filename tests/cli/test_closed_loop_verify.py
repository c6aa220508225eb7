"""Every closed-loop weld of the sample campaign (the paper's Table 2, simulated by
fswlog) replays bit-exact: `fswlog ingest` + `fswlog replay --verify` (tolerance 0)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from fswlog.cli import main

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


@pytest.mark.parametrize("number", [11, 12, 13, 14])
def test_table_2_weld_verifies_bit_exact(tmp_path, number):
    stem = f"exp{number:02d}_simulated"
    runner = CliRunner()
    r = runner.invoke(main, ["ingest", str(SAMPLES / f"{stem}.csv.gz"), "-o",
                             str(tmp_path / "w.mcap")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(main, ["replay", str(tmp_path / "w.mcap"), "--verify", "--format", "json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["mode"] == "closed_loop" and info["controller_applied"]
    sig = info["verify"]["signals"]
    assert sig["spindle_speed_set_rpm"]["max_abs_diff"] == 0.0
    assert sig["temperature_hat_c"]["max_abs_diff"] == 0.0
    assert info["online_temperature_hat_max_abs_diff_c"] == 0.0


def test_a_changed_gain_fails_verification_with_exit_3(tmp_path):
    runner = CliRunner()
    runner.invoke(main, ["ingest", str(SAMPLES / "exp11_simulated.csv.gz"), "-o",
                         str(tmp_path / "w.mcap")])
    r = runner.invoke(main, ["replay", str(tmp_path / "w.mcap"), "--verify",
                             "--set", "controller.K_m=0.09"])
    assert r.exit_code == 3
    assert "spindle_speed_set_rpm differs" in r.stderr and "first at step" in r.stderr
