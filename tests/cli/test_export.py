"""`fswlog export`: the table written, held rows, --no-hold, errors."""

from __future__ import annotations

import pytest

from fswlog.dataset import read_mcap
from fswlog.io import read_table
from tests.helpers import DATA, MAP_WAYS, cli, cli_ok, one_error_line, write_mapped_weld


def test_export_reports_held_rows_and_no_hold_keeps_native_samples(tmp_path):
    mcap = tmp_path / "c.mcap"
    cli_ok("ingest", DATA / "raw" / "canonical.csv", "-o", mcap)
    native = len(read_mcap(mcap).sparse["temperature_c"][0])
    r = cli_ok("export", mcap, "-o", tmp_path / "held.csv")
    assert f"wrote {tmp_path / 'held.csv'}: 20 rows" in r.stdout
    assert "temperature_c:" in r.stdout and "rows held (zero-order hold)" in r.stdout
    r = cli_ok("export", mcap, "-o", tmp_path / "native.parquet", "--no-hold")
    assert "rows held" not in r.stdout
    assert int(read_table(tmp_path / "native.parquet").present["temperature_c"].sum()) == native
    assert int(read_table(tmp_path / "held.csv").present["temperature_c"].sum()) > native


def test_export_of_a_raw_log_needs_force_to_overwrite(tmp_path):
    out = tmp_path / "c.csv"
    cli_ok("export", DATA / "raw" / "canonical.csv", "-o", out)
    before = out.read_bytes()
    line = one_error_line(cli("export", DATA / "raw" / "canonical.csv", "-o", out))
    assert "exists; use --force" in line and out.read_bytes() == before
    cli_ok("export", DATA / "raw" / "canonical.csv", "-o", out, "--force")
    assert out.read_bytes() == before


def test_export_unknown_format_is_one_line_and_writes_nothing(tmp_path):
    line = one_error_line(cli("export", DATA / "raw" / "canonical.csv", "-o",
                              tmp_path / "c.xlsx"))
    assert "unknown export format '.xlsx'; use .csv or .parquet" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("way", MAP_WAYS)
def test_export_reads_a_raw_log_with_its_mapping(tmp_path, way):
    src, args = write_mapped_weld(tmp_path / "in", way)
    out = tmp_path / "w.csv"
    r = cli_ok("export", src, "-o", out, *args)
    assert f"wrote {out}: 1200 rows" in r.stdout
    assert out.read_text().splitlines()[0] == ("time_s,spindle_torque_nm,spindle_speed_rpm,"
                                               "axial_force_n,temperature_c")


def test_export_without_the_mapping_is_one_line(tmp_path):
    src, _args = write_mapped_weld(tmp_path / "in", "option")
    line = one_error_line(cli("export", src, "-o", tmp_path / "w.csv"))
    assert "missing required signals" in line
    assert not (tmp_path / "w.csv").exists()


def test_export_merges_an_added_file_with_its_offset(tmp_path):
    main = tmp_path / "main.csv"
    main.write_text("time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n"
                    + "".join(f"{k / 100:.2f},110,1000,8300\n" for k in range(200)))
    tc = tmp_path / "TC.csv"
    tc.write_text("time_s,temperature_c\n" + "".join(f"{k / 2:.1f},{400 + k}\n"
                                                     for k in range(4)))
    out = tmp_path / "w.csv"
    cli_ok("export", main, "-o", out, "--no-hold", "--add", tc, "--offset", "TC.csv=+0.25")
    rows = [ln.split(",") for ln in out.read_text().splitlines()[1:]]
    got = [(r[0], r[-1]) for r in rows if r[-1]]
    assert got == [("0.25", "400"), ("0.75", "401"), ("1.25", "402"), ("1.75", "403")]
