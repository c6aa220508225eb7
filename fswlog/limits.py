"""Resource caps shared by every reader: how much a compressed input may expand to."""

from __future__ import annotations

import os

#: Decompressed data may always reach this size [B], whatever the size of the input.
MIN_DECOMPRESSED_BYTES = 256 << 20
#: ... and up to this many times the size of the file that holds it.
DECOMPRESSED_PER_FILE_BYTE = 64


def physical_memory() -> int:
    """The machine's physical memory [B] (16 GiB when the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 34


def decompression_limit(file_size: int) -> int:
    """The most bytes compressed data from a *file_size*-byte file may decompress to [B]:
    ``max(256 MiB, 64 × file_size)``, at most a quarter of the physical memory. Real weld
    logs compress 3–20 fold; a decompression bomb (zeros, repeated rows) far more."""
    return min(max(MIN_DECOMPRESSED_BYTES, DECOMPRESSED_PER_FILE_BYTE * file_size),
               physical_memory() // 4)
