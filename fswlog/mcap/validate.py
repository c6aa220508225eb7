"""A strict MCAP validator, written from the MCAP specification (format version 0,
https://mcap.dev/spec), independent of the reader and the ``mcap`` library.

:func:`validate` walks every record and checks what a strict reader relies on:

- the magic at both ends, the Header first, one Data End, the Footer last and nothing
  after the closing magic; every record body holds its fields;
- every CRC the file carries: chunks, attachments, the data section, the summary;
- chunks: a known compression, the declared uncompressed size, only Schema, Channel and
  Message records inside, message start/end times equal to their messages' range;
- definitions: schema id 0 reserved, a Channel's schema (id 0: none) and a Message's
  channel defined before use, a redefined id identical to the first definition;
- message indexes: after the chunk they index, every entry a message of that channel
  at that offset and log time, all of them;
- the summary: its schemas and channels identical to the data section's (and a listed
  channel's schema listed too), chunk / attachment / metadata indexes matching the
  records they point to (all of them, when present), statistics equal to the counts,
  summary offsets spanning groups of their opcode, the footer's offsets.

The first problem is raised as :class:`~fswlog.errors.McapError` naming its byte offset.
"""

from __future__ import annotations

import mmap
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field

from ..errors import McapError
from .chunks import ChunkHeader, decompress
from .records import MAGIC, RECORD_HEADER_SIZE, Opcode

__all__ = ["validate"]

_DATA_OPS = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK,
             Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT, Opcode.METADATA}
_SUMMARY_OPS = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX,
                Opcode.METADATA_INDEX, Opcode.STATISTICS, Opcode.SUMMARY_OFFSET}
_CHUNK_OPS = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE}
_FOOTER_SIZE = RECORD_HEADER_SIZE + 20


class _Fields:
    """Little-endian fields of one record body, read in order (spec: "Serialization")."""

    __slots__ = ("b", "i", "where")

    def __init__(self, body: bytes, where: str) -> None:
        self.b, self.i, self.where = body, 0, where

    def take(self, n: int) -> bytes:
        if n < 0 or self.i + n > len(self.b):
            raise McapError("record body shorter than its fields: the file is corrupt",
                            where=self.where)
        out = self.b[self.i:self.i + n]
        self.i += n
        return out

    def u8(self) -> int:
        return self.take(1)[0]

    def u16(self) -> int:
        return int(struct.unpack("<H", self.take(2))[0])

    def u32(self) -> int:
        return int(struct.unpack("<I", self.take(4))[0])

    def u64(self) -> int:
        return int(struct.unpack("<Q", self.take(8))[0])

    def string(self) -> str:
        raw = self.take(self.u32())
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise McapError("a string field is not UTF-8: the file is corrupt",
                            where=self.where) from None

    def bytes32(self) -> bytes:
        return self.take(self.u32())

    def str_map(self) -> tuple[tuple[str, str], ...]:
        n = self.u32()
        end = self.i + n
        out = []
        while self.i < end:
            out.append((self.string(), self.string()))
        if self.i != end:
            raise McapError("a map field overruns its length: the file is corrupt",
                            where=self.where)
        return tuple(out)


@dataclass
class _Chunk:
    offset: int
    length: int  # the whole record
    head: ChunkHeader
    messages: dict[int, dict[int, int]]  # channel -> offset in the records -> log time
    indexed: set[int] = field(default_factory=set)
    index_offsets: dict[int, int] = field(default_factory=dict)
    index_end: int = 0  # end of the message index records after the chunk


@dataclass
class _State:
    schemas: dict[int, bytes] = field(default_factory=dict)
    schema_of: dict[int, int] = field(default_factory=dict)  # channel -> schema id
    channels: dict[int, bytes] = field(default_factory=dict)
    chunks: dict[int, _Chunk] = field(default_factory=dict)
    attachments: dict[int, tuple[int, int, int, int, str, str]] = field(default_factory=dict)
    metadata: dict[int, tuple[int, str]] = field(default_factory=dict)
    channel_counts: dict[int, int] = field(default_factory=dict)
    t_min: int | None = None
    t_max: int | None = None
    last_chunk: _Chunk | None = None


