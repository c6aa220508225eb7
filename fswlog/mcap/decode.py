"""Decoding the messages of fswlog's channels into numpy columns.

A decompressed chunk is decoded into :data:`Item` s — a block of columns for each run of
fixed-layout messages (strided views of the chunk buffer, no per-message Python), a
single message for the protobuf library, or a message of an unknown channel — which
the reader applies in file order (:func:`apply_items`); decoding can run on a worker
thread, applying cannot.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import McapError
from ..schema import EXTRA, EXTRA_TEXT, REPLAY, WELD, field_numbers, message_class
from .layout import MESSAGE_HEADER_SIZE, Layout
from .records import Opcode
from .wire import fixed_fields, wire_types

#: The schemas whose channels are decoded into columns.
FSWLOG_SCHEMAS = (WELD, REPLAY, EXTRA, EXTRA_TEXT)

#: Columns of one channel: field name → values (``log_time_ns`` included).
Block = dict[str, np.ndarray]


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """One channel of an MCAP file, with its schema's name and encoding."""

    id: int
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    metadata: dict[str, str]
    schema_id: int = 0


class ChannelDecoder:
    """Decodes the messages of one channel with an fswlog schema into float64 columns:
    a run of fixed-layout messages at once, any other message with the protobuf library."""

    def __init__(self, info: ChannelInfo) -> None:
        self.info = info
        self.numbers = field_numbers(info.schema_name)
        self.by_number = {v: k for k, v in self.numbers.items()}
        #: wire type per field number: 1 for a double, 2 for packed / repeated values
        self.expected_wt = {num: (2 if name == "values" else 1)
                            for name, num in self.numbers.items()}
        self.text = info.schema_name == EXTRA_TEXT
        self.known = info.schema_name in FSWLOG_SCHEMAS
        self.blocks: list[dict[str, np.ndarray]] = []
        #: streaming: called with each block (text: each message) instead of keeping it
        self.sink: Callable[[str, Block], None] | None = None
        self.text_sink: Callable[[str, int, list[str]], None] | None = None
        self.drop: frozenset[str] | set[str] = frozenset()  # fields not to decode
        #: the only fields to decode (``log_time_ns`` always is); None: every field
        self.keep: frozenset[str] | set[str] | None = None
        self.capacity = 0  # message count from the summary: preallocate the columns
        self.arrays: dict[str, np.ndarray] | None = None
        self.filled = 0
        self.text_rows: list[list[str]] = []
        self.text_times: list[int] = []

    def check_wire_types(self, payload: bytes, log_time: int | None = None) -> None:
        """A field of the schema encoded with another wire type is not silently dropped
        (as the protobuf library would): McapError naming the field."""
        for num, wt in wire_types(payload):
            want = self.expected_wt.get(num)
            if want is not None and wt != want:
                at = "" if log_time is None else f" (message at log time {log_time / 1e9:.9g} s)"
                kind = {0: "a varint", 1: "a double", 2: "a length-delimited field",
                        5: "a 32-bit value"}.get(wt, f"wire type {wt}")
                raise McapError(
                    f"channel {self.info.topic!r}: field {self.by_number[num]!r} (field "
                    f"{num}) is encoded as {kind}, but schema {self.info.schema_name} says "
                    f"{'double' if want == 1 else 'repeated (length-delimited)'}{at}")

    def layout_for(self, payload: bytes) -> Layout | None:
        """The fixed layout of *payload*, or None when it has other than doubles."""
        parsed = fixed_fields(payload)
        if parsed is None:
            return None
        for num, wt, _cnt in parsed:
            want = self.expected_wt.get(num)
            if want is not None and wt != want:
                self.check_wire_types(payload)
        kinds = ["f8" if wt == 1 else f"p{cnt}" for _num, wt, cnt in parsed]
        names = [self.by_number.get(num, f"field_{num}") for num, _wt, _c in parsed]
        return Layout(names, [p[0] for p in parsed], kinds)

    def add_slow(self, log_time: int, payload: bytes) -> None:
        """Decode one message with the protobuf library."""
        cls = message_class(self.info.schema_name)
        try:
            msg = cls.FromString(payload)
        except Exception as err:  # noqa: BLE001 - protobuf raises DecodeError subclasses
            raise McapError(f"channel {self.info.topic!r}: undecodable message at log time "
                            f"{log_time / 1e9:.9g} s ({err})") from err
        self.check_wire_types(payload, log_time)
        if self.text:
            if self.text_sink is not None:
                self.text_sink(self.info.topic, log_time, list(msg.values))
                return
            self.text_times.append(log_time)
            self.text_rows.append(list(msg.values))
            return
        row: dict[str, np.ndarray] = {"log_time_ns": np.array([log_time], dtype=np.uint64)}
        for name in self.numbers:
            if not self.wanted(name):
                continue
            if name == "values":
                row[name] = np.array([list(msg.values)], dtype=np.float64)
            elif msg.HasField(name):
                row[name] = np.array([getattr(msg, name)], dtype=np.float64)
        self.add_block(row)

    def add_block(self, block: dict[str, np.ndarray]) -> None:
        """Hand a block to the sink, or keep it (a copy, unless it owns its data)."""
        if self.sink is not None:
            self.sink(self.info.topic, block)
            return
        if self.capacity and self._fill(block):
            return
        self.blocks.append({k: np.array(v, copy=True) if not v.flags.owndata else v
                            for k, v in block.items()})

    def _fill(self, block: dict[str, np.ndarray]) -> bool:
        """Copy a block into the preallocated columns (one copy from the chunk buffer);
        False if it does not fit (other fields, more messages than the summary said)."""
        n = len(block["log_time_ns"])
        if self.arrays is None:
            if self.blocks:
                return False
            self.arrays = {k: np.empty((self.capacity,) + v.shape[1:], dtype=v.dtype)
                           for k, v in block.items()}
        arrs = self.arrays
        if (block.keys() != arrs.keys() or self.filled + n > self.capacity
                or any(v.shape[1:] != arrs[k].shape[1:] for k, v in block.items())):
            self._spill()
            return False
        for k, v in block.items():
            arrs[k][self.filled:self.filled + n] = v
        self.filled += n
        return True

    def _spill(self) -> None:
        """Leave preallocation: what was filled becomes an ordinary block."""
        if self.arrays is not None and self.filled:
            self.blocks.append({k: v[:self.filled] for k, v in self.arrays.items()})
        self.arrays = None
        self.capacity = 0

    def wanted(self, name: str) -> bool:
        """True if field *name* is decoded (not dropped, and kept if a selection is set)."""
        return name not in self.drop and (self.keep is None or name in self.keep)

    def make_block(self, rec: np.ndarray, layout: Layout) -> dict[str, np.ndarray]:
        """One run of fixed-layout records as float64 columns (thread-safe). The columns
        are strided views into the chunk buffer; whoever keeps them copies them."""
        block: dict[str, np.ndarray] = {"log_time_ns": rec["lt"]}
        for i, name in enumerate(layout.names):
            if not self.wanted(name):
                continue
            if layout.kinds[i] == "f8":
                block[name] = rec[f"v{i}"]
            elif int(layout.kinds[i][1:]):
                block[name] = rec[f"v{i}"]
            else:
                block[name] = np.zeros((len(rec), 0), dtype=np.float64)
        return block

    def result(self) -> dict[str, np.ndarray]:
        """Every decoded column, sorted by log time."""
        if self.arrays is not None:
            filled = {k: (v if self.filled == self.capacity else v[:self.filled])
                      for k, v in self.arrays.items()}
            filled["log_time_ns"] = filled["log_time_ns"].astype(np.uint64, copy=False)
            return _by_log_time(filled)
        if not self.blocks:
            return {}
        names: list[str] = []
        for b in self.blocks:
            for k in b:
                if k not in names:
                    names.append(k)
        out: dict[str, np.ndarray] = {}
        lengths = [len(b["log_time_ns"]) for b in self.blocks]
        for k in names:
            parts = []
            for b, n in zip(self.blocks, lengths, strict=False):
                if k in b:
                    parts.append(b[k])
                else:  # a field absent from some messages: NaN there
                    shape = (n,) if k != "values" else (n, 0)
                    parts.append(np.full(shape, np.nan))
            try:
                out[k] = np.concatenate(parts) if len(parts) > 1 else parts[0]
            except ValueError as err:
                raise McapError(f"channel {self.info.topic!r}: field {k!r} has a different "
                                f"number of values in different messages") from err
        return _by_log_time(out)


