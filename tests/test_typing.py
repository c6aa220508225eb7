"""The library and the command layer type-check (mypy, configured in pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys

from tests.helpers import REPO


def test_mypy_finds_no_error():
    r = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental"], cwd=REPO,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success: no issues found" in r.stdout


def test_the_package_ships_its_type_marker():
    assert (REPO / "fswlog" / "py.typed").is_file()
    toml = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    assert '"fswlog" = ["py.typed"]' in toml


def test_ruff_finds_no_lint_error():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "."], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
