"""fswlog.report.tables: the JSON document, CSV, markdown and the text table."""

from __future__ import annotations

import csv
import io
import json

import pytest

from fswlog import report
from fswlog.errors import ParameterError
from fswlog.report import tables
from tests.helpers import decimated_exp01


def test_json_document(hand_path):
    rep = report.rmspe([hand_path])
    doc = json.loads(report.format_rows(rep, "json", precision="full"))
    assert doc["report"] == "rmspe" and doc["errors"] == [] and doc["skipped"] == []
    assert doc["rmspe_variant"].startswith("celsius")
    e = doc["experiments"][0]
    assert (e["window_start_s"], e["window_end_s"], e["window_source"]) == (0.5, 2.5,
                                                                            "weld_phase")
    assert e["phases"]["method"] == "experiment"
    assert e["phases"]["weld_start_s"] == 0.5 and e["phases"]["plunge_start_s"] is None
    assert e["parameters"]["experiment.id"] == "hand-01"
    assert e["parameters"]["twin.K_i"] == 1000.0
    assert e["replay"]["source"] == "stored"
    assert e["thermocouple"]["thermocouple_dropouts"] == 2
    assert e["rmspe_percent"] == pytest.approx(1.9639610121239315)
    assert e["n_used"] == 14 and e["lag_s"] is None
    for key in ("bias_k", "std_k", "mae_k", "rmse_k", "min_k", "max_k", "p05_k", "p95_k",
                "ill_conditioned_share", "saturated_share", "n_excluded_in_window"):
        assert key in e
    camp = doc["campaign"]
    assert camp["pooled"]["n_used"] == 14
    assert camp["mean_of_experiments"]["rmspe_percent"] == pytest.approx(e["rmspe_percent"])

def test_csv_parses_back(hand_path):
    rep = report.rmspe([hand_path])
    rows = list(csv.DictReader(io.StringIO(report.format_rows(rep, "csv",
                                                              precision="full"))))
    assert [r["row_type"] for r in rows] == ["experiment", "pooled", "mean_of_experiments"]
    assert float(rows[0]["rmspe_percent"]) == pytest.approx(1.9639610121239315, rel=1e-15)
    assert rows[0]["lag_s"] == ""
    assert int(rows[0]["n_used"]) == 14
    assert rows[0]["rmspe_kelvin"] == "false"

def test_markdown_has_a_header_row(hand_path):
    text = report.format_rows(report.rmspe([hand_path]), "markdown")
    lines = text.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("| id |"))
    assert lines[head + 1].startswith("|---|")
    assert "RMSPE [%]" in lines[head]
    assert any(ln.startswith("| hand-01 |") and "1.96" in ln for ln in lines)
    assert any(ln.startswith("| **POOLED** |") for ln in lines)

def test_table_has_units_and_values(hand_path):
    text = report.format_rows(report.rmspe([hand_path]), "table", columns="all")
    assert "[mm/min]" in text and "[kN]" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("hand-01"))
    # times to the sample period (0.01 s), temperatures to 0.1 K, RMSPE to 0.01 %
    for cell in ("5083-H111", "200", "7.8", "800–900", "0.50–2.50", "14", "1.96", "2.1",
                 "-15.0", "30.0", "-5.2", "20.2", "1/2", "2/0.50"):
        assert cell in row.split(), cell

def test_unknown_format():
    with pytest.raises(ParameterError, match="unknown format 'xml'"):
        report.format_rows(report.CampaignReport("rmspe", report.ReportOptions()), "xml")


@pytest.mark.parametrize("period, digits", [(0.01, 2), (0.009999999999999787, 2),
                                            (0.001, 3), (0.005, 3), (0.1, 1), (1.0, 0),
                                            (float("nan"), 3), (0.0, 3)])
def test_time_decimals(period, digits):
    assert tables.time_decimals(period) == digits