def _records(data: bytes | mmap.mmap, start: int, stop: int, base: int = 0
             ) -> Iterator[tuple[int, int, bytes]]:
    """``(offset, opcode, body)`` of the records of ``data[start:stop]``, which must hold
    whole records (*base* is added to the offsets named in errors)."""
    pos = start
    while pos < stop:
        if stop - pos < RECORD_HEADER_SIZE:
            raise McapError("a record header is cut off: the file is corrupt",
                            where=f"byte {base + pos}")
        (n,) = struct.unpack_from("<Q", data, pos + 1)
        if n > stop - pos - RECORD_HEADER_SIZE:
            raise McapError(f"record length {n} runs past the end of its section "
                            f"(byte {base + stop}): the file is corrupt",
                            where=f"byte {base + pos}")
        yield pos, data[pos], data[pos + RECORD_HEADER_SIZE: pos + RECORD_HEADER_SIZE + n]
        pos += RECORD_HEADER_SIZE + n


def validate(path: str | os.PathLike[str]) -> None:
    """Check an MCAP file strictly against the specification.

    Raises
    ------
    McapError
        The first problem found, with its byte offset (``where``) and the file (``path``).
    """
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            if os.fstat(f.fileno()).st_size == 0:
                raise McapError("is empty (0 bytes), not an MCAP file", path=p)
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
                _validate(data)
    except OSError as err:
        raise McapError(f"cannot read: {err.strerror or err}", path=p) from err
    except McapError as err:
        raise McapError(err.message, path=p, where=err.where) from None


def _validate(data: mmap.mmap) -> None:
    size = len(data)
    if data[:8] != MAGIC:
        raise McapError("no MCAP magic bytes at the start", where="byte 0")
    if size < 8 + _FOOTER_SIZE + 8 or data[-8:] != MAGIC:
        raise McapError("no closing magic bytes: the file is cut short",
                        where=f"byte {size}")
    footer_at = size - 8 - _FOOTER_SIZE
    if data[footer_at] != Opcode.FOOTER or \
            struct.unpack_from("<Q", data, footer_at + 1)[0] != 20:
        raise McapError("no Footer record before the closing magic",
                        where=f"byte {footer_at}")
    st = _State()
    pos, data_end = 8, None
    first = True
    for off, op, body in _records(data, 8, footer_at):
        where = f"record at byte {off}"
        if first:
            if op != Opcode.HEADER:
                raise McapError("the first record is not a Header", where=where)
            fl = _Fields(body, where)
            fl.string()
            fl.string()
            first = False
            continue
        if data_end is None:
            if op == Opcode.DATA_END:
                if len(body) < 4:
                    raise McapError("Data End record too short", where=where)
                (crc,) = struct.unpack_from("<I", body, 0)
                if crc and zlib.crc32(data[:off]) != crc:
                    raise McapError("data section CRC mismatch: the file is corrupt",
                                    where=where)
                data_end = off + RECORD_HEADER_SIZE + len(body)
            elif op in _DATA_OPS:
                _data_record(st, data, off, op, body, where, size)
            else:
                raise McapError(f"opcode 0x{op:02x} is not allowed in the data section",
                                where=where)
        elif op in _SUMMARY_OPS:
            continue  # checked below, against the whole data section
        else:
            raise McapError(f"opcode 0x{op:02x} is not allowed in the summary section",
                            where=where)
        pos = off
    if first:
        raise McapError("no Header record", where="byte 8")
    if data_end is None:
        raise McapError("no Data End record", where=f"byte {pos}")
    _summary(st, data, data_end, footer_at)


