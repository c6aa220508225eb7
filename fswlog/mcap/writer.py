"""The MCAP writer: columns of numbers in, a valid, indexed MCAP file out.

Every chunk holds one run of messages of one channel, all of one byte layout
(:mod:`fswlog.mcap.layout`), so a chunk is encoded from numpy arrays in one step. Chunks
are zstd-compressed with their CRC on worker threads and emitted in order, the
data-section CRC on a thread of its own (:mod:`fswlog.mcap.pipeline`; the bytes are
deterministic and do not depend on the number of threads); chunk indexes, statistics,
metadata and attachment indexes and summary offsets are written, so generic MCAP tools
read the file normally. The per-chunk message indexes are optional in the MCAP
specification (a reader finds a chunk by its chunk index and walks its records):
``message_indexes=False`` leaves them out (16 B per message).
"""

from __future__ import annotations

import struct
import zlib
from collections import deque
from collections.abc import Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import IO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from . import pipeline
from .chunks import ChunkHeader, message_counts, message_index
from .layout import MESSAGE_HEADER_SIZE, Layout
from .pipeline import RunningCrc
from .records import MAGIC, Opcode


@dataclass(frozen=True, slots=True)
class _ChunkJob:
    """One chunk waiting for its CRC and compression: its records (*data*), their
    channel, first and last log time, count, and the message index pairs (log times and
    offsets; None when the writer writes no message indexes)."""

    channel_id: int
    data: bytes | memoryview
    start_time: int
    end_time: int
    count: int
    index: tuple[np.ndarray, np.ndarray] | None


