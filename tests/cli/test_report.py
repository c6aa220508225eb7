"""Tests of ``fswlog report`` through click's CliRunner."""

from __future__ import annotations

import csv
import io
import json
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from fswlog import params
from fswlog.cli import main
from fswlog.dataset import WeldLog, write_mcap
from tests.helpers import MAP_WAYS, write_mapped_weld


def small_log(exp_id: str, offset_k: float) -> WeldLog:
    """0–3 s at 100 Hz, a 10 Hz thermocouple at 500 °C, T̂ = T + offset on every row;
    weld window 0.5–2.5 s from the experiment file (21 native samples)."""
    t = np.round(np.arange(301) * 0.01, 10)
    exp = params.from_dict({"experiment": {"id": exp_id, "weld_start_s": 0.5,
                                           "weld_end_s": 2.5}})
    return WeldLog(time_s=t, sparse={"temperature_c": (t[::10], np.full(31, 500.0))},
                   replay={"temperature_hat_replay_c": np.full(t.size, 500.0 + offset_k),
                           "input_held": np.zeros(t.size), "step_skipped": np.zeros(t.size)},
                   experiment=exp)


@pytest.fixture
def folder(tmp_path):
    for name, offset in (("a", 5.0), ("c", -10.0)):
        with open(tmp_path / f"{name}.mcap", "wb") as f:
            write_mcap(small_log(f"exp-{name}", offset), f)
    return tmp_path


def run(*args):
    return CliRunner().invoke(main, ["report", *map(str, args)])


def test_table_on_stdout_phases_and_progress_on_stderr(folder):
    r = run("rmspe", folder)
    assert r.exit_code == 0, r.output
    out = r.stdout.splitlines()
    a = next(ln for ln in out if ln.startswith("exp-a"))
    # e = +5 K at 21 samples: RMSPE 5/500 = 1 %, bias 5 K
    assert "1.00" in a.split() and "21" in a.split()
    assert any(ln.startswith("POOLED") for ln in out)
    # one progress line per file (in completion order: files run in parallel)
    progress = sorted(ln for ln in r.stderr.splitlines() if ln.startswith("[") and "/2]" in ln)
    assert [ln[:5] for ln in progress] == ["[1/2]", "[2/2]"]
    assert {ln.split()[1] for ln in progress} == {"a.mcap", "c.mcap"}
    assert "exp-a: window 0.50–2.50 s (weld phase); phases: weld 0.50–2.50 s from the " \
           "experiment file" in r.stderr
    assert "phases" not in r.stdout


def test_json_keeps_stdout_clean(folder):
    r = run("rmspe", folder, "--format", "json")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert [e["id"] for e in doc["experiments"]] == ["exp-a", "exp-c"]
    assert doc["experiments"][1]["bias_k"] == pytest.approx(-10.0)
    assert doc["campaign"]["mean_of_experiments"]["bias_k"] == pytest.approx(-2.5)
    assert "phases:" not in r.stderr  # the phases are in the JSON
    assert doc["experiments"][0]["phases"]["method"] == "experiment"


def test_csv_and_markdown(folder):
    r = run("rmspe", folder, "--format", "csv", "--kelvin", "--precision", "full")
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [x["id"] for x in rows] == ["exp-a", "exp-c", "POOLED", "MEAN"]
    assert float(rows[0]["rmspe_percent"]) == pytest.approx(5 / 773.15 * 100)
    assert rows[0]["rmspe_kelvin"] == "true"
    # rounded by default: RMSPE to 0.01 %
    rounded = list(csv.DictReader(io.StringIO(run("rmspe", folder, "--format", "csv",
                                                  "--kelvin").stdout)))
    assert rounded[0]["rmspe_percent"] == "0.65"
    md = run("rmspe", folder, "--format", "markdown").stdout.splitlines()
    head = next(i for i, ln in enumerate(md) if ln.startswith("| id |"))
    assert md[head + 1].startswith("|---|")


def test_one_failing_file_exit_1(folder):
    (folder / "b.mcap").write_bytes(b"garbage")
    r = run("rmspe", folder)
    assert r.exit_code == 1
    ids = [ln.split()[0] for ln in r.stdout.splitlines() if ln.startswith("exp-")]
    assert ids == ["exp-a", "exp-c"]
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "b.mcap" in errors[0]


