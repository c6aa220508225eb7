"""fswlog.report.figures: one PNG per reported file and the campaign chart."""

from __future__ import annotations

import os

import pytest

from fswlog import report
from fswlog.errors import ParameterError
from tests.report.builders import control_log, hand_log, step_log, write

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png(path) -> bool:
    with open(path, "rb") as f:
        return f.read(8) == PNG_MAGIC


def test_rmspe_figures_are_written(tmp_path):
    a = write(hand_log(), tmp_path / "a.mcap")
    b = write(hand_log(exp_id="hand/02 x"), tmp_path / "b.mcap")
    rep = report.rmspe([a, b], plot=True)
    out = tmp_path / "figs" / "new"  # created, parents included
    written = report.write_figures(rep, out)
    assert [os.path.basename(p) for p in written] == ["hand-01.png", "hand_02_x.png",
                                                     "campaign.png"]
    assert all(_png(p) for p in written)
    assert rep.figures == written
    # rerun: same names, overwritten, no temporary files left behind
    report.write_figures(rep, out)
    assert sorted(os.listdir(out)) == ["campaign.png", "hand-01.png", "hand_02_x.png"]


def test_steps_and_control_figures(tmp_path):
    s = write(step_log(), tmp_path / "s.mcap")
    c = write(control_log(), tmp_path / "c.mcap")
    for rep in (report.steps([s], plot=True), report.control([c], plot=True)):
        assert rep.ok, rep.errors
        (p,) = report.write_figures(rep, tmp_path / rep.kind)  # no campaign chart
        assert _png(p)
    assert report.control([c], plot=True).files[0].series.active_spans == ((5.0, 30.0),)


def test_figure_names_are_unique_and_safe(tmp_path):
    paths = [write(hand_log(exp_id=i), tmp_path / f"{n}.mcap")
             for n, i in enumerate(["x", "x", "campaign", "../evil", "x"])]
    rep = report.rmspe(paths)
    assert report.figure_names(rep) == ["x.png", "x-2.png", "campaign-2.png", "evil.png",
                                        "x-3.png"]


def test_write_figures_needs_plot_series(tmp_path):
    rep = report.rmspe([write(hand_log(), tmp_path / "a.mcap")])
    with pytest.raises(Exception, match="without plot=True"):
        report.write_figures(rep, tmp_path / "figs")


def _png_width(path) -> int:
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == PNG_MAGIC
    return int.from_bytes(head[16:20], "big")


def test_every_figure_kind_in_every_format_on_simulated_welds(simulated, tmp_path):
    """The step weld (rmspe, steps) and the closed-loop weld (control), each kind in
    PNG, SVG and PDF: print width, file headers, embedded fonts, modest sizes."""
    runs = [report.rmspe([simulated / "exp01.csv.gz"], plot=True),
            report.steps([simulated / "exp01.csv.gz"], plot=True),
            report.control([simulated / "exp11.csv.gz"], plot=True)]
    for rep in runs:
        assert rep.ok, rep.errors
        out = tmp_path / rep.kind
        written = report.write_figures(rep, out, ["pdf", "png", "svg"])
        stems = ["paper-exp-01-simulated" if rep.kind != "control"
                 else "paper-exp-11-simulated"] + (["campaign"] if rep.kind == "rmspe" else [])
        assert [os.path.basename(p) for p in written] == [
            f"{s}.{fmt}" for s in stems for fmt in ("png", "svg", "pdf")]
        for p in written:
            data = open(p, "rb").read()
            assert 10_000 < len(data) < 3_000_000, (p, len(data))
            if p.endswith(".png"):
                assert _png_width(p) >= 2000
            elif p.endswith(".svg"):
                assert data.startswith(b"<?xml") and b"<svg" in data[:2000]
            else:
                assert data.startswith(b"%PDF-") and b"/FontFile2" in data


def test_figures_are_reproducible(tmp_path):
    rep = report.steps([write(step_log(), tmp_path / "s.mcap")], plot=True)
    a = report.write_figures(rep, tmp_path / "a", ["png", "svg", "pdf"])
    b = report.write_figures(rep, tmp_path / "b", ["png", "svg", "pdf"])
    for x, y in zip(a, b, strict=True):
        assert open(x, "rb").read() == open(y, "rb").read(), x


def test_unknown_figure_format(tmp_path):
    rep = report.steps([write(step_log(), tmp_path / "s.mcap")], plot=True)
    with pytest.raises(ParameterError, match="unknown figure format gif"):
        report.write_figures(rep, tmp_path / "f", ["gif"])
    assert not (tmp_path / "f").exists()
