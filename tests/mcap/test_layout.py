"""fswlog.mcap.layout: the record dtype of one channel's messages."""

from __future__ import annotations

import numpy as np

from fswlog import schema
from fswlog.mcap.layout import MESSAGE_HEADER_SIZE, Layout, record_dtype

HEADER_FIELDS = ["op", "len", "ch", "seq", "lt", "pt"]


def test_message_header_size():
    assert MESSAGE_HEADER_SIZE == 31
    assert record_dtype([]).itemsize == MESSAGE_HEADER_SIZE
    assert record_dtype([]).names == tuple(HEADER_FIELDS)


def test_dtype_of_a_channel_with_a_double_and_a_packed_field():
    lay = Layout(["time_s", "values"], [1, 2], ["f8", "p3"])
    assert lay.dtype.names == (*HEADER_FIELDS, "tag0", "v0", "tag1", "n1", "v1")
    assert lay.tags == [b"\x09", b"\x12"]  # (1 << 3) | I64, (2 << 3) | LEN
    assert lay.lens == [b"", b"\x18"]  # 24 bytes of doubles
    assert lay.dtype["v0"] == np.dtype("<f8")
    assert lay.dtype["v1"].shape == (3,) and lay.dtype["v1"].base == np.dtype("<f8")
    # packed: header, key + double, key + length + 3 doubles
    assert lay.dtype.itemsize == 31 + (1 + 8) + (1 + 1 + 24)
    fields = lay.dtype.fields
    assert fields is not None and fields["v1"][1] == 31 + 9 + 2


def test_empty_packed_field_has_a_length_and_no_values():
    lay = Layout(["values"], [2], ["p0"])
    assert lay.lens == [b"\x00"]
    assert "v0" not in (lay.dtype.names or ()) and lay.dtype.itemsize == 31 + 1 + 1


def test_a_two_byte_field_key():
    lay = Layout(["x"], [16], ["f8"])
    assert lay.tags == [b"\x81\x01"]
    assert lay.dtype.itemsize == 31 + 2 + 8


def test_a_filled_record_is_the_protobuf_message():
    names = ["time_s", "spindle_torque_nm", "axial_force_n"]
    numbers = schema.field_numbers(schema.WELD)
    lay = Layout(names, [numbers[n] for n in names], ["f8"] * 3)
    rec = np.zeros(1, dtype=lay.dtype)
    for i, tag in enumerate(lay.tags):
        rec[f"tag{i}"] = np.void(tag)
    rec["v0"], rec["v1"], rec["v2"] = 1.5, -110.25, 8300.0
    msg = schema.message_class(schema.WELD).FromString(rec.tobytes()[MESSAGE_HEADER_SIZE:])
    assert (msg.time_s, msg.spindle_torque_nm, msg.axial_force_n) == (1.5, -110.25, 8300.0)
    assert not msg.HasField("spindle_speed_rpm")
