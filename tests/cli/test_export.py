"""`fswlog export`: the table written, held rows, --no-hold, errors."""

from __future__ import annotations

from fswlog.dataset import read_mcap
from fswlog.io import read_table
from tests.helpers import DATA, cli, cli_ok, one_error_line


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
