"""``fswlog calibrate`` and ``--calibration``."""

from __future__ import annotations

import json

import pytest

from tests.helpers import cli, cli_ok, one_error_line, short_welds, write_mapped_copy


def test_correction_then_report_with_calibration(tmp_path):
    paths = short_welds(tmp_path, (1, 2, 9))
    cal = tmp_path / "cal.toml"
    r = cli_ok("calibrate", "correction", *paths, "-o", cal, "--cross-validate", "-j", "1")
    assert "held-out" in r.stdout and "campaign (mean)" in r.stdout
    out = cli_ok("report", "rmspe", paths[0], "--calibration", cal, "--format", "json")
    doc = json.loads(out.stdout)
    (f,) = doc["files"] if "files" in doc else doc["experiments"]
    assert "sha256:" in f["parameters"]["calibration.source"]
    assert abs(f["error_stats"]["bias_k"] if "error_stats" in f else f["bias_k"]) < 5.0


def test_missing_calibration_is_one_line(tmp_path):
    paths = short_welds(tmp_path, (1,))
    r = cli("report", "rmspe", paths[0], "--calibration", tmp_path / "none.toml")
    assert r.exit_code == 1
    assert "none.toml" in one_error_line(r)


def test_air_run_then_spindle(tmp_path):
    cli_ok("simulate", "--air-run", "-o", tmp_path)
    csv = next(tmp_path.glob("*.csv.gz"))
    cli_ok("calibrate", "spindle", csv, "-o", tmp_path / "spindle.toml")
    text = (tmp_path / "spindle.toml").read_text()
    assert "[twin]" in text and "inertia_kg_m2" in text


def test_campaign_with_calibration_records_it_in_the_replay(tmp_path):
    import shutil

    from fswlog.dataset import read_mcap

    src = tmp_path / "src"
    src.mkdir()
    paths = short_welds(src, (1, 2))
    cal = tmp_path / "cal.toml"
    cli_ok("calibrate", "correction", *paths, "-o", cal, "--model", "constant", "-j", "1")
    out = tmp_path / "out"
    cli_ok("campaign", src, "-o", out, "--no-view", "--calibration", cal, "-j", "1")
    log = read_mcap(out / "exp01.replay.mcap")
    assert log.experiment.calibration is not None
    assert log.experiment.calibration.source.startswith("cal.toml sha256:")
    shutil.rmtree(out)


def test_correction_without_nominal_speed_names_file_and_key(tmp_path):
    from tests.helpers import write_canonical_csv

    csv = tmp_path / "plain.csv"
    write_canonical_csv(csv, n=3000)
    r = cli("calibrate", "correction", csv, csv, "-o", tmp_path / "cal.toml", "-j", "1")
    assert r.exit_code == 1
    line = one_error_line(r)
    assert "plain.csv" in line and "welding_speed_mm_min" in line
    assert not (tmp_path / "cal.toml").exists()


def test_view_and_replay_take_a_calibration(tmp_path):
    from fswlog.dataset import read_mcap

    paths = short_welds(tmp_path, (1, 2))
    cal = tmp_path / "cal.toml"
    cli_ok("calibrate", "correction", *paths, "-o", cal, "--model", "constant", "-j", "1")
    out = tmp_path / "r.mcap"
    cli_ok("replay", paths[0], "-o", out, "--calibration", cal)
    assert read_mcap(out).experiment.calibration.source.startswith("cal.toml sha256:")
    cli_ok("view", out, "--save", tmp_path / "v.rrd", "--calibration", cal)
    assert (tmp_path / "v.rrd").stat().st_size > 0


def test_correction_json(tmp_path):
    paths = short_welds(tmp_path, (1, 2))
    r = cli_ok("calibrate", "correction", *paths, "-o", tmp_path / "c.toml", "--model",
               "constant", "--cross-validate", "--format", "json", "-j", "1")
    doc = json.loads(r.stdout)
    assert doc["calibration"]["model"] == "constant"
    assert [row["id"] for row in doc["rows"]] == ["paper-exp-01-simulated",
                                                  "paper-exp-02-simulated"]
    assert all(row["bias_held_out_k"] is not None for row in doc["rows"])


@pytest.mark.parametrize("way", ["option", "stem"])
def test_correction_reads_raw_logs_with_their_mapping(tmp_path, way):
    paths = short_welds(tmp_path / "sim", (1, 2))
    mapped = []
    for p in paths:
        log, args = write_mapped_copy(p, tmp_path / "in", way)
        mapped.append(log)
    doc = json.loads(cli_ok("calibrate", "correction", *mapped, "-o", tmp_path / "m.toml",
                            "--model", "constant", "--format", "json", "-j", "1",
                            *args).stdout)
    want = json.loads(cli_ok("calibrate", "correction", *paths, "-o", tmp_path / "c.toml",
                             "--model", "constant", "--format", "json", "-j", "1").stdout)
    assert doc["calibration"] == want["calibration"]
    assert [r["offset_nm"] for r in doc["rows"]] == [r["offset_nm"] for r in want["rows"]]
    assert (tmp_path / "m.toml").read_text() == (tmp_path / "c.toml").read_text()


def test_correction_with_a_bad_map_file_is_one_error(tmp_path):
    paths = short_welds(tmp_path, (1,))
    bad = tmp_path / "bad.map.toml"
    bad.write_text("[columns]\ntime_s = 5\n")
    line = one_error_line(cli("calibrate", "correction", *paths, "-o", tmp_path / "c.toml",
                              "--map", bad))
    assert str(bad) in line
    assert not (tmp_path / "c.toml").exists()


def test_correction_on_a_local_cluster_gives_the_serial_fit(local_cluster, tmp_path):
    paths = short_welds(tmp_path, (1, 2))
    args = ("calibrate", "correction", *paths, "--model", "constant", "--cross-validate",
            "--format", "json")
    serial = cli_ok(*args, "-o", tmp_path / "a.toml", "-j", "1")
    cluster = cli_ok(*args, "-o", tmp_path / "b.toml", "--scheduler",
                     local_cluster.scheduler_address)
    assert cluster.stdout == serial.stdout
    assert (tmp_path / "a.toml").read_bytes() == (tmp_path / "b.toml").read_bytes()


@pytest.mark.parametrize("way", ["option", "stem"])
def test_spindle_reads_an_air_run_with_its_mapping(tmp_path, way):
    cli_ok("simulate", "--air-run", "-o", tmp_path / "sim")
    csv = next((tmp_path / "sim").glob("*.csv.gz"))
    log, args = write_mapped_copy(csv, tmp_path / "in", way)
    cli_ok("calibrate", "spindle", csv, "-o", tmp_path / "a.toml")
    cli_ok("calibrate", "spindle", log, "-o", tmp_path / "b.toml", *args)
    assert (tmp_path / "a.toml").read_text() == (tmp_path / "b.toml").read_text()