def _data_record(st: _State, data: mmap.mmap, off: int, op: int, body: bytes, where: str,
                 size: int) -> None:
    if op == Opcode.SCHEMA or op == Opcode.CHANNEL:
        _definition(st, op, body, where)
    elif op == Opcode.MESSAGE:
        _message(st, body, where)
        st.last_chunk = None
    elif op == Opcode.CHUNK:
        st.last_chunk = _chunk(st, off, body, where, size)
    elif op == Opcode.MESSAGE_INDEX:
        _message_index(st, off, body, where)
    elif op == Opcode.ATTACHMENT:
        fl = _Fields(body, where)
        lt, ct, name, media = fl.u64(), fl.u64(), fl.string(), fl.string()
        n = fl.u64()
        fl.take(n)
        stored = fl.u32()
        if stored and zlib.crc32(body[:fl.i - 4]) != stored:
            raise McapError(f"attachment {name!r} CRC mismatch: the file is corrupt",
                            where=where)
        st.attachments[off] = (RECORD_HEADER_SIZE + len(body), lt, ct, n, name, media)
        st.last_chunk = None
    elif op == Opcode.METADATA:
        fl = _Fields(body, where)
        name = fl.string()
        fl.str_map()
        st.metadata[off] = (RECORD_HEADER_SIZE + len(body), name)
        st.last_chunk = None


def _definition(st: _State, op: int, body: bytes, where: str) -> tuple[int, bytes]:
    """Check a Schema or Channel record; returns its id and canonical content."""
    fl = _Fields(body, where)
    if op == Opcode.SCHEMA:
        sid = fl.u16()
        if sid == 0:
            raise McapError("schema id 0 is reserved (no schema)", where=where)
        fl.string()
        fl.string()
        fl.bytes32()
        content = body[:fl.i]
        if st.schemas.setdefault(sid, content) != content:
            raise McapError(f"schema {sid} is redefined with other content", where=where)
        return sid, content
    cid, sid = fl.u16(), fl.u16()
    fl.string()
    fl.string()
    fl.str_map()
    content = body[:fl.i]
    if sid != 0 and sid not in st.schemas:
        raise McapError(f"channel {cid} names schema {sid}, which is not defined before it",
                        where=where)
    if st.channels.setdefault(cid, content) != content:
        raise McapError(f"channel {cid} is redefined with other content", where=where)
    st.schema_of[cid] = sid
    return cid, content


def _message(st: _State, body: bytes, where: str) -> tuple[int, int]:
    fl = _Fields(body, where)
    cid, _seq, lt, _pt = fl.u16(), fl.u32(), fl.u64(), fl.u64()
    if cid not in st.channels:
        raise McapError(f"message on channel {cid}, which is not defined before it",
                        where=where)
    st.channel_counts[cid] = st.channel_counts.get(cid, 0) + 1
    st.t_min = lt if st.t_min is None else min(st.t_min, lt)
    st.t_max = lt if st.t_max is None else max(st.t_max, lt)
    return cid, lt


def _chunk(st: _State, off: int, body: bytes, where: str, size: int) -> _Chunk:
    try:
        head = ChunkHeader.parse(body)
    except (struct.error, UnicodeDecodeError):
        raise McapError("malformed chunk header: the file is corrupt", where=where) from None
    if head.records_offset + head.compressed_size > len(body):
        raise McapError("chunk records run past the chunk record", where=where)
    if head.compression not in ("", "zstd", "lz4"):
        raise McapError(f"unknown chunk compression {head.compression!r}", where=where)
    raw = body[head.records_offset: head.records_offset + head.compressed_size]
    recs = decompress(head.compression, raw, head.uncompressed_size, where, size)
    if head.uncompressed_crc and zlib.crc32(recs) != head.uncompressed_crc:
        raise McapError("chunk CRC mismatch: the file is corrupt", where=where)
    base = off + RECORD_HEADER_SIZE + head.records_offset
    msgs: dict[int, dict[int, int]] = {}
    times: list[int] = []
    for ioff, iop, ibody in _records(recs, 0, len(recs), base):
        iwhere = f"record at byte {ioff} of the chunk at byte {off}"
        if iop not in _CHUNK_OPS:
            raise McapError(f"opcode 0x{iop:02x} is not allowed inside a chunk",
                            where=iwhere)
        if iop == Opcode.MESSAGE:
            cid, lt = _message(st, ibody, iwhere)
            msgs.setdefault(cid, {})[ioff] = lt
            times.append(lt)
        else:
            _definition(st, iop, ibody, iwhere)
    if times and (head.start_time_ns != min(times) or head.end_time_ns != max(times)):
        raise McapError(f"chunk times {head.start_time_ns}..{head.end_time_ns} ns differ "
                        f"from its messages' {min(times)}..{max(times)} ns", where=where)
    ch = _Chunk(off, RECORD_HEADER_SIZE + len(body), head, msgs)
    ch.index_end = off + ch.length
    st.chunks[off] = ch
    return ch


