"""pytest configuration: fixtures and the hypothesis profile. Helpers live in tests/helpers.py."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings as _hsettings

from tests.helpers import DATA


@pytest.fixture
def data_dir() -> Path:
    return DATA


# Property tests run the same examples on every run (a red CI is reproducible); set
# FSWLOG_HYPOTHESIS=random to explore new examples locally.
_hsettings.register_profile("fswlog", derandomize=True, deadline=None, print_blob=True)
_hsettings.register_profile("random", deadline=None, print_blob=True)
_hsettings.load_profile("random" if os.environ.get("FSWLOG_HYPOTHESIS") == "random"
                        else "fswlog")
