"""fswlog.style: print sizes and resolution, formats, embedded fonts, reproducible bytes."""

from __future__ import annotations

import struct

import pytest

from fswlog import style
from fswlog.errors import ParameterError


def _png_size(path) -> tuple[int, int]:
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def _figure():
    with style.rc_context():
        fig = style.figure(style.FULL_WIDTH_IN, 3.0)
        ax = fig.subplots()
        ax.plot([0, 1, 2], [500.0, 510.0, 505.0], label=style.SYMBOLS["T_hat"],
                **style.LINES["T_hat"].kwargs())
        ax.set_xlabel(style.axis_label("time", "s", "t"))
        ax.set_ylabel(style.axis_label("temperature", "°C", "T"))
        ax.legend()
    return fig


def test_formats_are_parsed_in_a_fixed_order():
    assert style.parse_formats("pdf, PNG,svg,png") == ("png", "svg", "pdf")
    assert style.parse_formats(["svg"]) == ("svg",)
    with pytest.raises(ParameterError, match="unknown figure format bmp; expected one or "
                                             "more of png,svg,pdf"):
        style.parse_formats("png,bmp")
    with pytest.raises(ParameterError, match=r"\(none\)"):
        style.parse_formats(" , ")


def test_axis_labels_carry_symbol_and_unit():
    assert style.axis_label("temperature", "°C", "T") == "temperature $T$ [°C]"
    assert style.axis_label("spindle speed", "1/min") == "spindle speed [1/min]"
    assert style.axis_label("x", "K", r"$\Delta$") == r"x $\Delta$ [K]"


def test_full_width_png_at_print_resolution(tmp_path):
    (p,) = style.save(_figure(), tmp_path / "f", ["png"])
    w, h = _png_size(p)
    assert w == round(style.FULL_WIDTH_IN * style.PRINT_DPI) >= 2000
    assert h == round(3.0 * style.PRINT_DPI)


def test_pdf_embeds_truetype_fonts_and_svg_has_no_text_to_substitute(tmp_path):
    png, svg, pdf = style.save(_figure(), tmp_path / "f", ["pdf", "svg", "png"])
    data = open(pdf, "rb").read()
    assert data.startswith(b"%PDF-")
    assert b"/FontFile2" in data  # TrueType program embedded (pdf.fonttype 42)
    assert b"/Subtype /Type3" not in data
    text = open(svg, encoding="utf-8").read()
    assert text.startswith("<?xml") and "<svg" in text
    assert "<text" not in text  # glyphs as paths: no font needed to view it


def test_same_figure_same_bytes(tmp_path):
    a = style.save(_figure(), tmp_path / "a", style.FORMATS)
    b = style.save(_figure(), tmp_path / "b", style.FORMATS)
    for x, y in zip(a, b, strict=True):
        assert open(x, "rb").read() == open(y, "rb").read(), x


@pytest.mark.parametrize("panel", [("T", "T_hat", "T_set", "T_controlled", "band"),
                                   ("n", "n_set"), ("switch_on", "step", "window")])
def test_lines_of_one_panel_differ_in_more_than_colour(panel):
    """Grey print: the lines drawn together differ in dash pattern, width or marker."""
    looks = [(str(style.LINES[r].linestyle), style.LINES[r].linewidth, style.LINES[r].marker)
             for r in panel]
    assert len(set(looks)) == len(looks)