def _message_index(st: _State, off: int, body: bytes, where: str) -> None:
    ch = st.last_chunk
    if ch is None:
        raise McapError("message index record not after a chunk", where=where)
    fl = _Fields(body, where)
    cid = fl.u16()
    n = fl.u32()
    if n % 16:
        raise McapError("message index entries are not 16-byte pairs", where=where)
    entries = [struct.unpack_from("<QQ", fl.take(16)) for _ in range(n // 16)]
    msgs = ch.messages.get(cid, {})
    if cid in ch.indexed:
        raise McapError(f"a second message index for channel {cid}", where=where)
    if len(entries) != len(msgs) or any(msgs.get(o) != t for t, o in entries):
        raise McapError(f"message index for channel {cid} does not match the messages of "
                        f"the chunk at byte {ch.offset}", where=where)
    ch.indexed.add(cid)
    ch.index_offsets[cid] = off
    ch.index_end = off + RECORD_HEADER_SIZE + len(body)


def _summary(st: _State, data: mmap.mmap, data_end: int, footer_at: int) -> None:
    fb = _Fields(data[footer_at + RECORD_HEADER_SIZE: footer_at + _FOOTER_SIZE],
                 f"record at byte {footer_at}")
    summary_start, offsets_start, crc = fb.u64(), fb.u64(), fb.u32()
    fwhere = f"Footer at byte {footer_at}"
    if crc and zlib.crc32(data[data_end: footer_at + RECORD_HEADER_SIZE + 16]) != crc:
        raise McapError("summary CRC mismatch: the file is corrupt", where=fwhere)
    has_summary = footer_at > data_end
    if summary_start != (data_end if has_summary else 0):
        raise McapError(f"summary_start {summary_start} does not point at the summary "
                        f"section (byte {data_end if has_summary else 0})", where=fwhere)
    summ = list(_records(data, data_end, footer_at))
    ops = [op for _o, op, _b in summ]
    if offsets_start:
        first = next((o for o, op, _b in summ if op == Opcode.SUMMARY_OFFSET), None)
        if first != offsets_start:
            raise McapError(f"summary_offset_start {offsets_start} does not point at the "
                            "first Summary Offset record", where=fwhere)
    elif Opcode.SUMMARY_OFFSET in ops:
        raise McapError("summary offsets present but summary_offset_start is 0",
                        where=fwhere)
    seen_schemas: set[int] = set()
    seen = {Opcode.CHUNK_INDEX: set(), Opcode.ATTACHMENT_INDEX: set(),
            Opcode.METADATA_INDEX: set()}  # type: dict[int, set[int]]
    starts = {o: op for o, op, _b in summ}
    for off, op, body in summ:
        where = f"record at byte {off}"
        fl = _Fields(body, where)
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            known = st.schemas if op == Opcode.SCHEMA else st.channels
            before = dict(known)
            ident, content = _definition(st, op, body, where)
            if ident not in before:
                raise McapError(f"summary lists {'schema' if op == Opcode.SCHEMA else 'channel'}"
                                f" {ident}, which the data section does not define",
                                where=where)
            if op == Opcode.SCHEMA:
                seen_schemas.add(ident)
            elif st.schema_of[ident] and st.schema_of[ident] not in seen_schemas:
                raise McapError(f"summary lists channel {ident} but not its schema "
                                f"{st.schema_of[ident]} before it", where=where)
        elif op == Opcode.CHUNK_INDEX:
            seen[op].add(_chunk_index(st, fl, where))
        elif op == Opcode.ATTACHMENT_INDEX:
            a_off, a_len, lt, ct, n = fl.u64(), fl.u64(), fl.u64(), fl.u64(), fl.u64()
            name, media = fl.string(), fl.string()
            if st.attachments.get(a_off) != (a_len, lt, ct, n, name, media):
                raise McapError(f"attachment index does not match an attachment at byte "
                                f"{a_off}", where=where)
            seen[op].add(a_off)
        elif op == Opcode.METADATA_INDEX:
            m_off, m_len, name = fl.u64(), fl.u64(), fl.string()
            if st.metadata.get(m_off) != (m_len, name):
                raise McapError(f"metadata index does not match a metadata record at byte "
                                f"{m_off}", where=where)
            seen[op].add(m_off)
        elif op == Opcode.STATISTICS:
            _statistics(st, fl, where)
        elif op == Opcode.SUMMARY_OFFSET:
            g_op, g_start, g_len = fl.u8(), fl.u64(), fl.u64()
            if g_start not in starts or g_start + g_len > footer_at or any(
                    starts[o] != g_op for o in starts if g_start <= o < g_start + g_len) \
                    or (g_start + g_len not in starts and g_start + g_len != footer_at):
                raise McapError(f"summary offset for opcode 0x{g_op:02x} does not span a "
                                "group of such records", where=where)
    for op, what, table in ((Opcode.CHUNK_INDEX, "chunk", st.chunks),
                            (Opcode.ATTACHMENT_INDEX, "attachment", st.attachments),
                            (Opcode.METADATA_INDEX, "metadata record", st.metadata)):
        missing = sorted(set(table) - seen[op])
        if seen[op] and missing:
            raise McapError(f"the summary indexes some but not the {what} at byte "
                            f"{missing[0]}", where=fwhere)


def _chunk_index(st: _State, fl: _Fields, where: str) -> int:
    t0, t1, c_off, c_len = fl.u64(), fl.u64(), fl.u64(), fl.u64()
    n_map = fl.u32()
    end = fl.i + n_map
    offsets: dict[int, int] = {}
    while fl.i < end:
        cid = fl.u16()
        offsets[cid] = fl.u64()
    idx_len, comp, csize, usize = fl.u64(), fl.string(), fl.u64(), fl.u64()
    ch = st.chunks.get(c_off)
    h = None if ch is None else ch.head
    if ch is None or h is None or (c_len, t0, t1, comp, csize, usize) != (
            ch.length, h.start_time_ns, h.end_time_ns, h.compression, h.compressed_size,
            h.uncompressed_size):
        raise McapError(f"chunk index does not match a chunk at byte {c_off}", where=where)
    if offsets != ch.index_offsets or idx_len != ch.index_end - (ch.offset + ch.length):
        raise McapError(f"chunk index of the chunk at byte {c_off} does not match its "
                        "message index records", where=where)
    return c_off


def _statistics(st: _State, fl: _Fields, where: str) -> None:
    n_msg, n_sch, n_ch = fl.u64(), fl.u16(), fl.u32()
    n_att, n_meta, n_chunk = fl.u32(), fl.u32(), fl.u32()
    t0, t1 = fl.u64(), fl.u64()
    n_map = fl.u32()
    end = fl.i + n_map
    counts: dict[int, int] = {}
    while fl.i < end:
        cid = fl.u16()
        counts[cid] = fl.u64()
    total = sum(st.channel_counts.values())
    want = (total, len(st.schemas), len(st.channels), len(st.attachments), len(st.metadata),
            len(st.chunks), st.t_min or 0, st.t_max or 0)
    got = (n_msg, n_sch, n_ch, n_att, n_meta, n_chunk, t0, t1)
    names = ("message_count", "schema_count", "channel_count", "attachment_count",
             "metadata_count", "chunk_count", "message_start_time", "message_end_time")
    for name, g, w in zip(names, got, want):
        if g != w:
            raise McapError(f"statistics {name} is {g}, the file holds {w}", where=where)
    if counts and {c: n for c, n in counts.items() if n} != st.channel_counts:
        raise McapError("statistics channel_message_counts differ from the messages",
                        where=where)
