"""Chunk records: their header, decompression with the CRC check, and the message
index (or only the message counts) of a decompressed chunk."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import zstandard

from ..errors import McapError
from ..limits import decompression_limit
from .layout import MESSAGE_HEADER_SIZE
from .records import Opcode


@dataclass(frozen=True, slots=True)
class ChunkHeader:
    """The fields of a Chunk record body before its (compressed) records."""

    start_time_ns: int
    end_time_ns: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    compressed_size: int
    records_offset: int  # where the compressed records start in the body

    @classmethod
    def parse(cls, body: bytes) -> ChunkHeader:
        """Read the header of a Chunk record *body* (struct.error or UnicodeDecodeError
        when it is malformed)."""
        t0, t1, usize, ucrc = struct.unpack_from("<QQQI", body, 0)
        (clen,) = struct.unpack_from("<I", body, 28)
        comp = body[32:32 + clen].decode()
        (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
        return cls(t0, t1, usize, ucrc, comp, dlen, 40 + clen)


def decompress(compression: str, raw: bytes, uncompressed_size: int, where: str,
               file_size: int) -> bytes:
    """The records of a chunk compressed with *compression* (``""``, ``zstd``, ``lz4``),
    decompressed as a bounded stream: never more than the declared *uncompressed_size*
    (itself capped by :func:`fswlog.limits.decompression_limit` of *file_size*) plus one
    byte is produced.

    Raises
    ------
    McapError
        A declared size over the limit, undecodable data, a size other than declared,
        or an unsupported compression.
    """
    limit = decompression_limit(file_size)
    if uncompressed_size > limit:
        raise McapError(f"chunk declares {uncompressed_size} uncompressed bytes, more than "
                        f"fswlog allocates for a {file_size}-byte file ({limit}): the file "
                        "is corrupt or a decompression bomb", where=where)
    if compression not in ("", "zstd", "lz4"):
        raise McapError(f"unsupported chunk compression {compression!r}", where=where)
    try:
        if compression == "":
            data = raw
        elif compression == "zstd":
            with zstandard.ZstdDecompressor().stream_reader(raw) as r:
                data = r.read(uncompressed_size + 1)
        else:
            import lz4.frame  # optional: only other tools' files use it

            data = lz4.frame.LZ4FrameDecompressor().decompress(
                raw, max_length=uncompressed_size + 1)
    except Exception as err:  # noqa: BLE001 - zstd/lz4 raise their own error types
        raise McapError(f"cannot decompress {compression} chunk ({err}): the file is corrupt",
                        where=where) from err
    if len(data) != uncompressed_size:
        raise McapError(f"chunk holds {'more than' if len(data) > uncompressed_size else len(data)}"
                        f" uncompressed bytes, not the {uncompressed_size} it declares: the "
                        "file is corrupt", where=where)
    return data


def chunk_data(body: bytes, where: str, file_size: int) -> tuple[ChunkHeader, bytes]:
    """The header and the decompressed, CRC-checked records of a Chunk record *body*
    from a *file_size*-byte file (:func:`decompress`).

    Raises
    ------
    McapError
        A CRC mismatch or undecodable data (struct.error or UnicodeDecodeError for a
        malformed header).
    """
    head = ChunkHeader.parse(body)
    if head.records_offset + head.compressed_size > len(body):
        raise McapError("chunk records run past the end of the chunk record: the file is "
                        "corrupt", where=where)
    raw = body[head.records_offset: head.records_offset + head.compressed_size]
    data = decompress(head.compression, raw, head.uncompressed_size, where, file_size)
    if head.uncompressed_crc != 0 and zlib.crc32(data) != head.uncompressed_crc:
        raise McapError("chunk CRC mismatch: the file is corrupt", where=where)
    return head, data


_HEADER_DTYPES: dict[int, np.dtype] = {}


def _header_dtype(size: int) -> np.dtype:
    """Opcode, length, channel and log time of Message records of *size* bytes."""
    dt = _HEADER_DTYPES.get(size)
    if dt is None:
        dt = np.dtype({"names": ["op", "len", "ch", "lt"],
                       "formats": ["u1", "<u8", "<u2", "<u8"],
                       "offsets": [0, 1, 9, 15], "itemsize": size})
        _HEADER_DTYPES[size] = dt
    return dt


def _message_runs(data: bytes) -> Iterator[tuple[int, int, int, np.ndarray]]:
    """Runs of equal-size Message records of one channel in a decompressed chunk:
    ``(channel, first offset, record size, header view of the run)``, found with numpy,
    not per message. Other records are stepped over."""
    buf = np.frombuffer(data, dtype=np.uint8)
    n = len(data)
    pos = 0
    while pos + 9 <= n:
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        size = 9 + length
        if op != Opcode.MESSAGE or size < MESSAGE_HEADER_SIZE or pos + size > n:
            pos += size
            continue
        (ch,) = struct.unpack_from("<H", data, pos + 9)
        count = (n - pos) // size
        view = np.ndarray((count,), dtype=_header_dtype(size), buffer=buf, offset=pos)
        ok = (view["op"] == Opcode.MESSAGE) & (view["len"] == length) & (view["ch"] == ch)
        run = count if ok.all() else max(1, int(np.argmin(ok)))
        yield ch, pos, size, view[:run]
        pos += run * size


def message_index(data: bytes) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Channel → (log times, offsets) of the Message records of a decompressed chunk.
    Runs of equal-size records of one channel are indexed with numpy, not per message."""
    parts: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    for ch, pos, size, view in _message_runs(data):
        offs = pos + np.arange(len(view), dtype="<u8") * np.uint64(size)
        parts.setdefault(ch, []).append((view["lt"].astype("<u8"), offs))
    return {ch: (np.concatenate([p[0] for p in ps]), np.concatenate([p[1] for p in ps]))
            for ch, ps in parts.items()}


def message_counts(data: bytes) -> dict[int, int]:
    """Channel → number of Message records of a decompressed chunk (the same walk as
    :func:`message_index`, without building the index)."""
    counts: dict[int, int] = {}
    for ch, _pos, _size, view in _message_runs(data):
        counts[ch] = counts.get(ch, 0) + len(view)
    return counts