def test_window_option(folder):
    r = run("rmspe", folder / "a.mcap", "--window", "1:", "--format", "json")
    e = json.loads(r.stdout)["experiments"][0]
    assert (e["window_start_s"], e["window_end_s"], e["window_source"]) == (1.0, 3.0,
                                                                            "option")
    assert e["n_used"] == 21


@pytest.mark.parametrize("value, message", [
    ("80:20", "END 20 s is not after START 80 s"), ("abc", "expected START:END"),
])
def test_bad_window_is_a_usage_error(folder, value, message):
    r = run("rmspe", folder, "--window", value)
    assert r.exit_code == 2
    assert message in r.stderr


def test_bad_override_one_line(folder):
    r = run("rmspe", folder, "--set", "twin.nope=1")
    assert r.exit_code == 1
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("error: ") and "unknown key 'nope' in [twin]" in line


def test_control_on_open_loop_file(folder):
    r = run("control", folder / "a.mcap")
    assert r.exit_code == 1 and "not a closed-loop weld" in r.stderr
    r = run("control", folder)
    assert r.exit_code == 0 and "skipped" in r.stderr


def test_plot_option(folder, tmp_path):
    figs = tmp_path / "figs"
    r = run("rmspe", folder, "--plot", figs)
    assert r.exit_code == 0
    for name in ("exp-a.png", "exp-c.png", "campaign.png"):
        assert (figs / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_without_matplotlib(folder, tmp_path, monkeypatch):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    r = run("rmspe", folder, "--plot", tmp_path / "figs")
    assert r.exit_code == 1
    assert "pip install 'fswlog[plot]'" in r.stderr
    assert r.stdout == ""


def test_plot_formats(folder, tmp_path):
    figs = tmp_path / "figs"
    r = run("rmspe", folder, "--plot", figs, "--plot-format", "svg,pdf,png")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in figs.iterdir()) == sorted(
        f"{s}.{e}" for s in ("exp-a", "exp-c", "campaign") for e in ("png", "svg", "pdf"))
    r = run("rmspe", folder, "--plot", tmp_path / "no", "--plot-format", "png,bmp")
    assert r.exit_code == 2 and "unknown figure format bmp" in r.stderr
    assert not (tmp_path / "no").exists()


@pytest.fixture
def long_ids(tmp_path):
    """The folder of the table-width tests: ids as long as the sample campaign's, a step
    weld and a closed-loop weld."""
    from tests.report.builders import control_log, step_log

    d = tmp_path / "long"
    d.mkdir()
    for i, offset in enumerate((5.0, -10.0, 2.5), 1):
        with open(d / f"exp{i:02d}.mcap", "wb") as f:
            write_mcap(small_log(f"paper-exp-{i:02d}-simulated", offset), f)
    for name, log in (("step.mcap", step_log()), ("control.mcap", control_log())):
        with open(tmp_path / name, "wb") as f:
            write_mcap(log, f)
    return tmp_path


@pytest.mark.parametrize("width", [80, 120])
@pytest.mark.parametrize("columns", ["compact", "all"])
@pytest.mark.parametrize("kind, target", [("rmspe", "long"), ("steps", "step.mcap"),
                                          ("control", "control.mcap")])
def test_tables_fit_the_terminal(long_ids, width, columns, kind, target):
    from fswlog.report.tables import text_width

    r = CliRunner().invoke(main, ["report", kind, str(long_ids / target), "--columns",
                                  columns], env={"COLUMNS": str(width)})
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert max(text_width(ln) for ln in lines) <= width
    assert any(ln.startswith("legend: ") for ln in lines)
    if columns == "compact" and width == 80:
        assert any("more column(s) with --columns all" in ln for ln in lines)
    if columns == "all":
        assert not any("more column(s)" in ln for ln in lines)


