"""fswlog.mcap.chunks: chunk headers, bounded decompression with the CRC check, and the
message index of a decompressed chunk."""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import pytest
import zstandard

from fswlog import limits, schema
from fswlog.errors import McapError
from fswlog.mcap import Writer
from fswlog.mcap.chunks import (
    ChunkHeader,
    chunk_data,
    decompress,
    message_counts,
    message_index,
)
from fswlog.mcap.layout import MESSAGE_HEADER_SIZE
from tests.conformance.builders import record_offsets
from tests.mcap.samples import FDS

CHUNK = 0x06


def one_chunk_file(compression: str, n: int = 50) -> tuple[bytes, np.ndarray, np.ndarray]:
    """A file with one /weld chunk of *n* messages: its bytes, log times and torques."""
    lt = np.arange(n, dtype=np.uint64) * 1_000_000 + 7
    torque = np.linspace(100.0, 120.0, n)
    buf = io.BytesIO()
    w = Writer(buf, compression=compression)
    ch = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
    w.write_columns(ch, lt, [("time_s", 1, lt / 1e9), ("spindle_torque_nm", 2, torque)])
    w.finish()
    return buf.getvalue(), lt, torque


def chunk_bodies(raw: bytes) -> list[bytes]:
    return [raw[o + 9: o + 9 + n] for o, op, n in record_offsets(raw) if op == CHUNK]


@pytest.mark.parametrize("compression", ["zstd", ""])
def test_round_trip_through_the_writer(compression):
    raw, lt, torque = one_chunk_file(compression)
    (body,) = chunk_bodies(raw)
    head, data = chunk_data(body, "chunk at byte 1", len(raw))
    assert head.compression == compression
    assert (head.start_time_ns, head.end_time_ns) == (int(lt[0]), int(lt[-1]))
    assert head.uncompressed_size == len(data) and head.uncompressed_crc == zlib.crc32(data)
    assert head.records_offset + head.compressed_size == len(body)
    index = message_index(data)
    assert list(index) == [1]
    times, offsets = index[1]
    assert np.array_equal(times, lt)
    size = len(data) // len(lt)
    assert np.array_equal(offsets, np.arange(len(lt)) * size)
    # the offsets point at the messages: the torque is the last double of each
    got = [struct.unpack_from("<d", data, int(o) + size - 8)[0] for o in offsets]
    assert got == torque.tolist()
    assert size > MESSAGE_HEADER_SIZE


def test_a_flipped_byte_fails_the_crc():
    raw, _lt, _t = one_chunk_file("")
    (body,) = chunk_bodies(raw)
    head = ChunkHeader.parse(body)
    bad = bytearray(body)
    bad[head.records_offset + 100] ^= 0x01
    with pytest.raises(McapError, match="chunk CRC mismatch") as e:
        chunk_data(bytes(bad), "chunk at byte 42", len(raw))
    assert e.value.where == "chunk at byte 42"


def test_records_past_the_chunk_end():
    raw, _lt, _t = one_chunk_file("zstd")
    (body,) = chunk_bodies(raw)
    with pytest.raises(McapError, match="run past the end of the chunk record"):
        chunk_data(body[:-1], "here", len(raw))


def test_message_index_of_mixed_sizes_and_channels():
    def message(ch: int, lt: int, payload: bytes) -> bytes:
        rest = struct.pack("<HIQQ", ch, 0, lt, lt) + payload
        return struct.pack("<BQ", 0x05, len(rest)) + rest

    other = struct.pack("<BQ", 0x03, 4) + b"abcd"  # not a message: skipped
    recs = [message(1, 10, b"x" * 8), message(1, 20, b"y" * 8), message(2, 30, b"z"),
            other, message(1, 40, b"w" * 3)]
    data = b"".join(recs)
    index = message_index(data)
    starts = np.cumsum([0] + [len(r) for r in recs])[:-1]
    assert index[1][0].tolist() == [10, 20, 40]
    assert index[1][1].tolist() == [starts[0], starts[1], starts[4]]
    assert index[2][0].tolist() == [30] and index[2][1].tolist() == [starts[2]]
    assert message_index(b"") == {}
    # the counts walk the same records without building the index
    assert message_counts(data) == {1: 3, 2: 1}
    assert message_counts(b"") == {} and message_counts(other) == {}


# --- decompress: the cap and the declared size ----------------------------------------


def test_a_declared_size_over_the_cap_is_refused_before_decompressing(monkeypatch):
    monkeypatch.setattr(limits, "physical_memory", lambda: 64 << 30)
    cap = limits.decompression_limit(1000)
    assert cap == limits.MIN_DECOMPRESSED_BYTES
    with pytest.raises(McapError, match="decompression bomb") as e:
        decompress("zstd", b"not even zstd", cap + 1, "chunk at byte 8", 1000)
    assert f"({cap})" in e.value.message
    # the cap itself is allowed (then the data are checked)
    with pytest.raises(McapError, match="cannot decompress zstd chunk"):
        decompress("zstd", b"not even zstd", cap, "chunk at byte 8", 1000)


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_decompress_stops_one_byte_past_the_declared_size(compression):
    import lz4.frame

    plain = bytes(100_000)
    raw = {"zstd": zstandard.ZstdCompressor().compress, "lz4": lz4.frame.compress,
           "": bytes}[compression](plain)
    assert decompress(compression, raw, len(plain), "w", len(raw)) == plain
    with pytest.raises(McapError, match="holds more than uncompressed bytes, not the 10 "):
        decompress(compression, raw, 10, "w", len(raw))
    with pytest.raises(McapError, match=f"holds {len(plain)} uncompressed bytes, not the "
                                        f"{len(plain) + 1} it declares"):
        decompress(compression, raw, len(plain) + 1, "w", len(raw))


def test_unsupported_compression():
    with pytest.raises(McapError, match="unsupported chunk compression 'brotli'"):
        decompress("brotli", b"", 0, "w", 100)
