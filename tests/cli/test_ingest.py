"""`fswlog ingest` (and the info/export/replay steps after it): outputs, errors, exit codes."""

from __future__ import annotations

import hashlib
import json

import pytest

from tests.helpers import DATA, cli, one_error_line

run = cli  # the shared helper of tests/helpers.py


def test_ingest_info_export(tmp_path):
    out = tmp_path / "c.mcap"
    r = run("ingest", DATA / "raw" / "canonical.csv", "-o", out)
    assert r.exit_code == 0, r.output
    assert "wrote" in r.stdout and "/weld/temperature_c" in r.stdout
    r = run("info", out, "--format", "json")
    assert r.exit_code == 0
    d = json.loads(r.stdout)
    topics = {c["topic"]: c for c in d["channels"]}
    assert topics["/weld"]["samples"] == 20
    assert topics["/weld"]["rate_hz"] == pytest.approx(100.0)
    assert "provenance" in d["metadata"]
    r = run("export", out, "-o", tmp_path / "c.csv")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "c.csv").read_text().startswith("time_s,")


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "c.mcap"
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out).exit_code == 0
    before = out.read_bytes()
    line = one_error_line(run("ingest", DATA / "raw" / "canonical.csv", "-o", out))
    assert "exists; use --force" in line and str(out) in line
    assert out.read_bytes() == before
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out, "--force").exit_code == 0


@pytest.mark.parametrize("content, expect", [
    (b"", "is empty"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n0,1,2,3\n0,1,2,3\n",
     "line 3, column 'time_s': duplicate time"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm\n0,1,2\n", "missing required signal"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n0,1,x,3\n",
     "line 2, column 'spindle_speed_rpm': text 'x'"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n [furlong]\n0,1,2,3\n", "furlong"),
    (b"\x00\x01\x02binary", "binary data"),
])
def test_bad_input_one_line_no_output(tmp_path, content, expect):
    src = tmp_path / "bad.csv"
    src.write_bytes(content)
    digest = hashlib.sha256(content).hexdigest()
    out = tmp_path / "bad.mcap"
    line = one_error_line(run("ingest", src, "-o", out))
    assert expect in line and str(src) in line
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.csv"]  # no partial/temp file
    assert hashlib.sha256(src.read_bytes()).hexdigest() == digest


def test_bad_experiment_file(tmp_path):
    meta = tmp_path / "e.toml"
    meta.write_text("[twin]\nK_i = -5\n")
    line = one_error_line(run("ingest", DATA / "raw" / "canonical.csv", "-o",
                              tmp_path / "c.mcap", "--meta", meta))
    assert f"{meta}: [twin] K_i: must be ≥ 0" in line


def test_info_on_not_mcap(tmp_path):
    line = one_error_line(run("info", DATA / "raw" / "canonical.csv"))
    assert "not an MCAP file" in line


def test_replay_output_passes_rerun_check(tmp_path):
    from tests.helpers import rerun_check

    out = tmp_path / "c.mcap"
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out).exit_code == 0
    r = run("replay", out, "-o", tmp_path / "r.mcap", "--mode", "off")
    assert r.exit_code == 0, r.output
    chk = rerun_check(tmp_path / "r.mcap")
    assert chk.returncode == 0, chk.stdout + chk.stderr
    assert "/replay" in chk.stdout
