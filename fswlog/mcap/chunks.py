"""Chunk records: their header, decompression with the CRC check, and the message
index of a decompressed chunk."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np
import zstandard

from ..errors import McapError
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


def decompress(compression: str, raw: bytes, uncompressed_size: int, where: str) -> bytes:
    """The records of a chunk compressed with *compression* (``""``, ``zstd``, ``lz4``).

    Raises
    ------
    McapError
        Undecodable data, or an unsupported compression.
    """
    try:
        if compression == "":
            return raw
        if compression == "zstd":
            return zstandard.ZstdDecompressor().decompress(raw,
                                                           max_output_size=uncompressed_size)
        if compression == "lz4":
            import lz4.frame  # optional: only other tools' files use it

            return lz4.frame.decompress(raw)
    except Exception as err:  # noqa: BLE001 - zstd/lz4 raise their own error types
        raise McapError(f"cannot decompress {compression} chunk ({err}): the file is corrupt",
                        where=where) from err
    raise McapError(f"unsupported chunk compression {compression!r}", where=where)


def chunk_data(body: bytes, where: str) -> tuple[ChunkHeader, bytes]:
    """The header and the decompressed, CRC-checked records of a Chunk record *body*.

    Raises
    ------
    McapError
        A CRC mismatch or undecodable data (struct.error or UnicodeDecodeError for a
        malformed header).
    """
    head = ChunkHeader.parse(body)
    raw = body[head.records_offset: head.records_offset + head.compressed_size]
    data = decompress(head.compression, raw, head.uncompressed_size, where)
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


def message_index(data: bytes) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Channel → (log times, offsets) of the Message records of a decompressed chunk.
    Runs of equal-size records of one channel are indexed with numpy, not per message."""
    buf = np.frombuffer(data, dtype=np.uint8)
    n = len(data)
    parts: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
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
        offs = pos + np.arange(run, dtype="<u8") * np.uint64(size)
        parts.setdefault(ch, []).append((view["lt"][:run].astype("<u8"), offs))
        pos += run * size
    return {ch: (np.concatenate([p[0] for p in ps]), np.concatenate([p[1] for p in ps]))
            for ch, ps in parts.items()}
