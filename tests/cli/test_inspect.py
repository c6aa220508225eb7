"""`fswlog inspect`: a preview of a raw log, before a mapping file is written."""

from __future__ import annotations

import json

from tests.helpers import REAL_MAP, RealWeld, cli, cli_ok, one_error_line


def test_inspect_without_a_mapping_shows_what_is_missing(tmp_path):
    src = RealWeld(n=300).messy_csv(tmp_path / "weld.csv", encoding="cp1252")
    out = cli_ok("inspect", src).stdout
    assert "encoding: cp1252" in out and "delimiter: '\\t'" in out and "decimal: ," in out
    assert "header line: 5" in out and "time format: iso8601 (start 2024-03-12T08:15:03.25)" in out
    assert "metadata: Bediener = Müller" in out
    assert "missing: spindle_torque_nm, spindle_speed_rpm, axial_force_n" in out
    assert "guessed the first column 'Zeit'" in out


def test_inspect_json_with_the_automatic_mapping(tmp_path):
    src = RealWeld(n=300).messy_csv(tmp_path / "weld.csv")
    (tmp_path / "weld.map.toml").write_text(REAL_MAP, encoding="utf-8")
    d = json.loads(cli_ok("inspect", src, "--format", "json").stdout)
    assert d["mapping_file"].endswith("weld.map.toml")
    assert d["rows"] == 300 and d["missing"] == []
    cols = {c["header"]: c for c in d["columns"]}
    assert cols["Kraft [kN]"]["signal"] == "axial_force_n" and cols["Kraft [kN]"]["unit"] == "kN"
    assert cols["Temperatur [°C]"]["samples"] == 3
    assert round(cols["Temperatur [°C]"]["rate_hz"]) == 10
    assert round(cols["Zeit"]["rate_hz"]) == 1000
    assert d["detected"]["header_line"] == "5"


def test_inspect_extra_columns_and_explicit_map(tmp_path):
    src = tmp_path / "w.csv"
    src.write_text("t [s],Kanal 1 [bar]\n0.0,1\n0.5,2\n", encoding="utf-8")
    m = tmp_path / "m.toml"
    m.write_text('[columns]\ntime_s = "t"\n', encoding="utf-8")
    out = cli_ok("inspect", src, "--map", m).stdout
    assert "Kanal 1 [bar]" in out and "extra" in out and "bar" in out
    assert "2 Hz" in out and "guessed" not in out


def test_inspect_bad_input_is_one_line(tmp_path):
    src = tmp_path / "w.csv"
    src.write_text("time_s,x\n0.0,1\n0.0,2\n", encoding="utf-8")
    line = one_error_line(cli("inspect", src))
    assert str(src) in line and "line 3" in line
