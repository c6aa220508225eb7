"""``fswlog sweep``."""

from __future__ import annotations

import json

import pytest

from tests.helpers import cli, cli_ok, one_error_line, short_welds, write_mapped_copy


def test_sweep_json(tmp_path):
    paths = short_welds(tmp_path, (1,))
    r = cli_ok("sweep", *paths, "--grid", "twin.K_i=800,1000", "--format", "json", "-j", "1")
    doc = json.loads(r.stdout)
    assert [row["overrides"] for row in doc["rows"]] == [{"twin.K_i": 800}, {"twin.K_i": 1000}]
    assert doc["best"]["overrides"]["twin.K_i"] in (800, 1000)


def test_sweep_plot_heat_map(tmp_path):
    paths = short_welds(tmp_path, (1,))
    cli_ok("sweep", *paths, "--grid", "twin.K_i=800,1000", "--grid", "twin.K_p=0.1,0.15",
           "-j", "1", "--plot", tmp_path / "fig")
    assert (tmp_path / "fig" / "sweep.png").stat().st_size > 0


def test_sweep_bad_key_is_one_line(tmp_path):
    r = cli("sweep", str(tmp_path / "x.csv"), "--grid", "twin.nope=1")
    assert r.exit_code == 1
    assert "unknown key" in one_error_line(r)


def _rows(r) -> list[dict]:
    return json.loads(r.stdout)["rows"]


@pytest.mark.parametrize("way", ["option", "stem"])
def test_sweep_reads_a_raw_log_with_its_mapping(tmp_path, way):
    (src,) = short_welds(tmp_path / "sim", (1,))
    log, args = write_mapped_copy(src, tmp_path / "in", way)
    r = cli_ok("sweep", log, "--grid", "twin.K_i=800,1000", "--format", "json", "-j", "1",
               *args)
    rows = _rows(r)
    assert [row["error"] for row in rows] == [None, None]
    assert all(row["rmspe_percent"] > 0 and row["id"] == "paper-exp-01-simulated"
               for row in rows)
    # the same figures as the canonical log
    want = _rows(cli_ok("sweep", src, "--grid", "twin.K_i=800,1000", "--format", "json",
                        "-j", "1"))
    assert [row["rmspe_percent"] for row in rows] == [row["rmspe_percent"] for row in want]


def test_sweep_without_the_mapping_names_the_missing_signals(tmp_path):
    (src,) = short_welds(tmp_path / "sim", (1,))
    log, _args = write_mapped_copy(src, tmp_path / "in", "option")
    r = cli("sweep", log, "--grid", "twin.K_i=800", "--format", "json", "-j", "1")
    assert "missing required signals" in _rows(r)[0]["error"]


def test_sweep_with_a_bad_map_file_is_one_error(tmp_path):
    (src,) = short_welds(tmp_path, (1,))
    bad = tmp_path / "bad.map.toml"
    bad.write_text("[columns]\ntime_s = 5\n")
    line = one_error_line(cli("sweep", src, "--grid", "twin.K_i=800", "--map", bad))
    assert str(bad) in line


def test_sweep_on_a_local_cluster_gives_the_serial_rows(local_cluster, tmp_path):
    (src,) = short_welds(tmp_path / "sim", (1,))
    log, _args = write_mapped_copy(src, tmp_path / "in", "stem")  # the mapping on the workers
    args = ("sweep", src, log, "--grid", "twin.K_i=800,1000", "--format", "json")
    serial = cli_ok(*args, "-j", "1")
    cluster = cli_ok(*args, "--scheduler", local_cluster.scheduler_address)
    assert len(_rows(serial)) == 4 and all(row["error"] is None for row in _rows(serial))
    assert cluster.stdout == serial.stdout
