"""Protobuf wire format: the few pieces fswlog's fixed-layout messages need.

One varint encoder and one varint decoder; the walkers below classify a payload's
fields without the protobuf library (which decodes the odd messages, see
:mod:`fswlog.mcap.decode`).
"""

from __future__ import annotations

from enum import IntEnum


class WireType(IntEnum):
    """Protobuf wire types."""

    VARINT = 0
    I64 = 1  # a double
    LEN = 2  # length-delimited: packed repeated values, strings
    I32 = 5


def encode_varint(value: int) -> bytes:
    """*value* (≥ 0) as a base-128 varint."""
    out = bytearray()
    while True:
        b = value & 0x7F
        value >>= 7
        if value:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def field_key(number: int, wire_type: int) -> bytes:
    """The key (tag) that starts a field: ``(number << 3) | wire_type`` as a varint."""
    return encode_varint((number << 3) | wire_type)


def decode_varint(buf: bytes, i: int) -> tuple[int, int] | None:
    """The varint starting at ``buf[i]``: ``(value, index after it)``, or None when it
    runs past the end of *buf*."""
    v, shift, n = 0, 0, len(buf)
    while i < n:
        b = buf[i]
        i += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return v, i
    return None


def fixed_fields(payload: bytes) -> list[tuple[int, int, int]] | None:
    """The fields of one payload as ``(field number, wire type, number of doubles)``, or
    None if it holds anything but doubles and packed doubles (or is malformed)."""
    out = []
    i, n = 0, len(payload)
    while i < n:
        key = decode_varint(payload, i)
        if key is None:
            return None
        v, i = key
        num, wt = v >> 3, v & 7
        if wt == WireType.I64:
            i += 8
            out.append((num, 1, 1))
        elif wt == WireType.LEN:
            ln = decode_varint(payload, i)
            if ln is None:
                return None
            length, i = ln
            if length % 8:
                return None
            i += length
            out.append((num, 2, length // 8))
        else:
            return None
    if i != n:
        return None
    return out


def wire_types(payload: bytes) -> list[tuple[int, int]]:
    """``(field number, wire type)`` of every field of a payload, as far as it can be
    walked (a malformed tail is left to the protobuf library's error)."""
    out: list[tuple[int, int]] = []
    i, n = 0, len(payload)
    while i < n:
        key = decode_varint(payload, i)
        if key is None:
            break
        v, i = key
        num, wt = v >> 3, v & 7
        out.append((num, wt))
        if wt == WireType.VARINT:
            value = decode_varint(payload, i)
            if value is None:
                break
            i = value[1]
        elif wt == WireType.I64:
            i += 8
        elif wt == WireType.LEN:
            ln = decode_varint(payload, i)
            if ln is None:
                break
            i = ln[1] + ln[0]
        elif wt == WireType.I32:
            i += 4
        else:
            break
    return out
