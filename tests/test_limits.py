"""fswlog.limits: the cap on how far compressed input may expand."""

from __future__ import annotations

import os

import pytest

from fswlog import limits
from fswlog.limits import (
    DECOMPRESSED_PER_FILE_BYTE,
    MIN_DECOMPRESSED_BYTES,
    decompression_limit,
    physical_memory,
)

GIB = 1 << 30


def test_the_constants():
    assert MIN_DECOMPRESSED_BYTES == 256 * 2**20
    assert DECOMPRESSED_PER_FILE_BYTE == 64


def test_physical_memory_is_the_systems():
    want = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert physical_memory() == want > 0


def test_physical_memory_without_sysconf(monkeypatch):
    def fail(_name):
        raise ValueError("unknown")

    monkeypatch.setattr(limits.os, "sysconf", fail)
    assert physical_memory() == 16 * GIB


@pytest.mark.parametrize("size, want", [
    (0, MIN_DECOMPRESSED_BYTES),
    (1000, MIN_DECOMPRESSED_BYTES),
    (4 << 20, MIN_DECOMPRESSED_BYTES),           # 64 × 4 MiB = 256 MiB: the floor exactly
    ((4 << 20) + 1, 64 * ((4 << 20) + 1)),       # one byte more: the per-byte rule
    (10 << 20, 640 << 20),
])
def test_limit_between_the_floor_and_the_memory(monkeypatch, size, want):
    monkeypatch.setattr(limits, "physical_memory", lambda: 64 * GIB)
    assert decompression_limit(size) == want


def test_limit_is_at_most_a_quarter_of_the_memory(monkeypatch):
    monkeypatch.setattr(limits, "physical_memory", lambda: 8 * GIB)
    assert decompression_limit(1 * GIB) == 2 * GIB
    # the quarter wins over the floor too
    monkeypatch.setattr(limits, "physical_memory", lambda: 512 << 20)
    assert decompression_limit(0) == 128 << 20