def _by_log_time(columns: Block) -> Block:
    """*columns* with their rows in log-time order (stable; as they are if sorted)."""
    lt = columns["log_time_ns"]
    if len(lt) > 1 and np.any(lt[1:] < lt[:-1]):
        order = np.argsort(lt, kind="stable")
        return {k: v[order] for k, v in columns.items()}
    return columns


@dataclass(frozen=True, slots=True)
class BlockItem:
    """A run of fixed-layout messages of one channel, decoded."""

    channel: int
    columns: Block


@dataclass(frozen=True, slots=True)
class SlowItem:
    """One message for the protobuf library."""

    channel: int
    log_time: int
    payload: bytes


@dataclass(frozen=True, slots=True)
class UnknownItem:
    """A message of a channel that is not decoded (unknown, or another tool's schema)."""

    channel: int


Item = BlockItem | SlowItem | UnknownItem


def decode_chunk_records(data: bytes, decoders: dict[int, ChannelDecoder],
                         skipped: frozenset[int] | set[int] = frozenset(),
                         on_definition: Callable[[int, bytes], bool] | None = None,
                         ) -> list[Item] | None:
    """Decode the records of one decompressed chunk into items to apply in file order.

    A Schema or Channel record inside the chunk goes to ``on_definition(opcode, body)``
    (False: stop decoding here). Without *on_definition* (on a worker thread) such a
    chunk is not decoded: None, the reader then decodes it in order.
    """
    items: list[Item] = []
    buf = np.frombuffer(data, dtype=np.uint8)
    n = len(data)
    pos = 0
    while pos < n:
        if pos + 9 > n:
            raise McapError(f"chunk record truncated at chunk byte {pos}")
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        rec_size = 9 + length
        if pos + rec_size > n:
            raise McapError(f"chunk record at chunk byte {pos} runs past the chunk end")
        if op != Opcode.MESSAGE:
            if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                if on_definition is None:
                    return None
                if not on_definition(op, data[pos + 9: pos + rec_size]):
                    return items
            pos += rec_size
            continue
        (ch,) = struct.unpack_from("<H", data, pos + 9)
        dec = decoders.get(ch)
        if dec is None or not dec.known:
            if dec is None and ch not in skipped:
                items.append(UnknownItem(ch))
            pos += rec_size
            continue
        payload = data[pos + MESSAGE_HEADER_SIZE: pos + rec_size]
        layout = None if dec.text else dec.layout_for(payload)
        if layout is None or layout.dtype.itemsize != rec_size:
            (lt,) = struct.unpack_from("<Q", data, pos + 15)
            items.append(SlowItem(ch, lt, payload))
            pos += rec_size
            continue
        count = (n - pos) // rec_size
        view = np.ndarray((count,), dtype=layout.dtype, buffer=buf, offset=pos)
        ok = (view["op"] == Opcode.MESSAGE) & (view["len"] == length) & (view["ch"] == ch)
        for i, tag in enumerate(layout.tags):
            ok &= view[f"tag{i}"] == np.void(tag)
            if layout.kinds[i] != "f8":
                ok &= view[f"n{i}"] == np.void(layout.lens[i])
        run = count if ok.all() else int(np.argmin(ok))
        run = max(run, 1)
        items.append(BlockItem(ch, dec.make_block(view[:run], layout)))
        pos += run * rec_size
    return items


def apply_items(items: list[Item], decoders: dict[int, ChannelDecoder],
                unknown: dict[int, int], stopped: Callable[[], bool]) -> None:
    """Hand decoded items to their channels' decoders, in order, until *stopped*."""
    for item in items:
        if stopped():
            return
        if isinstance(item, BlockItem):
            decoders[item.channel].add_block(item.columns)
        elif isinstance(item, SlowItem):
            decoders[item.channel].add_slow(item.log_time, item.payload)
        else:
            unknown[item.channel] = unknown.get(item.channel, 0) + 1
