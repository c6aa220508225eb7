"""fswlog.view.documents: the info and parameters markdown documents."""

from __future__ import annotations

from fswlog import params
from fswlog.view.documents import md_cell, parameters_markdown


def test_md_cell():
    assert md_cell(None) == "–"
    assert md_cell(0.25) == "0.25" and md_cell(1e-7) == "1e-07"
    assert md_cell([1.0, "a|b", None]) == "[1, a\\|b, –]"
    assert md_cell("two\nlines") == "two lines"
    assert md_cell(3) == "3"


def test_parameters_document_lists_every_key():
    exp = params.Experiment()
    doc = parameters_markdown(exp, "exp01")
    assert doc.startswith("# Parameters of exp01\n")
    assert "| `twin.K_i` | 1000 |" in doc
    assert doc.count("\n| `") == len(params.flat(exp))
