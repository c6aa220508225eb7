"""fswlog.io: read_table's format dispatch and argument checks, check_file."""

from __future__ import annotations

import builtins
import os

import pytest

from fswlog.errors import InputError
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


def test_io_imports_no_other_part_of_fswlog_and_has_no_cycle():
    """fswlog.io depends on the data model only (errors, signals, units, params, arrays,
    limits; and the leaf progress-bar and deferred-import modules), and its modules
    import each other without a cycle (function-level imports included)."""
    import ast

    from tests.helpers import REPO

    allowed = {"fswlog.errors", "fswlog.signals", "fswlog.units", "fswlog.params",
               "fswlog.arrays", "fswlog.limits", "fswlog.progress", "fswlog.lazy"}
    graph: dict[str, set[str]] = {}
    for path in sorted((REPO / "fswlog" / "io").glob("*.py")):
        name = "fswlog.io" + ("" if path.stem == "__init__" else f".{path.stem}")
        deps = graph.setdefault(name, set())
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = "fswlog" if node.level == 2 else "fswlog.io"
                mod = f"{base}.{node.module}" if node.module else base
                deps |= {f"{mod}.{a.name}" if mod == "fswlog.io" else mod
                         for a in node.names}
            elif isinstance(node, ast.ImportFrom | ast.Import):
                mods = [node.module] if isinstance(node, ast.ImportFrom) else [
                    a.name for a in node.names]
                assert not any(str(m).startswith("fswlog") for m in mods), (name, mods)
    for name, deps in graph.items():
        outside = {d for d in deps if not d.startswith("fswlog.io")}
        assert outside <= allowed, (name, outside - allowed)

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        for d in graph.get(start, ()):
            if d == goal or (d not in seen and reaches(d, goal, seen | {d})):
                return True
        return False

    cyclic = [n for n in graph if n != "fswlog.io" and reaches(n, n, set())]
    assert cyclic == []


@pytest.mark.parametrize("as_bytes", [True, False])
def test_file_name_that_is_not_utf8_is_one_error(tmp_path, as_bytes):
    name = os.fsencode(tmp_path) + b"/w\xff.csv"
    with open(name, "w") as f:
        f.write(TWIN + "\n" + rows())
    with pytest.raises(InputError) as info:
        read_table(name if as_bytes else os.fsdecode(name))  # type: ignore[arg-type]
    assert str(info.value) == (f"{tmp_path}/w\\xff.csv: the file name is not UTF-8 text "
                               "(byte 0xff): rename the file")
