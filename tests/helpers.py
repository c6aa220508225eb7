"""Helpers shared by the tests (import them: ``from tests.helpers import cli_ok``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data"


def rerun_check(path) -> subprocess.CompletedProcess:
    """`rerun mcap check FILE` with the rerun CLI shipped in rerun-sdk."""
    exe = Path(sys.executable).parent / "rerun"
    return subprocess.run([str(exe), "mcap", "check", str(path)], capture_output=True,
                          text=True, timeout=120)


def cli(*args):
    """Run ``fswlog ARGS...`` in-process (click's CliRunner); returns the result."""
    from click.testing import CliRunner

    from fswlog.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def one_error_line(result) -> str:
    """The single ``error: …`` line of a failed command (no traceback)."""
    assert result.exit_code != 0
    errors = [ln for ln in result.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return errors[0]


def cli_ok(*args):
    """``cli(...)`` that must succeed (exit 0)."""
    r = cli(*args)
    assert r.exit_code == 0, r.output
    return r
