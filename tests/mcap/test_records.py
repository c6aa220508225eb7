"""Tests of fswlog.mcap.records: the record walker and record parsing."""

from __future__ import annotations

import io
import struct

import pytest
from mcap.records import Metadata

from fswlog.errors import McapError
from fswlog.mcap import MAGIC, Opcode, iter_buffer_records, iter_records, parse
from tests.mcap.samples import write_sample


def sample_bytes() -> bytes:
    buf = io.BytesIO()
    write_sample(buf)
    return buf.getvalue()


def walk(raw: bytes):
    f = io.BytesIO(raw)
    f.seek(len(MAGIC))
    walker = iter_records(f, len(raw))
    return list(walker), walker


def test_walks_a_whole_file_to_the_closing_magic():
    raw = sample_bytes()
    recs, walker = walk(raw)
    assert recs[0].opcode == Opcode.HEADER and recs[0].offset == 8
    assert recs[-1].opcode == Opcode.FOOTER
    assert walker.tail == MAGIC and not walker.cut and walker.pos == len(raw) - 8
    for a, b in zip(recs, recs[1:], strict=False):
        assert a.end == b.offset
        assert raw[a.offset] == a.opcode
        assert a.header == raw[a.offset:a.offset + 9]
    assert [r.opcode for r in recs].count(Opcode.CHUNK) == 4
    assert recs[1].where == f"record at byte {recs[1].offset}"


def test_stops_at_a_record_that_runs_past_the_end():
    raw = sample_bytes()
    recs, _ = walk(raw)
    chunk = next(r for r in recs if r.opcode == Opcode.CHUNK)
    cut, walker = walk(raw[:chunk.end - 1])
    assert cut == [r for r in recs if r.offset < chunk.offset]
    assert walker.cut and walker.pos == chunk.offset


def test_stops_at_a_partial_header():
    raw = sample_bytes()
    recs, _ = walk(raw)
    cut, walker = walk(raw[:recs[2].offset + 4])
    assert len(cut) == 2 and not walker.cut
    assert walker.pos == recs[2].offset and len(walker.tail) == 4


def test_buffer_records():
    data = (bytes([Opcode.METADATA]) + struct.pack("<Q", 3) + b"abc"
            + bytes([Opcode.MESSAGE]) + struct.pack("<Q", 0) + b"\x05")
    assert list(iter_buffer_records(data)) == [(Opcode.METADATA, 9, 3), (Opcode.MESSAGE, 21, 0)]


def test_parse_a_record_body():
    body = (struct.pack("<I", 1) + b"m" + struct.pack("<I", 10) + struct.pack("<I", 1) + b"k"
            + struct.pack("<I", 1) + b"v")
    assert parse(Metadata, body) == Metadata(name="m", metadata={"k": "v"})
    with pytest.raises(McapError, match="record shorter than its fields"):
        parse(Metadata, body[:-1])