def test_wider_terminal_more_columns_and_all_wraps(long_ids):
    def table(width, *args):
        r = CliRunner().invoke(main, ["report", "rmspe", str(long_ids / "long"), *args],
                               env={"COLUMNS": str(width)})
        return r.stdout

    narrow, wide = table(80), table(120)
    assert len(narrow.splitlines()[2].split()) < len(wide.splitlines()[2].split())
    every = table(80, "--columns", "all")
    # wrapped into blocks that each repeat the id; every header spelled out
    assert sum(1 for ln in every.splitlines() if ln.startswith("id ")) >= 3
    for header in ("dropouts", "[count/s]", "ill-conditioned", "excluded", "[missing/held]"):
        assert header in every, header
    assert "dropouts [count/s] = thermocouple gaps" in " ".join(every.split())
    assert "ill-conditioned [%] = samples where T̂ cannot be resolved" in " ".join(
        every.split())
    assert "drop " not in every and "ill " not in every


def test_precision_full_table(folder):
    r = CliRunner().invoke(main, ["report", "rmspe", str(folder / "a.mcap"), "--precision",
                                  "full"], env={"COLUMNS": "120"})
    row = next(ln for ln in r.stdout.splitlines() if ln.startswith("exp-a"))
    assert "1.0" in row.split() and "5.0" in row.split()
    assert run("rmspe", folder, "--precision", "exact").exit_code == 2


@pytest.mark.parametrize("way", MAP_WAYS)
def test_report_reads_a_raw_log_with_its_mapping(tmp_path, way):
    src, args = write_mapped_weld(tmp_path / "in", way)
    target = src if way == "option" else src.parent  # a folder finds it too
    r = run("rmspe", target, "--format", "json", *args)
    assert r.exit_code == 0, r.output
    assert [e["id"] for e in json.loads(r.stdout)["experiments"]] == ["weld"]


def test_report_without_the_mapping_is_the_files_error(tmp_path):
    src, _args = write_mapped_weld(tmp_path / "in", "option")
    r = run("rmspe", src)
    assert r.exit_code == 1 and "missing required signals" in r.stderr


def test_report_over_a_campaign_output_skips_its_report_table(tmp_path):
    src, args = write_mapped_weld(tmp_path / "in", "folder")
    out = tmp_path / "out"
    c = CliRunner().invoke(main, ["campaign", str(src.parent), "-o", str(out), "--no-view",
                                  "-j", "1"])
    assert c.exit_code == 0, c.output
    r = run("rmspe", out, "--format", "json")
    assert r.exit_code == 0, r.output
    assert f"skipped {out / 'rmspe.csv'}: an fswlog report table" in r.stderr
    doc = json.loads(r.stdout)
    assert [e["id"] for e in doc["experiments"]] == ["weld"]
    assert doc["skipped"] == [{"path": str(out / "rmspe.csv"), "reason": (
        "an fswlog report table (header row_type,id,path,…), not a weld log")}]


def test_steps_on_a_named_closed_loop_weld_is_refused(tmp_path):
    from tests.report.builders import control_log, write

    write(control_log(), tmp_path / "c.mcap")
    r = run("steps", tmp_path / "c.mcap")
    assert r.exit_code == 1
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "not an open-loop step weld" in errors[0]


def test_replays_with_different_set_values_are_labelled_variants(tmp_path):
    src, args = write_mapped_weld(tmp_path / "in", "folder")
    cli = CliRunner()
    assert cli.invoke(main, ["ingest", str(src), "-o", str(tmp_path / "w.mcap")]).exit_code == 0
    for K_i in ("800", "1200"):
        r = cli.invoke(main, ["replay", str(tmp_path / "w.mcap"), "-o",
                              str(tmp_path / f"K{K_i}.replay.mcap"), "--set", f"twin.K_i={K_i}"])
        assert r.exit_code == 0, r.output
    r = run("rmspe", tmp_path / "K800.replay.mcap", tmp_path / "K1200.replay.mcap")
    assert r.exit_code == 0, r.output
    ids = [ln.split("  ")[0] for ln in r.stdout.splitlines() if ln.startswith("weld")]
    assert ids == ["weld [twin.K_i=800.0]", "weld [twin.K_i=1200.0]"]
    assert ("note: weld: 2 variants of one weld (differing in twin.K_i); POOLED and MEAN "
            "count it 2 times") in r.stderr.splitlines()
