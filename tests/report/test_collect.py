"""fswlog.report.collect: --window, --set, folder collection and the run over files."""

from __future__ import annotations

import os

import pytest

from fswlog import report
from fswlog.errors import ParameterError
from tests.report.builders import (
    USED_ERRORS,
    control_log,
    hand_expected,
    hand_log,
    write,
)


def test_campaign_pooled_and_mean(tmp_path):
    a = write(hand_log(), tmp_path / "a.mcap")
    b = write(hand_log(offset_k=10.0, exp_id="hand-02"), tmp_path / "b.mcap")
    rep = report.rmspe([a, b])
    rs = report.rows(rep)
    assert [r["row_type"] for r in rs] == ["experiment", "experiment", "pooled",
                                           "mean_of_experiments"]
    eb = [e + 10 for e in USED_ERRORS]
    ha, hb = hand_expected(USED_ERRORS), hand_expected(eb)
    pooled, mean = rs[2], rs[3]
    assert pooled["n_used"] == 28 and pooled["n_experiments"] == 2
    assert pooled["rmspe_percent"] == pytest.approx(
        hand_expected(USED_ERRORS + eb)["rmspe_percent"], rel=1e-12)
    assert mean["rmspe_percent"] == pytest.approx(
        (ha["rmspe_percent"] + hb["rmspe_percent"]) / 2, rel=1e-12)
    assert mean["bias_k"] == pytest.approx((30 / 14 + 30 / 14 + 10) / 2, rel=1e-12)
    assert pooled["lag_s"] is None
    assert mean["n_experiments"] == 2
    text = report.format_rows(rep, "table")
    assert "POOLED" in text and "MEAN" in text and "unweighted mean of the 2" in text


@pytest.mark.parametrize("text, expected", [
    ("20:80", (20.0, 80.0)), ("20:", (20.0, None)), (":80", (None, 80.0)),
    (":", (None, None)), (" 1.5 : 2e1 ", (1.5, 20.0)), ("-5:10", (-5.0, 10.0)),
])
def test_parse_window(text, expected):
    assert report.parse_window(text) == expected


@pytest.mark.parametrize("text, match", [
    ("20", "expected START:END"), ("1:2:3", "expected START:END"),
    ("a:80", "START 'a' is not a number"), ("20:b", "END 'b' is not a number"),
    ("80:20", "END 20 s is not after START 80 s"), ("5:5", "not after"),
    ("nan:3", "START must be finite"), ("1:inf", "END must be finite"),
])
def test_parse_window_errors(text, match):
    with pytest.raises(ParameterError, match=match):
        report.parse_window(text)


def test_folder_collection_rules(tmp_path):
    names = ["b.csv", "a.mcap", "a.csv.gz", "c.parquet", "d.mat", "e.mf4", "F.CSV",
             "a.toml", "notes.txt", ".hidden.mcap", "g.replay.mcap", "g.csv",
             "h.mcap", "h.replay.mcap"]
    for n in names:
        (tmp_path / n).write_bytes(b"")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "x.mcap").write_bytes(b"")
    got = [os.path.basename(p) for p in report.folder_logs(tmp_path)]
    # a.csv.gz has an a.mcap twin; g.csv is replayed in g.replay.mcap; h.mcap is the
    # ingested input of h.replay.mcap: only the replayed file is taken
    assert got == ["F.CSV", "a.mcap", "b.csv", "c.parquet", "d.mat", "e.mf4",
                   "g.replay.mcap", "h.replay.mcap"]


def test_folder_scan_skips_report_tables_and_says_why(tmp_path):
    import gzip

    header = "row_type,id,path,alloy\nexperiment,exp01,exp01.mcap,6082\n"
    (tmp_path / "rmspe.csv").write_text(header, encoding="utf-8")
    (tmp_path / "summary.csv").write_text("\ufeff" + header, encoding="utf-8")
    with gzip.open(tmp_path / "old.csv.gz", "wt") as f:
        f.write(header)
    (tmp_path / "weld.csv").write_text("time_s,spindle_torque_nm\n0,1\n")
    (tmp_path / "rmspe.json").write_text("{}")
    found, skipped = report.folder_scan(tmp_path)
    assert [os.path.basename(p) for p in found] == ["weld.csv"]
    assert [os.path.basename(s.path) for s in skipped] == ["old.csv.gz", "rmspe.csv",
                                                           "summary.csv"]
    assert all("fswlog report table" in s.reason for s in skipped)
    assert report.folder_logs(tmp_path) == found
    srcs, errs, left_out = report.collect([tmp_path])
    assert [s.path for s in srcs] == found and not errs and left_out == skipped
    assert report.own_output(tmp_path / "weld.csv") is None


