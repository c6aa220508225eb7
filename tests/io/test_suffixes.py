"""fswlog.io.suffixes: the one table of file endings."""

from __future__ import annotations

import pytest

from fswlog.io.suffixes import (
    RAW_SUFFIXES,
    is_mcap,
    is_raw_log,
    log_stem,
    log_suffix,
    raw_format,
)


@pytest.mark.parametrize(("name", "fmt"), [
    ("a.csv", "csv"), ("a.CSV.GZ", "csv"), ("a.tsv.gz", "csv"), ("a.txt", "csv"),
    ("a.pq", "parquet"), ("a.parquet", "parquet"), ("a.mat", "mat"), ("a.MDF", "mf4"),
    ("a.mcap", None), ("a.xlsx", None), ("a", None)])
def test_raw_format(name, fmt):
    assert raw_format(name) == fmt
    assert is_raw_log(name) == (fmt is not None)


def test_stem_and_suffix_keep_the_spelling():
    assert log_suffix("dir/exp01.CSV.gz") == ".CSV.gz" and log_stem("dir/exp01.CSV.gz") == "exp01"
    assert log_suffix("exp01.replay.mcap") == ".replay.mcap"
    assert log_stem("exp01.replay.mcap") == "exp01"
    assert log_suffix("notes.dat") == ".dat" and log_stem("notes.dat") == "notes"
    assert log_stem("README") == "README"


def test_is_mcap_and_every_ending_is_lower_case():
    assert is_mcap("w.MCAP") and is_mcap("w.replay.mcap") and not is_mcap("w.csv")
    assert all(s == s.lower() for suf in RAW_SUFFIXES.values() for s in suf)
