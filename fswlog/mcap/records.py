"""MCAP records: the magic, the opcodes (:class:`mcap.opcode.Opcode`) and the one
record walker that reading, streaming and repair share.

A record is an opcode byte, a little-endian u64 body length and the body. The walker
yields them in file order with their offsets and stops where the file stops holding
whole records: its end, the closing magic, or a record that runs past the end.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO, Protocol, TypeVar, cast

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode

from ..errors import McapError

MAGIC = b"\x89MCAP0\r\n"

#: Bytes before a record's body: opcode (u8) and body length (u64).
RECORD_HEADER_SIZE = 9

#: The records a summary section may hold (and the Footer that ends it).
SUMMARY_OPCODES = frozenset({Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX,
                             Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX,
                             Opcode.STATISTICS, Opcode.SUMMARY_OFFSET, Opcode.FOOTER})

#: A Footer record: opcode, length, summary_start, summary_offset_start, summary_crc.
FOOTER_SIZE = RECORD_HEADER_SIZE + 20

__all__ = ["FOOTER_SIZE", "MAGIC", "SUMMARY_OPCODES", "Footer", "Opcode", "RawRecord", "RecordWalker",
           "iter_records", "parse", "iter_buffer_records", "read_footer"]


@dataclass(frozen=True, slots=True)
class Footer:
    """The Footer record a file ends with (before the closing magic)."""

    offset: int
    summary_start: int
    summary_offset_start: int
    summary_crc: int


def read_footer(stream: IO[bytes], size: int) -> Footer | None:
    """The Footer at the end of *stream* (*size* bytes long), or None when the file does
    not end with a Footer record and the closing magic. Such a file claims to be
    complete: records that do not walk to its footer are corruption, not a cut."""
    if size < len(MAGIC) + FOOTER_SIZE + len(MAGIC):
        return None
    stream.seek(size - len(MAGIC) - FOOTER_SIZE)
    tail = stream.read(FOOTER_SIZE + len(MAGIC))
    if tail[-8:] != MAGIC or tail[0] != Opcode.FOOTER or \
            struct.unpack_from("<Q", tail, 1)[0] != 20:
        return None
    start, offsets, crc = struct.unpack_from("<QQI", tail, RECORD_HEADER_SIZE)
    return Footer(size - len(MAGIC) - FOOTER_SIZE, start, offsets, crc)


@dataclass(frozen=True, slots=True)
class RawRecord:
    """One record as it is in the file: opcode, body, and the offset of its first byte."""

    opcode: int
    body: bytes
    offset: int
    header: bytes  # the opcode and length bytes, for the data-section CRC

    @property
    def end(self) -> int:
        """Offset of the byte after the record."""
        return self.offset + RECORD_HEADER_SIZE + len(self.body)

    @property
    def where(self) -> str:
        """The record's place, as errors name it."""
        return f"record at byte {self.offset}"


class RecordWalker:
    """Iterate the records of an open MCAP file from *start* (after the opening magic).

    After the iteration, :attr:`pos` is the offset where it stopped, :attr:`tail` the
    bytes read there (fewer than 9 at the end of the file, the closing magic, or the
    header of the record that did not fit) and :attr:`cut` whether a record header
    announced more bytes than the file holds.
    """

    def __init__(self, stream: IO[bytes], size: int, start: int = len(MAGIC)) -> None:
        self._f = stream
        self._size = size
        self.pos = start
        self.tail = b""
        self.cut = False

    def __iter__(self) -> Iterator[RawRecord]:
        f = self._f
        while True:
            hdr = f.read(RECORD_HEADER_SIZE)
            if len(hdr) < RECORD_HEADER_SIZE or hdr[:8] == MAGIC:
                self.tail = hdr
                return
            (length,) = struct.unpack_from("<Q", hdr, 1)
            if length > self._size - self.pos - RECORD_HEADER_SIZE:
                self.tail, self.cut = hdr, True
                return
            body = f.read(length)
            if len(body) < length:
                self.tail, self.cut = hdr, True
                return
            yield RawRecord(hdr[0], body, self.pos, hdr)
            self.pos += RECORD_HEADER_SIZE + length


def iter_records(stream: IO[bytes], size: int, start: int = len(MAGIC)) -> RecordWalker:
    """The records of *stream* (*size* bytes long) from *start*: a :class:`RecordWalker`."""
    return RecordWalker(stream, size, start)


def iter_buffer_records(data: bytes) -> Iterator[tuple[int, int, int]]:
    """``(opcode, body start, body length)`` of the records in *data* (a decompressed
    chunk, a summary section), as far as their headers fit."""
    pos = 0
    while pos + RECORD_HEADER_SIZE <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        yield op, pos + RECORD_HEADER_SIZE, length
        pos += RECORD_HEADER_SIZE + length


class ShortRecordError(McapError):
    """A record body ends before its fields (raised by :func:`parse` without a place:
    the caller adds the record's)."""


class _Body:
    """A file-like reader over one record body for mcap's ReadDataStream."""

    __slots__ = ("_b", "_i")

    def __init__(self, b: bytes) -> None:
        self._b = b
        self._i = 0

    def read(self, n: int = -1) -> bytes:
        if n < 0:
            n = len(self._b) - self._i
        out = self._b[self._i:self._i + n]
        if len(out) < n:
            raise ShortRecordError("record shorter than its fields")
        self._i += n
        return out


R_co = TypeVar("R_co", covariant=True)


class _Readable(Protocol[R_co]):
    @staticmethod
    def read(stream: ReadDataStream) -> R_co: ...


def parse(record_type: _Readable[R_co], body: bytes) -> R_co:
    """One of mcap's record classes (``Schema``, ``Channel``, ``Metadata``,
    ``Attachment``) read from a record *body*.

    Raises
    ------
    ShortRecordError
        The body is shorter than the record's fields.
    """
    return record_type.read(ReadDataStream(cast("IO[bytes]", _Body(body))))
