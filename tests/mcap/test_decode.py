"""fswlog.mcap.decode: a run of fixed-layout messages decoded as columns gives the same
numbers as the protobuf library, message by message."""

from __future__ import annotations

import io
import struct

import numpy as np
import pytest

from fswlog import schema
from fswlog.errors import McapError
from fswlog.mcap import Writer
from fswlog.mcap.chunks import chunk_data, message_index
from fswlog.mcap.decode import (
    BlockItem,
    ChannelDecoder,
    ChannelInfo,
    Item,
    SlowItem,
    UnknownItem,
    apply_items,
    decode_chunk_records,
)
from fswlog.mcap.layout import MESSAGE_HEADER_SIZE
from tests.conformance.builders import record_offsets
from tests.mcap.samples import FDS, SPECIALS, assert_bit_identical

N = 40


def info(schema_name: str, ch: int = 1, topic: str = "/weld") -> ChannelInfo:
    return ChannelInfo(ch, topic, schema_name, "protobuf", "protobuf", {})


def weld_chunk(values: np.ndarray | None = None) -> bytes:
    """The decompressed records of a one-chunk /weld file (channel 1)."""
    lt = np.arange(N, dtype=np.uint64) * 1_000_000
    torque = np.linspace(90.0, 130.0, N) if values is None else values
    buf = io.BytesIO()
    w = Writer(buf)
    ch = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
    assert ch == 1
    w.write_columns(ch, lt, [("time_s", 1, lt / 1e9), ("spindle_torque_nm", 2, torque),
                             ("axial_force_n", 5, -torque)])
    w.finish()
    raw = buf.getvalue()
    (o, _op, n), = [r for r in record_offsets(raw) if r[1] == 0x06]
    return chunk_data(raw[o + 9: o + 9 + n], "chunk", len(raw))[1]


def slow_decode(data: bytes, dec: ChannelDecoder) -> dict[str, np.ndarray]:
    """Every message of *data* through the protobuf library."""
    for ch, (times, offsets) in message_index(data).items():
        assert ch == dec.info.id
        for lt, off in zip(times.tolist(), offsets.tolist(), strict=True):
            (length,) = struct.unpack_from("<Q", data, off + 1)
            dec.add_slow(lt, data[off + MESSAGE_HEADER_SIZE: off + 9 + length])
    return dec.result()


def fast_decode(data: bytes, dec: ChannelDecoder) -> tuple[list, dict[str, np.ndarray]]:
    items = decode_chunk_records(data, {dec.info.id: dec})
    assert items is not None
    apply_items(items, {dec.info.id: dec}, {}, lambda: False)
    return items, dec.result()


@pytest.mark.parametrize("values", [None, np.resize(np.array(SPECIALS), N)])
def test_a_column_run_equals_the_protobuf_fallback(values):
    data = weld_chunk(values)
    items, fast = fast_decode(data, ChannelDecoder(info(schema.WELD)))
    assert len(items) == 1 and isinstance(items[0], BlockItem)  # one run, no Python loop
    slow = slow_decode(data, ChannelDecoder(info(schema.WELD)))
    assert list(fast) == list(slow) == ["log_time_ns", "time_s", "spindle_torque_nm",
                                        "axial_force_n"]
    assert fast["log_time_ns"].dtype == slow["log_time_ns"].dtype == np.uint64
    assert np.array_equal(fast["log_time_ns"], slow["log_time_ns"])
    for k in ("time_s", "spindle_torque_nm", "axial_force_n"):
        assert_bit_identical(fast[k], slow[k])
    want = np.linspace(90.0, 130.0, N) if values is None else values
    assert_bit_identical(fast["spindle_torque_nm"], want)


def message(ch: int, lt: int, payload: bytes) -> bytes:
    """One Message record."""
    rest = struct.pack("<HIQQ", ch, 0, lt, lt) + payload
    return struct.pack("<BQ", 0x05, len(rest)) + rest