class Writer:
    """Write an MCAP file from columns of numbers.

    Parameters
    ----------
    stream
        An open binary file object positioned at its start.
    compression
        ``"zstd"`` (default) or ``""``.
    chunk_bytes
        Target uncompressed size of one chunk [bytes].
    level
        zstd compression level (1: fast; the data are mostly noisy mantissas, so higher
        levels cost time for little size).
    threads
        Worker threads for CRC and compression (default:
        :func:`fswlog.mcap.pipeline.threads`, one per core unless switched off; 1: none,
        everything on the calling thread). The bytes written do not depend on it.
    library
        Written into the MCAP header.
    message_indexes
        Write a Message Index record per channel after each chunk (default). Without
        them the chunk indexes carry empty message index offsets; the specification
        makes message indexes optional and readers walk a chunk's records instead.
    """

    def __init__(self, stream: IO[bytes], *, compression: str = "zstd",
                 chunk_bytes: int = 1 << 20, level: int = 1, library: str = "fswlog",
                 threads: int | None = None, message_indexes: bool = True) -> None:
        self._f = stream
        self._compression = compression
        self._chunk_bytes = int(chunk_bytes)
        if compression not in ("zstd", ""):
            raise ValueError(f"unsupported compression {compression!r}")
        self._level = int(level)
        self._message_indexes = bool(message_indexes)
        self._threads = max(1, int(threads if threads is not None else pipeline.threads()))
        self._pool: ThreadPoolExecutor | None = None
        if self._threads > 1:
            self._pool = ThreadPoolExecutor(self._threads, thread_name_prefix="fswlog-mcap")
        self._pending: deque[tuple[_ChunkJob, Future[tuple[int, bytes]]]] = deque()
        # the data section's CRC, on its own thread when the writer has threads
        self._crc = RunningCrc(threaded=self._threads > 1)
        self._pos = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._layouts: dict[int, Layout] = {}
        self._templates: dict[int, tuple[tuple[int, np.dtype], np.ndarray]] = {}
        self._seq: dict[int, int] = {}
        self._counts: dict[int, int] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._t0: int | None = None
        self._t1: int | None = None
        self._builder = RecordBuilder()
        self._emit(MAGIC)
        b = self._builder
        Header(profile="", library=library).write(b)
        self._emit(b.end())

    def _emit_record(self, data: bytes) -> None:
        self._flush()
        self._emit(data)

    def _emit(self, data: bytes | memoryview) -> None:
        self._f.write(data)
        self._crc.update(data)
        self._pos += len(data)

    def schema_ids(self) -> list[int]:
        """The ids of the schemas written so far."""
        return [r.id for r in self._schemas]

    def channel_ids(self) -> list[int]:
        """The ids of the channels written so far."""
        return [r.id for r in self._channels]

    def add_schema(self, name: str, data: bytes, encoding: str = "protobuf", *,
                   id: int | None = None) -> int:  # noqa: A002 - the MCAP field's name
        """Write a Schema record; returns its id (the next free one unless *id*)."""
        sid = len(self._schemas) + 1 if id is None else int(id)
        rec = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._schemas.append(rec)
        rec.write(self._builder)
        self._emit_record(self._builder.end())
        return sid

    def add_channel(self, topic: str, schema_id: int, *, metadata: dict[str, str] | None = None,
                    message_encoding: str = "protobuf",
                    id: int | None = None) -> int:  # noqa: A002 - the MCAP field's name
        """Write a Channel record; returns its id (the next free one unless *id*).
        Metadata must map str to str (TypeError before anything is written)."""
        for k, v in (metadata or {}).items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise TypeError(f"channel {topic!r} metadata must map str to str, got {k!r}: {v!r}")
        cid = len(self._channels) + 1 if id is None else int(id)
        rec = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                      metadata=dict(metadata or {}), schema_id=schema_id)
        self._channels.append(rec)
        rec.write(self._builder)
        self._emit_record(self._builder.end())
        self._seq[cid] = 0
        self._counts[cid] = 0
        return cid

    def write_columns(self, channel_id: int, log_time_ns: np.ndarray,
                      columns: list[tuple[str, int, np.ndarray]]) -> None:
        """Write one message per row: each column is (name, field_number, values), values
        float64 of shape (n,) (one double) or (n, m) (a packed repeated double of m)."""
        n = int(len(log_time_ns))
        if n == 0:
            return
        kinds = []
        for _name, _num, vals in columns:
            kinds.append("f8" if vals.ndim == 1 else f"p{vals.shape[1]}")
        layout = Layout([c[0] for c in columns], [c[1] for c in columns], kinds)
        prev = self._layouts.get(channel_id)
        if prev is not None and (prev.dtype != layout.dtype or prev.numbers != layout.numbers
                                 or prev.names != layout.names or prev.kinds != layout.kinds):
            raise ValueError("all messages of a channel must share one layout")
        self._layouts[channel_id] = layout
        rows_per_chunk = max(1, self._chunk_bytes // layout.dtype.itemsize)
        n_chunks = -(-n // rows_per_chunk)
        rows_per_chunk = -(-n // n_chunks)  # even chunks, no small remainder
        lt = np.ascontiguousarray(log_time_ns, dtype="<u8")
        # the records of the call in one array (its chunks are views of it, not copies),
        # filled chunk by chunk so each chunk's fields are set while it is in the cache:
        # first the constant bytes (opcode, length, channel, field keys), then the values
        rec = np.empty(n, dtype=layout.dtype)
        # the constant bytes are copied as bytes: a structured-dtype assignment copies
        # field by field (≈ 30× slower) for the same bytes (the dtype has no padding)
        template = self._template(channel_id, layout, rows_per_chunk).view(np.uint8)
        rec_bytes = rec.view(np.uint8)
        raw = rec_bytes.data
        size = layout.dtype.itemsize
        seq0 = self._seq[channel_id]
        for start in range(0, n, rows_per_chunk):
            stop = min(n, start + rows_per_chunk)
            part = rec[start:stop]
            rec_bytes[start * size: stop * size] = template[: (stop - start) * size]
            part["seq"] = np.arange(seq0 + start, seq0 + stop, dtype="<u4")
            part["lt"] = lt[start:stop]
            part["pt"] = lt[start:stop]
            for i, (_nm, _num, vals) in enumerate(columns):
                if layout.kinds[i] == "f8" or vals.shape[1]:
                    part[f"v{i}"] = vals[start:stop]
            index = None
            if self._message_indexes:
                index = (lt[start:stop],
                         np.arange(stop - start, dtype="<u8") * np.uint64(size))
            self._write_chunk_bytes(_ChunkJob(channel_id, raw[start * size: stop * size],
                                              int(lt[start:stop].min()),
                                              int(lt[start:stop].max()), stop - start, index))
        self._seq[channel_id] = seq0 + n

    def _template(self, channel_id: int, layout: Layout, rows: int) -> np.ndarray:
        """*rows* records with every constant byte set (opcode, length, channel, field
        keys); the values are written over them."""
        key = (channel_id, layout.dtype)
        cached = self._templates.get(channel_id)
        if cached is not None and cached[0] == key and len(cached[1]) >= rows:
            return cached[1]
        t = np.zeros(rows, dtype=layout.dtype)
        t["op"] = Opcode.MESSAGE
        t["len"] = layout.dtype.itemsize - 9
        t["ch"] = channel_id
        for i, (tag, lenb) in enumerate(zip(layout.tags, layout.lens, strict=True)):
            t[f"tag{i}"] = np.void(tag)
            if layout.kinds[i] != "f8":
                t[f"n{i}"] = np.void(lenb)
        self._templates[channel_id] = (key, t)
        return t

    def write_messages(self, channel_id: int, log_time_ns: list[int],
                       payloads: list[bytes]) -> None:
        """Write messages with arbitrary payloads (slow path, e.g. text columns)."""
        if not payloads:
            return
        parts = []
        for t, p in zip(log_time_ns, payloads, strict=False):
            seq = self._seq[channel_id]
            self._seq[channel_id] = seq + 1
            parts.append(struct.pack("<BQHIQQ", Opcode.MESSAGE, MESSAGE_HEADER_SIZE - 9 + len(p),
                                     channel_id,
                                     seq, int(t), int(t)) + p)
        sizes = np.array([len(p) for p in parts], dtype=np.int64)
        data = b"".join(parts)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype("<u8")
        lt = np.asarray(log_time_ns, dtype="<u8")
        self._write_chunk_bytes(_ChunkJob(
            channel_id, data, int(lt.min()), int(lt.max()), len(lt),
            (lt, offsets) if self._message_indexes else None))

    def _write_chunk_bytes(self, job: _ChunkJob) -> None:
        """Queue one chunk: CRC and compression run on a worker thread (zstd and zlib
        release the GIL), records are emitted in order, so the bytes stay deterministic."""
        if self._pool is None:
            self._emit_chunk(job, self._compress(job.data))
            return
        self._pending.append((job, self._pool.submit(self._compress, job.data)))
        while len(self._pending) > 2 * self._threads:
            j, fut = self._pending.popleft()
            self._emit_chunk(j, fut.result())

    def _compress(self, data: bytes | memoryview) -> tuple[int, bytes]:
        crc = zlib.crc32(data)
        if self._compression == "zstd":
            return crc, zstandard.ZstdCompressor(level=self._level).compress(data)
        return crc, bytes(data)

    def _flush(self) -> None:
        while self._pending:
            j, fut = self._pending.popleft()
            self._emit_chunk(j, fut.result())

    def _emit_chunk(self, job: _ChunkJob, crc_comp: tuple[int, bytes]) -> None:
        channel_id = job.channel_id
        crc, comp = crc_comp
        t0, t1 = job.start_time, job.end_time
        head = struct.pack("<QQQI", t0, t1, len(job.data), crc)
        cname = self._compression.encode()
        head += struct.pack("<I", len(cname)) + cname + struct.pack("<Q", len(comp))
        body_len = len(head) + len(comp)
        chunk_start = self._pos
        self._emit(struct.pack("<BQ", Opcode.CHUNK, body_len) + head)
        self._emit(comp)
        chunk_len = self._pos - chunk_start
        idx_start = self._pos
        offsets = {}
        if job.index is not None:
            offsets[channel_id] = idx_start
            self._emit_message_index(channel_id, *job.index)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
            chunk_length=chunk_len, message_index_offsets=offsets,
            message_index_length=self._pos - idx_start, compression=self._compression,
            compressed_size=len(comp), uncompressed_size=len(job.data)))
        self._counts[channel_id] += job.count
        self._t0 = t0 if self._t0 is None else min(self._t0, t0)
        self._t1 = t1 if self._t1 is None else max(self._t1, t1)

    def _emit_message_index(self, channel_id: int, lt: np.ndarray,
                            offsets: np.ndarray) -> None:
        """One MessageIndex record: (log time, offset in the chunk) pairs, by time."""
        if len(lt) > 1 and np.any(lt[1:] < lt[:-1]):
            order = np.argsort(lt, kind="stable")
            lt, offsets = lt[order], offsets[order]
        pairs = np.empty((len(lt), 2), dtype="<u8")
        pairs[:, 0] = lt
        pairs[:, 1] = offsets
        body = struct.pack("<HI", channel_id, pairs.nbytes) + pairs.tobytes()
        self._emit(struct.pack("<BQ", Opcode.MESSAGE_INDEX, len(body)) + body)

    def add_raw_chunk(self, body: bytes, data: bytes,
                      skip_channels: frozenset[int] | set[int] = frozenset(),
                      counts: Mapping[int, int] | None = None) -> int:
        """Copy one Chunk record verbatim (*body*: the record after opcode and length;
        *data*: its decompressed records) and write fresh message indexes for it (unless
        the writer writes none: then its messages are only counted); returns the number
        of messages copied.

        *counts* are the chunk's :func:`~fswlog.mcap.chunks.message_counts` if the
        caller has them (the reader computes them on its worker threads,
        :attr:`~fswlog.mcap.ScanHooks.want_counts`); a writer without message indexes
        then does not walk *data* again.

        A chunk holding only messages of *skip_channels* is left out (0); one that
        mixes them with others raises ValueError (it cannot be copied as it is).
        """
        head = ChunkHeader.parse(body)
        t0, t1 = head.start_time_ns, head.end_time_ns
        index = message_index(data) if self._message_indexes else None
        if index is not None:
            counts = {ch: len(lts) for ch, (lts, _o) in index.items()}
        elif counts is None:
            counts = message_counts(data)
        if skip_channels and counts.keys() & skip_channels:
            if counts.keys() <= skip_channels:
                return 0
            raise ValueError("chunk mixes skipped and kept channels")
        self._flush()
        chunk_start = self._pos
        self._emit(struct.pack("<BQ", Opcode.CHUNK, len(body)))
        self._emit(body)  # not joined to its header: a copy of the chunk saved
        chunk_len = self._pos - chunk_start
        offsets = {}
        idx_start = self._pos
        for ch in sorted(counts):
            if index is not None:
                offsets[ch] = self._pos
                self._emit_message_index(ch, *index[ch])
            self._counts[ch] = self._counts.get(ch, 0) + counts[ch]
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
            chunk_length=chunk_len, message_index_offsets=offsets,
            message_index_length=self._pos - idx_start, compression=head.compression,
            compressed_size=head.compressed_size, uncompressed_size=head.uncompressed_size))
        if counts:
            self._t0 = t0 if self._t0 is None else min(self._t0, t0)
            self._t1 = t1 if self._t1 is None else max(self._t1, t1)
        return sum(counts.values())

    def add_raw_message(self, body: bytes) -> None:
        """Copy one Message record found outside chunks (it goes into its own chunk)."""
        ch, seq, lt, pt = struct.unpack_from("<HIQQ", body, 0)
        payload = body[22:]
        self._seq.setdefault(ch, 0)
        self._counts.setdefault(ch, 0)
        rec = struct.pack("<BQHIQQ", Opcode.MESSAGE, 22 + len(payload), ch, seq, lt, pt) + payload
        self._write_chunk_bytes(_ChunkJob(
            ch, rec, lt, lt, 1,
            (np.array([lt], dtype="<u8"), np.zeros(1, dtype="<u8"))
            if self._message_indexes else None))

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """A metadata record; every key and value must be a str (checked first, so a
        bad value never leaves a half-written record)."""
        for k, v in values.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise TypeError(f"metadata {name!r}: {k!r} must map str to str, got {v!r}")
        self._flush()
        start = self._pos
        Metadata(name=name, metadata=dict(values)).write(self._builder)
        self._emit_record(self._builder.end())
        self._metadata_indexes.append(MetadataIndex(offset=start, length=self._pos - start,
                                                    name=name))

    def add_attachment(self, name: str, data: bytes, *,
                       media_type: str = "application/octet-stream",
                       log_time: int = 0, create_time: int = 0) -> None:
        """An Attachment record (and its index in the summary)."""
        self._flush()
        start = self._pos
        Attachment(create_time=create_time, log_time=log_time, name=name,
                   media_type=media_type, data=data).write(self._builder)
        self._emit_record(self._builder.end())
        self._attachment_indexes.append(AttachmentIndex(
            offset=start, length=self._pos - start, create_time=create_time,
            log_time=log_time, data_size=len(data), name=name, media_type=media_type))

    def finish(self) -> None:
        """Write the data end, the summary section and the footer."""
        self._flush()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._crc.close()
        b = self._builder
        DataEnd(data_section_crc=self._crc.value()).write(b)
        self._f.write(b.end())
        self._pos += 13
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = []

        def group(opcode: int, recs: Sequence[McapRecord]) -> None:
            if not recs:
                return
            for r in recs:
                r.write(b)
            groups.append((opcode, b.end()))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        stats = Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self._t0 or 0, message_end_time=self._t1 or 0,
            channel_message_counts=dict(self._counts))
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offsets = []
        pos = summary_start
        for opcode, data in groups:
            self._f.write(data)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=pos,
                                         group_length=len(data)))
            pos += len(data)
        summary_offset_start = pos
        for so in offsets:
            so.write(b)
        so_bytes = b.end()
        self._f.write(so_bytes)
        pos += len(so_bytes)
        # footer CRC covers summary start .. footer fields before the crc
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start if groups else 0,
                                  summary_offset_start if offsets else 0)
        summary_bytes = b"".join(d for _o, d in groups) + so_bytes
        crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
        Footer(summary_start=summary_start if groups else 0,
               summary_offset_start=summary_offset_start if offsets else 0,
               summary_crc=crc).write(b)
        self._f.write(b.end())
        self._f.write(MAGIC)
