"""The spec's test vectors through the command line, as an outside user would run them:
write a canonical CSV and an experiment file, then `fswlog ingest`, `fswlog replay`,
`fswlog export`, and compare the exported replay columns with the expected values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fswlog.io import read_table
from tests.helpers import cli_ok
from tests.test_vectors import _load, assert_close


def _cell(x: float, empty_nan: bool) -> str:
    if math.isnan(x):
        return "" if empty_nan else "nan"
    return repr(float(x))


def write_case(tmp_path, case, *, empty_nan: bool):
    inp = case["inputs"]
    n = len(inp["M_s_nm"])
    ts = case["sample_period_s"]
    cols = {"time_s": [k * ts for k in range(n)], "spindle_torque_nm": inp["M_s_nm"],
            "spindle_speed_rpm": inp["n_rpm"], "axial_force_n": inp["F_z_n"]}
    toml = ["[experiment]", f'alloy = "{case["alloy"]}"', f"sample_period_s = {ts!r}",
            "[twin]", f'friction = "{case["friction"]}"']
    if case.get("T_init_c") is not None:
        toml.append(f"T_init_c = {case['T_init_c']!r}")
    if case["kind"] == "closed_loop":
        k_on = case["first_active_step"]
        cols["spindle_speed_set_rpm"] = [case["n_set_before_rpm"]] * n
        cols["controller_active"] = [1.0 if k >= k_on else 0.0 for k in range(n)]
        toml += ["[controller]", "enabled = true", f"T_set_c = {case['T_set_c']!r}"]
        toml += [f"{k} = {float(v)!r}" for k, v in case["controller"].items()]
    csv = tmp_path / "case.csv"
    with open(csv, "w") as f:
        f.write(",".join(cols) + "\n")
        for k in range(n):
            f.write(",".join(_cell(float(c[k]), empty_nan) for c in cols.values()) + "\n")
    (tmp_path / "case.toml").write_text("\n".join(toml) + "\n")
    return csv


run = cli_ok  # tests/conftest.py


CASES = (_load() or {}).get("sequences", [])


@pytest.mark.parametrize("index", range(len(CASES)) if CASES else [pytest.param(
    0, marks=pytest.mark.xfail(reason="vectors missing", strict=True))])
@pytest.mark.parametrize("empty_nan", [False, True], ids=["nan-text", "empty-cells"])
def test_vector_sequence_through_cli(tmp_path, index, empty_nan):
    vectors = _load()
    assert vectors is not None, "spec vectors not found"
    case = vectors["sequences"][index]
    csv = write_case(tmp_path, case, empty_nan=empty_nan)
    run("ingest", csv, "-o", tmp_path / "case.mcap")  # finds case.toml by its stem
    r = run("replay", tmp_path / "case.mcap", "-o", tmp_path / "case.replay.mcap")
    if case["kind"] == "closed_loop":
        assert "closed loop" in r.stdout
    run("export", tmp_path / "case.replay.mcap", "-o", tmp_path / "out.csv")
    table = read_table(str(tmp_path / "out.csv"))
    out = type("Out", (), {"columns": {**table.columns, **table.extra}})
    exp = case["expected"]
    assert_close(out.columns["temperature_hat_replay_c"], exp["T_hat_c"], vectors, "T̂ via CLI")
    if "e_nm" in exp:
        got = out.columns["torque_error_nm"]
        # export writes NaN intermediates of skipped steps as "nan" cells
        assert_close(got, exp["e_nm"], vectors, "e via CLI")
        assert_close(out.columns["acceleration_torque_nm"], exp["M_a_nm"], vectors,
                     "M_a via CLI")
    if "n_set_rpm" in exp:
        assert_close(out.columns["spindle_speed_set_replay_rpm"], exp["n_set_rpm"], vectors,
                     "n_set via CLI")
    assert np.isfinite(out.columns["temperature_hat_replay_c"]).all()