def test_another_layout_starts_another_run():
    data = bytearray(weld_chunk())
    # the last message gets another field number (axial_force_set_n, 6): same size,
    # another layout
    times, offsets = message_index(bytes(data))[1]
    key_at = len(data) - 9  # the key of the last double of the last message
    assert data[key_at] == (5 << 3) | 1
    data[key_at] = (6 << 3) | 1
    items = decode_chunk_records(bytes(data), {1: ChannelDecoder(info(schema.WELD))})
    assert items is not None
    assert [type(i) for i in items] == [BlockItem, BlockItem]
    assert [len(i.columns["log_time_ns"]) for i in items if isinstance(i, BlockItem)] == \
        [N - 1, 1]
    dec = ChannelDecoder(info(schema.WELD))
    apply_items(items, {1: dec}, {}, lambda: False)
    out = dec.result()
    assert np.isnan(out["axial_force_n"][-1]) and out["axial_force_set_n"][-1] == -130.0
    assert np.isnan(out["axial_force_set_n"][:-1]).all()


def test_a_message_with_other_than_doubles_goes_to_the_protobuf_library():
    payload = b"\x09" + struct.pack("<d", 9.5) + bytes([(15 << 3) | 0, 7])  # + field 15, a varint
    data = weld_chunk() + message(1, 10**9, payload)
    items = decode_chunk_records(data, {1: ChannelDecoder(info(schema.WELD))})
    assert items is not None
    assert [type(i) for i in items] == [BlockItem, SlowItem]
    assert items[1] == SlowItem(1, 10**9, payload)
    dec = ChannelDecoder(info(schema.WELD))
    apply_items(items, {1: dec}, {}, lambda: False)
    out = dec.result()
    assert out["time_s"][-1] == 9.5 and np.isnan(out["spindle_torque_nm"][-1])
    assert len(out["log_time_ns"]) == N + 1


def test_unknown_and_skipped_channels():
    data = weld_chunk()
    items = decode_chunk_records(data, {})
    assert items == [UnknownItem(1)] * N
    unknown: dict[int, int] = {}
    apply_items(items, {}, unknown, lambda: False)
    assert unknown == {1: N}
    assert decode_chunk_records(data, {}, skipped={1}) == []


def test_apply_items_stops_when_told():
    dec = ChannelDecoder(info(schema.WELD))
    items: list[Item] = [SlowItem(1, 5, b"\x09" + struct.pack("<d", 1.0))] * 3
    calls = iter([False, True])
    apply_items(items, {1: dec}, {}, lambda: next(calls))
    assert dec.result()["time_s"].tolist() == [1.0]


def test_a_field_with_another_wire_type_is_an_error():
    dec = ChannelDecoder(info(schema.WELD))
    varint = bytes([(2 << 3) | 0, 7])  # spindle_torque_nm as a varint
    with pytest.raises(McapError, match=r"field 'spindle_torque_nm' \(field 2\) is encoded "
                                        r"as a varint, but schema .* says double"):
        dec.add_slow(1_000_000_000, varint)


def test_undecodable_message_names_the_channel_and_time():
    dec = ChannelDecoder(info(schema.WELD, topic="/w"))
    with pytest.raises(McapError, match=r"channel '/w': undecodable message at log time 2 s"):
        dec.add_slow(2_000_000_000, b"\x0a\xff")


def test_rows_are_sorted_by_log_time():
    dec = ChannelDecoder(info(schema.WELD))
    for lt, v in [(30, 3.0), (10, 1.0), (20, 2.0)]:
        dec.add_slow(lt, b"\x09" + struct.pack("<d", v))
    out = dec.result()
    assert out["log_time_ns"].tolist() == [10, 20, 30] and out["time_s"].tolist() == [1, 2, 3]


def test_text_channel_keeps_its_rows():
    dec = ChannelDecoder(info(schema.EXTRA_TEXT, topic="/text"))
    msg = schema.message_class(schema.EXTRA_TEXT)(time_s=1.0, values=["ok", "°C"])
    dec.add_slow(5, msg.SerializeToString())
    assert dec.text_times == [5] and dec.text_rows == [["ok", "°C"]]
