"""fswlog.mcap.validate (the strict checks) and the reader's defences against damage that
looks like something else: a flipped length in a complete file, a damaged summary,
decompression bombs, inflated statistics."""

from __future__ import annotations

import struct
import warnings
import zlib

import numpy as np
import pytest
import zstandard

from fswlog.errors import FswlogWarning, McapError
from fswlog.mcap import MAGIC, Opcode, read
from fswlog.mcap.validate import validate
from tests.conformance.builders import fswlog_file, no_data, record_offsets
from tests.mcap.samples import chunk_indexes, footer, put


def test_valid_files_pass(tmp_path):
    validate(put(tmp_path, fswlog_file()))
    validate(put(tmp_path, no_data(), "nd.mcap"))


def test_flipped_record_length_is_corrupt_not_truncated(tmp_path):
    """Issue #15 item 3: a complete file (footer + closing magic) whose records do not
    walk to the footer is corrupt, with the offset, never a truncation warning."""
    raw = bytearray(fswlog_file())
    ci = chunk_indexes(bytes(raw))[1]
    raw[ci.chunk_start_offset + 1 + 5] ^= 0x10  # the chunk's length field, high bytes
    p = put(tmp_path, bytes(raw))
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)  # no "truncated" warning
        with pytest.raises(McapError, match=f"record at byte {ci.chunk_start_offset}: .*"
                                            "corrupt, not truncated"):
            read(p)
    with pytest.raises(McapError, match=f"byte {ci.chunk_start_offset}"):
        validate(p)


def test_summary_crc_is_checked(tmp_path):
    """Issue #15 item 8: a corrupt summary is an error of every reader."""
    raw = bytearray(fswlog_file())
    s_start, _so, _crc = footer(bytes(raw))
    raw[s_start + 20] ^= 0x01
    p = put(tmp_path, bytes(raw))
    with pytest.raises(McapError, match="summary CRC mismatch"):
        read(p)
    with pytest.raises(McapError, match="summary CRC mismatch"):
        validate(p)


def _chunk_file(compression: str, payload_size: int, declared: int, frame: bytes) -> bytes:
    """A minimal file: header, one chunk of *compression* declaring *declared* bytes,
    data end, footer (no summary)."""
    def rec(op: int, body: bytes) -> bytes:
        return struct.pack("<BQ", op, len(body)) + body

    head = MAGIC + rec(Opcode.HEADER, struct.pack("<I", 0) + struct.pack("<I", 0))
    comp = compression.encode()
    body = (struct.pack("<QQQI", 0, 0, declared, 0) + struct.pack("<I", len(comp)) + comp
            + struct.pack("<Q", len(frame)) + frame)
    data = head + rec(Opcode.CHUNK, body)
    data += rec(Opcode.DATA_END, struct.pack("<I", zlib.crc32(data)))
    fh = struct.pack("<BQQQ", Opcode.FOOTER, 20, 0, 0)
    return data + fh + struct.pack("<I", zlib.crc32(fh)) + MAGIC


def _zstd_zeros(n: int) -> bytes:
    c = zstandard.ZstdCompressor(level=1).compressobj(size=n)
    block = bytes(64 << 20)
    out = [c.compress(block) for _ in range(n // len(block))]
    return b"".join(out) + c.flush()


def test_zstd_bomb_declared_honestly_is_refused_without_allocating(tmp_path):
    """Issue #15 item 13: one zstd chunk of 3 GiB zeros in a file of a few hundred KB."""
    n = 3 << 30
    frame = _zstd_zeros(n)
    p = put(tmp_path, _chunk_file("zstd", n, n, frame))
    assert p.stat().st_size < 1 << 20
    with pytest.raises(McapError, match="decompression bomb"):
        read(p)


def test_zstd_stream_longer_than_declared_stops_at_the_bound(tmp_path):
    frame = _zstd_zeros(256 << 20)
    p = put(tmp_path, _chunk_file("zstd", 0, 1000, frame))
    with pytest.raises(McapError, match="more than uncompressed bytes, not the 1000"):
        read(p)


def test_lz4_bomb_is_refused(tmp_path):
    lz4 = pytest.importorskip("lz4.frame")
    frame = lz4.compress(bytes(64 << 20))
    p = put(tmp_path, _chunk_file("lz4", 0, 1000, frame))
    with pytest.raises(McapError, match="not the 1000 it declares"):
        read(p)


def test_inflated_statistics_count_does_not_allocate(tmp_path):
    """Issue #15 item 13: a Statistics channel count of 2**40 (with a valid summary CRC)
    only limits preallocation; the file reads normally."""
    raw = bytearray(fswlog_file())
    s_start, _so, _crc = footer(bytes(raw))
    foot_at = len(raw) - 8 - 29
    for off, op, n in record_offsets(bytes(raw)):
        if op == Opcode.STATISTICS:
            struct.pack_into("<Q", raw, off + 9 + 46 + 2, 1 << 40)  # first channel's count
            struct.pack_into("<Q", raw, off + 9, 1 << 41)  # total message count
    crc = zlib.crc32(bytes(raw[s_start:foot_at + 25]))
    struct.pack_into("<I", raw, foot_at + 25, crc)
    c = read(put(tmp_path, bytes(raw)))
    assert len(c.columns["/weld"]["log_time_ns"]) == 400
    assert np.all(np.diff(c.columns["/weld"]["log_time_ns"]) > 0)


def test_bytes_after_the_closing_magic(tmp_path):
    p = put(tmp_path, fswlog_file() + b"junk")
    with pytest.raises(McapError, match="after the closing magic"):
        read(p)
