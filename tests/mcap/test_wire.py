"""Tests of fswlog.mcap.wire: the varint codec and the payload walkers agree with the
protobuf library's encoding."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fswlog import schema
from fswlog.mcap.wire import (
    WireType,
    decode_varint,
    encode_varint,
    field_key,
    fixed_fields,
    wire_types,
)


@given(st.integers(0, 2**64 - 1))
def test_varint_round_trip(v):
    raw = encode_varint(v)
    assert decode_varint(raw, 0) == (v, len(raw))
    assert decode_varint(b"\x00" + raw + b"\x7f", 1) == (v, 1 + len(raw))


@pytest.mark.parametrize("v, raw", [(0, b"\x00"), (1, b"\x01"), (127, b"\x7f"),
                                    (128, b"\x80\x01"), (300, b"\xac\x02")])
def test_varint_known_bytes(v, raw):
    assert encode_varint(v) == raw


def test_varint_running_past_the_end():
    assert decode_varint(b"\x80\x80", 0) is None
    assert decode_varint(b"", 0) is None


def test_field_key():
    assert field_key(1, WireType.I64) == b"\x09"
    assert field_key(2, WireType.LEN) == b"\x12"
    assert field_key(16, WireType.I64) == b"\x81\x01"


def test_fixed_fields_of_protobuf_payloads():
    weld = schema.message_class(schema.WELD)
    extra = schema.message_class(schema.EXTRA)
    assert fixed_fields(weld(time_s=1.0, axial_force_n=2.0).SerializeToString()) == [
        (1, 1, 1), (5, 1, 1)]
    assert fixed_fields(extra(time_s=1.0, values=[1.0, 2.0, 3.0]).SerializeToString()) == [
        (1, 1, 1), (2, 2, 3)]
    assert fixed_fields(b"") == []


@pytest.mark.parametrize("payload", [b"\x08\x05",  # a varint field
                                     b"\x09\x00\x00",  # a double cut short
                                     b"\x12\x03abc",  # a length that is not 8·k
                                     b"\x80"])  # a key cut short
def test_fixed_fields_refuses_other_payloads(payload):
    assert fixed_fields(payload) is None


def test_wire_types_walks_every_kind():
    payload = (b"\x08\x05" + b"\x11" + b"\x00" * 8 + b"\x1a\x02ab" + b"\x25" + b"\x00" * 4)
    assert wire_types(payload) == [(1, 0), (2, 1), (3, 2), (4, 5)]
    assert wire_types(b"\x08") == [(1, 0)]  # a malformed tail: as far as it goes