def test_collect_paths_dedupes_and_keeps_explicit_files(tmp_path):
    (tmp_path / "a.mcap").write_bytes(b"")
    (tmp_path / "empty").mkdir()
    srcs, errs = report.collect_paths([tmp_path / "a.mcap", tmp_path, tmp_path / "empty",
                                       tmp_path / "missing.mcap"])
    assert [(os.path.basename(s.path), s.explicit) for s in srcs] == [
        ("a.mcap", True), ("missing.mcap", True)]
    assert len(errs) == 1 and "folder holds no weld logs" in errs[0].message


def test_a_failing_file_among_good_ones(tmp_path):
    write(hand_log(), tmp_path / "a.mcap")
    (tmp_path / "b.mcap").write_bytes(b"not an mcap file at all")
    write(hand_log(exp_id="hand-03"), tmp_path / "c.mcap")
    rep = report.rmspe([tmp_path, tmp_path / "nothere.mcap"])
    assert [f.id for f in rep.files] == ["hand-01", "hand-03"]
    assert [os.path.basename(e.path) for e in rep.errors] == ["b.mcap", "nothere.mcap"]
    assert all(os.path.basename(e.path) in e.message for e in rep.errors)
    assert "\n" not in rep.errors[0].message
    assert not rep.ok
    assert rep.summary["n_experiments"] == 2


def test_progress_callback(tmp_path):
    a = write(hand_log(), tmp_path / "a.mcap")
    b = write(hand_log(exp_id="x"), tmp_path / "b.mcap")
    seen = []
    report.rmspe([a, b], progress=lambda i, n, p: seen.append((i, n, os.path.basename(p))))
    assert seen == [(1, 2, "a.mcap"), (2, 2, "b.mcap")]


def test_bad_override_fails_once_before_any_file(hand_path):
    with pytest.raises(ParameterError, match="unknown key 'K_x' in \\[twin\\]"):
        report.rmspe([hand_path], overrides=["twin.K_x=1"])
    with pytest.raises(ParameterError, match="expected section.key=value"):
        report.rmspe([hand_path], overrides=["K_i"])


def test_steps_skip_closed_loop_welds_in_folders(tmp_path):
    write(control_log(), tmp_path / "c.mcap")
    rep = report.steps([tmp_path])
    assert rep.ok and not rep.files and "closed-loop" in rep.skipped[0].reason


def test_steps_refuse_a_named_closed_loop_weld(tmp_path):
    write(control_log(), tmp_path / "c.mcap")
    rep = report.steps([tmp_path / "c.mcap"])
    assert not rep.files and len(rep.errors) == 1
    msg = rep.errors[0].message
    assert msg.startswith(f"{tmp_path / 'c.mcap'}: not an open-loop step weld (closed-loop "
                          "weld: n_set is the controller's output")
    assert "`report control` evaluates it" in msg


def test_variants_of_one_weld_are_labelled_and_the_double_count_is_said(tmp_path):
    from dataclasses import replace

    base = hand_log()
    for name, K_i in (("a", 800.0), ("b", 1200.0)):
        log = hand_log(offset_k=1.0 if name == "b" else 0.0)
        log.experiment = replace(base.experiment, twin=replace(base.experiment.twin, K_i=K_i))
        write(log, tmp_path / f"{name}.replay.mcap")
    write(hand_log(exp_id="hand-02"), tmp_path / "c.mcap")
    rep = report.rmspe([tmp_path / "a.replay.mcap", tmp_path / "b.replay.mcap",
                        tmp_path / "c.mcap"])
    assert [f.id for f in rep.files] == ["hand-01 [twin.K_i=800.0]",
                                         "hand-01 [twin.K_i=1200.0]", "hand-02"]
    assert rep.notes == ["hand-01: 2 variants of one weld (differing in twin.K_i); POOLED "
                         "and MEAN count it 2 times"]
    doc = report.to_dict(rep)
    assert doc["notes"] == rep.notes
    assert [e["id"] for e in doc["experiments"]][:2] == ["hand-01 [twin.K_i=800.0]",
                                                         "hand-01 [twin.K_i=1200.0]"]


def test_one_weld_in_two_files_with_the_same_parameters_is_said(tmp_path):
    write(hand_log(), tmp_path / "a.mcap")
    write(hand_log(), tmp_path / "copy.mcap")
    rep = report.rmspe([tmp_path / "a.mcap", tmp_path / "copy.mcap"])
    assert [f.id for f in rep.files] == ["hand-01", "hand-01"]
    assert rep.notes == ["hand-01: one weld with the same parameters in 2 files (a.mcap, "
                         "copy.mcap); POOLED and MEAN count it 2 times"]


def test_distinct_welds_have_no_run_notes(tmp_path):
    write(hand_log(), tmp_path / "a.mcap")
    write(hand_log(exp_id="hand-02"), tmp_path / "b.mcap")
    rep = report.rmspe([tmp_path])
    assert rep.notes == [] and "notes" not in report.to_dict(rep)
