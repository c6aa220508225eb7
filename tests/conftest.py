"""pytest configuration: fixtures and the hypothesis profile. Helpers live in tests/helpers.py."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings as _hsettings

from tests.helpers import DATA


@pytest.fixture
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="module")
def local_cluster() -> Iterator[Any]:
    """A real Dask ``LocalCluster`` on 127.0.0.1: two single-threaded worker processes
    (skipped without the dask extra)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                  dashboard_address=":0", host="127.0.0.1") as c:
        yield c


# Property tests run the same examples on every run (a red CI is reproducible); set
# FSWLOG_HYPOTHESIS=random to explore new examples locally.
_hsettings.register_profile("fswlog", derandomize=True, deadline=None, print_blob=True)
_hsettings.register_profile("random", deadline=None, print_blob=True)
_hsettings.load_profile("random" if os.environ.get("FSWLOG_HYPOTHESIS") == "random"
                        else "fswlog")
