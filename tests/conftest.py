"""Shared test helpers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data"


def rerun_check(path) -> subprocess.CompletedProcess:
    """`rerun mcap check FILE` with the rerun CLI shipped in rerun-sdk."""
    exe = Path(sys.executable).parent / "rerun"
    return subprocess.run([str(exe), "mcap", "check", str(path)], capture_output=True,
                          text=True, timeout=120)


@pytest.fixture
def data_dir() -> Path:
    return DATA