@pytest.mark.parametrize("key, value, rounded", [
    ("rmspe_percent", 1.9639610121239315, 1.96), ("bias_k", 25.100000000000023, 25.1),
    ("lag_s", -0.10000000000000142, -0.1), ("T_after_c", 499.96, 500.0),
    ("ill_conditioned_share", 0.123456, 0.1235), ("axial_force_n", 8250.7, 8300.0),
    ("welding_speed_mm_min", 99.6, 100.0), ("n_set_oscillation_rpm", 3.44, 3.4),
    ("min_k", -0.04, 0.0), ("n_used", 14, 14), ("rmspe_kelvin", False, False),
    ("id", "x", "x"),
])
def test_rounding_by_unit_suffix(key, value, rounded):
    got = tables.round_value(value, tables.decimals(key, 2))
    assert got == rounded and type(got) is type(rounded)
    assert str(got) != "-0.0"


def test_same_numbers_in_table_markdown_csv_and_json(hand_path):
    rep = report.rmspe([hand_path])
    doc = json.loads(report.format_rows(rep, "json"))
    e = doc["experiments"][0]
    row = next(csv.DictReader(io.StringIO(report.format_rows(rep, "csv"))))
    table = next(ln for ln in report.format_rows(rep, "table", columns="all").splitlines()
                 if ln.startswith("hand-01")).split()
    md = next(ln for ln in report.format_rows(rep, "markdown", columns="all").splitlines()
              if ln.startswith("| hand-01"))
    md_cells = [c.strip() for c in md.strip("|").split("|")]
    for key, text in (("rmspe_percent", "1.96"), ("bias_k", "2.1"), ("std_k", "9.6"),
                      ("p05_k", "-5.2"), ("p95_k", "20.2"), ("rmse_k", "9.8")):
        assert e[key] == float(text) == float(row[key]), key
        assert text in table and text in md_cells, key
    assert e["window_start_s"] == 0.5 and e["phases"]["weld_end_s"] == 2.5
    assert e["thermocouple"]["thermocouple_dropout_s"] == 0.5
    assert e["parameters"]["twin.K_p"] == 0.15  # inputs are never rounded
    camp = doc["campaign"]["mean_of_experiments"]
    assert camp["rmspe_percent"] == 1.96
    assert doc["campaign"]["range_of_experiments"]["bias_k"]["min"] == 2.1
    # full precision: every digit, in JSON and CSV alike
    full = json.loads(report.format_rows(rep, "json", precision="full"))["experiments"][0]
    assert full["bias_k"] == pytest.approx(30 / 14, rel=1e-15)


def test_csv_has_no_float_noise(hand_path):
    text = report.format_rows(report.rmspe([hand_path]), "csv")
    for cell in text.replace("\n", ",").split(","):
        if "." in cell and cell.replace(".", "").replace("-", "").isdigit():
            assert len(cell.split(".")[1]) <= 4, cell


def test_unknown_precision_and_columns(hand_path):
    rep = report.rmspe([hand_path])
    with pytest.raises(ParameterError, match="unknown precision 'exact'"):
        report.format_rows(rep, "csv", precision="exact")
    with pytest.raises(ParameterError, match="unknown column set 'some'"):
        report.format_rows(rep, "table", columns="some")


def test_decimated_weld_reports_substeps_and_loop_gain(tmp_path):
    """A 100 Hz weld: ``auto`` takes N > 1 sub-steps; the row, the JSON document, the
    CSV and the full table carry N and the largest loop gain."""
    rep = report.rmspe([decimated_exp01(tmp_path, 10)])
    row = report.rows(rep)[0]
    n, g = row["observer_substeps"], row["observer_loop_gain_max"]
    assert n > 1 and 0.0 < g <= 1.0
    e = json.loads(report.format_rows(rep, "json"))["experiments"][0]
    assert e["observer_substeps"] == n and e["observer_loop_gain_max"] == round(g, 2)
    first = next(csv.DictReader(io.StringIO(report.format_rows(rep, "csv"))))
    assert (first["observer_substeps"], first["observer_loop_gain_max"]) == (str(n),
                                                                             str(round(g, 2)))
    text = report.format_rows(rep, "table", columns="all")
    head = next(ln for ln in text.splitlines() if ln.split()[:1] == ["id"])
    line = next(ln for ln in text.splitlines() if ln.startswith(row["id"]))
    assert "g_max" in head.split() and "N" in head.split()
    assert str(n) in line.split() and f"{g:.2f}" in line.split()
    assert "N = observer sub-steps per logged sample" in text
