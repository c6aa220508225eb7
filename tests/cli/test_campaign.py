"""Tests of ``fswlog campaign`` through click's CliRunner: the report table on stdout,
progress and the written files on stderr, one error line and exit 1 for a failed weld."""

from __future__ import annotations

import pytest

from tests.helpers import MAP_WAYS, cli, cli_ok, one_error_line, write_mapped_weld


@pytest.fixture(scope="module")
def welds(tmp_path_factory):
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("welds")
    write_raw(simulate(1, duration_s=8.0), d, stem="exp01")
    return d


def test_campaign_prints_the_report_and_what_it_wrote(welds, tmp_path):
    out = tmp_path / "out"
    r = cli_ok("campaign", welds, "-o", out, "--no-view", "-j", "1")
    assert r.stdout.startswith("RMSPE: eq. (A1) with T in °C")
    assert "paper-exp-01-simulated" in r.stdout
    assert "[1/1] ingested + replayed exp01.csv.gz" in r.stderr
    for name in ("rmspe.json", "rmspe.md", "rmspe.csv"):
        assert f"wrote {out / name}" in r.stderr
    again = cli("campaign", welds, "-o", out, "--no-view")
    assert again.exit_code == 1 and "use --force to overwrite" in again.stderr


def test_a_failed_weld_is_an_error_line_and_exit_1(welds, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for name in ("exp01.csv.gz", "exp01.toml"):
        (src / name).write_bytes((welds / name).read_bytes())
    (src / "bad.csv").write_text("time_s,nothing\n0,1\n")
    r = cli("campaign", src, "-o", tmp_path / "out", "--no-view", "-j", "1")
    assert r.exit_code == 1
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "bad.csv" in errors[0]
    assert "paper-exp-01-simulated" in r.stdout  # the good weld is still reported


@pytest.mark.parametrize("way", MAP_WAYS)
def test_campaign_reads_a_raw_log_with_its_mapping(tmp_path, way):
    src, args = write_mapped_weld(tmp_path / "in", way)
    out = tmp_path / "out"
    r = cli_ok("campaign", src.parent, "-o", out, "--no-view", "-j", "1", *args)
    assert "[1/1] ingested + replayed weld.csv" in r.stderr
    assert any(ln.startswith("weld ") for ln in r.stdout.splitlines())
    assert (out / "weld.replay.mcap").is_file()


def test_campaign_without_the_mapping_names_the_missing_signals(tmp_path):
    src, args = write_mapped_weld(tmp_path / "in", "option")
    r = cli("campaign", src.parent, "-o", tmp_path / "out", "--no-view", "-j", "1")
    assert r.exit_code == 1
    assert "missing required signals" in r.stderr and "weld.csv" in r.stderr


def test_a_bad_map_file_is_one_error_before_any_work(tmp_path):
    src, _args = write_mapped_weld(tmp_path / "in", "folder")
    bad = tmp_path / "bad.map.toml"
    bad.write_text("[columns]\ntime_s = 5\n")
    line = one_error_line(cli("campaign", src.parent, "-o", tmp_path / "out", "--no-view",
                              "--map", bad))
    assert str(bad) in line
    assert not (tmp_path / "out").exists()


def test_a_campaign_over_a_campaign_output_skips_the_report_table(welds, tmp_path):
    out = tmp_path / "out"
    cli_ok("campaign", welds, "-o", out, "--no-view", "-j", "1")
    r = cli_ok("campaign", out, "-o", tmp_path / "again", "--no-view", "-j", "1")
    assert f"skipped {out / 'rmspe.csv'}: an fswlog report table" in r.stderr


def test_an_unreachable_scheduler_is_one_error_line_and_no_output(welds, tmp_path,
                                                                  monkeypatch):
    import socket

    from tests.helpers import one_error_line

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("FSWLOG_SCHEDULER", f"tcp://127.0.0.1:{port}")  # the option's default
    out = tmp_path / "out"
    r = cli("campaign", welds, "-o", out, "--no-view")
    assert r.exit_code == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:" in one_error_line(r)
    assert not out.exists()


@pytest.mark.parametrize("width", [80, 120])
def test_the_campaign_table_fits_the_terminal(welds, tmp_path, width):
    from click.testing import CliRunner

    from fswlog.cli import main
    from fswlog.report.tables import text_width

    r = CliRunner().invoke(main, ["campaign", str(welds), "-o", str(tmp_path / "out"),
                                  "--no-view", "-j", "1"], env={"COLUMNS": str(width)})
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stdout.splitlines() if ln.strip()]
    assert any(ln.startswith("legend: ") for ln in lines)
    assert max(text_width(ln) for ln in lines) <= width
