"""fswlog.io: read_table's format dispatch and argument checks, check_file."""

from __future__ import annotations

import builtins
import os

import pytest

from fswlog.io import read_table
from tests.helpers import DATA, strict_warnings
from tests.helpers import TWIN_HEADER as TWIN
from tests.helpers import read_raises as raises
from tests.helpers import twin_rows as rows
from tests.helpers import write_log as write

RAW = DATA / "raw"
_strict = pytest.fixture(autouse=True)(strict_warnings)


def test_read_table_rejects_non_canonical_required():
    with pytest.raises(ValueError, match="not a canonical log signal"):
        read_table(RAW / "canonical.csv", required=("torque",))


def test_unknown_extension(tmp_path):
    raises(write(tmp_path, "x", "log.xlsx"), r"log\.xlsx: unknown file type \.xlsx \(fswlog "
                                             r"reads \.csv, \.txt, \.tsv, \.csv\.gz")


def test_missing_file(tmp_path):
    raises(tmp_path / "nope.csv", r"nope\.csv: no such file")


def test_empty_file(tmp_path):
    raises(write(tmp_path, b""), r"log\.csv: is empty \(0 bytes\)")


def test_directory(tmp_path):
    d = tmp_path / "logs.csv"
    d.mkdir()
    raises(d, r"logs\.csv: is a directory, not a data file")
    raises(tmp_path, r"is a directory, not a data file")


def test_unreadable_file_permission_error_via_monkeypatched_open(tmp_path, monkeypatch):
    p = write(tmp_path, TWIN + "\n" + rows())
    real_open = builtins.open

    def fake_open(file, *args, **kwargs):
        if os.fspath(file) == str(p):
            raise PermissionError(13, "Permission denied", str(p))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake_open)
    err = raises(p, r"log\.csv: cannot read: permission denied")
    assert isinstance(err.__cause__, PermissionError)


def test_bad_delimiter_argument(tmp_path):
    raises(write(tmp_path, TWIN + "\n" + rows()), r"delimiter must be one of", delimiter=":")
