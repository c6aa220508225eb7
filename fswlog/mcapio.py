"""MCAP writing and reading with vectorised (numpy) encoding of fixed-layout messages.

Layout of a file fswlog writes (see docs/architecture.md):

- one message per sample per channel, protobuf-encoded with the schemas of
  :mod:`fswlog.schema`, so Rerun's MCAP loader decodes the fields into columns;
- every chunk holds one run of messages of one channel; all messages of a channel have
  the same byte layout, so a chunk is encoded from, and decoded into, numpy arrays in
  one step (no per-message Python code);
- chunks are zstd-compressed and carry their CRC; message indexes, chunk indexes,
  statistics, metadata and attachment indexes and summary offsets are written, so
  generic MCAP tools (``rerun mcap check``, the mcap library) read the file normally.

Reading walks the records linearly with CRC validation, decodes each chunk vectorised
(falling back to the protobuf library for messages whose layout differs), and, when the
file ends early, keeps every complete chunk and reports what was lost.

The writer and reader take open binary file objects; :func:`atomic_output` gives the
"temporary file, then rename" behaviour for outputs.
"""

from __future__ import annotations

import contextlib
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np

from .errors import McapError, OutputExistsError, warn

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

FSWLOG_SCHEMAS = ("fswlog.WeldSample", "fswlog.ReplaySample", "fswlog.ExtraSample",
                  "fswlog.ExtraTextSample")
_MSG_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log, publish time


def _tag(field_number: int, wire_type: int) -> bytes:
    v = (field_number << 3) | wire_type
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _record_dtype(payload_layout: list[tuple[str, int, str]]) -> np.dtype:
    """Packed record dtype: MCAP message header + protobuf payload.

    *payload_layout* is a list of (name, tag_length, kind) with kind ``"f8"`` (one
    double, wire type 1) or ``"p<N>"`` (a packed repeated double of N values).
    """
    spec: list[tuple[str, Any]] = [
        ("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("lt", "<u8"),
        ("pt", "<u8"),
    ]
    for i, (_name, taglen, kind) in enumerate(payload_layout):
        spec.append((f"tag{i}", f"V{taglen}"))
        if kind == "f8":
            spec.append((f"v{i}", "<f8"))
        else:
            n = int(kind[1:])
            lenb = len(_varint(8 * n))
            spec.append((f"n{i}", f"V{lenb}"))
            if n:
                spec.append((f"v{i}", "<f8", (n,)))
    return np.dtype(spec)


@dataclass
class _Layout:
    """Byte layout of one channel's messages."""

    names: list[str]
    numbers: list[int]
    kinds: list[str]  # "f8" or "p<N>"
    dtype: np.dtype = field(init=False)
    tags: list[bytes] = field(init=False)
    lens: list[bytes] = field(init=False)

    def __post_init__(self) -> None:
        self.tags = [_tag(n, 1 if k == "f8" else 2)
                     for n, k in zip(self.numbers, self.kinds, strict=True)]
        self.lens = [b"" if k == "f8" else _varint(8 * int(k[1:])) for k in self.kinds]
        layout = [(nm, len(t), k)
                  for nm, t, k in zip(self.names, self.tags, self.kinds, strict=True)]
        self.dtype = _record_dtype(layout)

    @property
    def payload_size(self) -> int:
        return self.dtype.itemsize - _MSG_HEADER


# --- writing ---------------------------------------------------------------------------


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
        Worker threads for CRC and compression (default: one per core).
    library
        Written into the MCAP header.
    """

    def __init__(self, stream: IO[bytes], *, compression: str = "zstd",
                 chunk_bytes: int = 1 << 20, level: int = 1, library: str = "fswlog",
                 threads: int | None = None) -> None:
        from mcap.data_stream import RecordBuilder
        from mcap.records import Header

        self._f = stream
        self._compression = compression
        self._chunk_bytes = int(chunk_bytes)
        if compression not in ("zstd", ""):
            raise ValueError(f"unsupported compression {compression!r}")
        self._level = int(level)
        self._threads = max(1, int(threads if threads is not None else (os.cpu_count() or 1)))
        self._pool = None
        if self._threads > 1:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(self._threads, thread_name_prefix="fswlog-mcap")
        from collections import deque

        self._pending: deque = deque()
        self._crc = 0
        self._pos = 0
        self._schemas: list[Any] = []
        self._channels: list[Any] = []
        self._layouts: dict[int, _Layout] = {}
        self._templates: dict[int, tuple[Any, np.ndarray]] = {}
        self._seq: dict[int, int] = {}
        self._counts: dict[int, int] = {}
        self._chunk_indexes: list[Any] = []
        self._metadata_indexes: list[Any] = []
        self._attachment_indexes: list[Any] = []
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
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    def add_schema(self, name: str, data: bytes, encoding: str = "protobuf", *,
                   id: int | None = None) -> int:  # noqa: A002 - the MCAP field's name
        from mcap.records import Schema

        sid = len(self._schemas) + 1 if id is None else int(id)
        rec = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._schemas.append(rec)
        rec.write(self._builder)
        self._emit_record(self._builder.end())
        return sid

    def add_channel(self, topic: str, schema_id: int, *, metadata: dict[str, str] | None = None,
                    message_encoding: str = "protobuf",
                    id: int | None = None) -> int:  # noqa: A002 - the MCAP field's name
        from mcap.records import Channel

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
        layout = _Layout([c[0] for c in columns], [c[1] for c in columns], kinds)
        prev = self._layouts.get(channel_id)
        if prev is not None and (prev.dtype != layout.dtype or prev.numbers != layout.numbers
                                 or prev.names != layout.names or prev.kinds != layout.kinds):
            raise ValueError("all messages of a channel must share one layout")
        self._layouts[channel_id] = layout
        rows_per_chunk = max(1, self._chunk_bytes // layout.dtype.itemsize)
        n_chunks = -(-n // rows_per_chunk)
        rows_per_chunk = -(-n // n_chunks)  # even chunks, no small remainder
        lt = np.ascontiguousarray(log_time_ns, dtype="<u8")
        template = self._template(channel_id, layout, rows_per_chunk)
        for start in range(0, n, rows_per_chunk):
            stop = min(n, start + rows_per_chunk)
            rec = template[: stop - start].copy()  # constant bytes (opcode, tags) in one copy
            seq0 = self._seq[channel_id]
            rec["seq"] = np.arange(seq0, seq0 + (stop - start), dtype="<u4")
            rec["lt"] = lt[start:stop]
            rec["pt"] = lt[start:stop]
            for i, (_nm, _num, vals) in enumerate(columns):
                if layout.kinds[i] == "f8" or vals.shape[1]:
                    rec[f"v{i}"] = vals[start:stop]
            self._seq[channel_id] = seq0 + (stop - start)
            self._write_chunk(channel_id, rec, lt[start:stop])

    def _template(self, channel_id: int, layout: _Layout, rows: int) -> np.ndarray:
        """Records with every constant byte set (opcode, length, channel, field tags)."""
        key = (channel_id, layout.dtype, rows)
        cached = self._templates.get(channel_id)
        if cached is not None and cached[0] == key:
            return cached[1]
        t = np.zeros(rows, dtype=layout.dtype)
        t["op"] = OP_MESSAGE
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
            parts.append(struct.pack("<BQHIQQ", OP_MESSAGE, _MSG_HEADER - 9 + len(p), channel_id,
                                     seq, int(t), int(t)) + p)
        sizes = np.array([len(p) for p in parts], dtype=np.int64)
        data = b"".join(parts)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype("<u8")
        self._write_chunk_bytes(channel_id, data, np.asarray(log_time_ns, dtype="<u8"), offsets)

    def _write_chunk(self, channel_id: int, rec: np.ndarray, lt: np.ndarray) -> None:
        size = rec.dtype.itemsize
        offsets = np.arange(len(rec), dtype="<u8") * np.uint64(size)
        self._write_chunk_bytes(channel_id, rec.tobytes(), lt, offsets)

    def _write_chunk_bytes(self, channel_id: int, data: bytes, lt: np.ndarray,
                           offsets: np.ndarray) -> None:
        """Queue one chunk: CRC and compression run on a worker thread (zstd and zlib
        release the GIL), records are emitted in order, so the bytes stay deterministic."""
        job = (channel_id, data, lt, offsets)
        if self._pool is None:
            self._emit_chunk(job, self._compress(data))
            return
        self._pending.append((job, self._pool.submit(self._compress, data)))
        while len(self._pending) > 2 * self._threads:
            j, fut = self._pending.popleft()
            self._emit_chunk(j, fut.result())

    def _compress(self, data: bytes) -> tuple[int, bytes]:
        crc = zlib.crc32(data)
        if self._compression == "zstd":
            import zstandard

            comp = zstandard.ZstdCompressor(level=self._level).compress(data)
        else:
            comp = data
        return crc, comp

    def _flush(self) -> None:
        while self._pending:
            j, fut = self._pending.popleft()
            self._emit_chunk(j, fut.result())

    def _emit_chunk(self, job: tuple[int, bytes, np.ndarray, np.ndarray],
                    crc_comp: tuple[int, bytes]) -> None:
        from mcap.records import ChunkIndex

        channel_id, data, lt, offsets = job
        crc, comp = crc_comp
        t0, t1 = int(lt.min()), int(lt.max())
        head = struct.pack("<QQQI", t0, t1, len(data), crc)
        cname = self._compression.encode()
        head += struct.pack("<I", len(cname)) + cname + struct.pack("<Q", len(comp))
        body_len = len(head) + len(comp)
        chunk_start = self._pos
        self._emit(struct.pack("<BQ", OP_CHUNK, body_len) + head)
        self._emit(comp)
        chunk_len = self._pos - chunk_start
        idx_start = self._pos
        self._emit_message_index(channel_id, lt, offsets)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
            chunk_length=chunk_len, message_index_offsets={channel_id: idx_start},
            message_index_length=self._pos - idx_start, compression=self._compression,
            compressed_size=len(comp), uncompressed_size=len(data)))
        self._counts[channel_id] += len(lt)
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
        self._emit(struct.pack("<BQ", OP_MESSAGE_INDEX, len(body)) + body)

    def add_raw_chunk(self, body: bytes, data: bytes,
                      skip_channels: frozenset[int] | set[int] = frozenset()) -> bool:
        """Copy one Chunk record verbatim (*body*: the record after opcode and length;
        *data*: its decompressed records) and write fresh message indexes for it.

        A chunk holding only messages of *skip_channels* is left out (False); one that
        mixes them with others raises ValueError (it cannot be copied as it is).
        """
        from mcap.records import ChunkIndex

        t0, t1, usize, _crc = struct.unpack_from("<QQQI", body, 0)
        (clen,) = struct.unpack_from("<I", body, 28)
        comp = body[32:32 + clen].decode()
        (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
        index = _message_index(data)
        if skip_channels and index.keys() & skip_channels:
            if index.keys() <= skip_channels:
                return False
            raise ValueError("chunk mixes skipped and kept channels")
        self._flush()
        chunk_start = self._pos
        self._emit(struct.pack("<BQ", OP_CHUNK, len(body)) + body)
        chunk_len = self._pos - chunk_start
        offsets = {}
        idx_start = self._pos
        for ch in sorted(index):
            lts, offs = index[ch]
            offsets[ch] = self._pos
            self._emit_message_index(ch, lts, offs)
            self._counts[ch] = self._counts.get(ch, 0) + len(lts)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
            chunk_length=chunk_len, message_index_offsets=offsets,
            message_index_length=self._pos - idx_start, compression=comp,
            compressed_size=dlen, uncompressed_size=usize))
        if index:
            self._t0 = t0 if self._t0 is None else min(self._t0, t0)
            self._t1 = t1 if self._t1 is None else max(self._t1, t1)
        return True

    def add_raw_message(self, body: bytes) -> None:
        """Copy one Message record found outside chunks (it goes into its own chunk)."""
        ch, seq, lt, pt = struct.unpack_from("<HIQQ", body, 0)
        payload = body[22:]
        self._seq.setdefault(ch, 0)
        self._counts.setdefault(ch, 0)
        rec = struct.pack("<BQHIQQ", OP_MESSAGE, 22 + len(payload), ch, seq, lt, pt) + payload
        self._write_chunk_bytes(ch, rec, np.array([lt], dtype="<u8"),
                                np.zeros(1, dtype="<u8"))

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """A metadata record; every key and value must be a str (checked first, so a
        bad value never leaves a half-written record)."""
        from mcap.records import Metadata, MetadataIndex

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
        from mcap.records import Attachment, AttachmentIndex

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
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        self._flush()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        b = self._builder
        DataEnd(data_section_crc=self._crc).write(b)
        self._f.write(b.end())
        self._pos += 13
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = []

        def group(opcode: int, recs: list[Any]) -> None:
            if not recs:
                return
            for r in recs:
                r.write(b)
            groups.append((opcode, b.end()))

        group(OP_SCHEMA, self._schemas)
        group(OP_CHANNEL, self._channels)
        stats = Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self._t0 or 0, message_end_time=self._t1 or 0,
            channel_message_counts=dict(self._counts))
        group(OP_STATISTICS, [stats])
        group(OP_CHUNK_INDEX, self._chunk_indexes)
        group(OP_ATTACHMENT_INDEX, self._attachment_indexes)
        group(OP_METADATA_INDEX, self._metadata_indexes)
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
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start if groups else 0,
                                  summary_offset_start if offsets else 0)
        summary_bytes = b"".join(d for _o, d in groups) + so_bytes
        crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
        Footer(summary_start=summary_start if groups else 0,
               summary_offset_start=summary_offset_start if offsets else 0,
               summary_crc=crc).write(b)
        self._f.write(b.end())
        self._f.write(MAGIC)


def check_output(path: str | os.PathLike[str], *, force: bool = False) -> str:
    """The output path, if it may be written: not a directory, not an existing file
    (unless *force*), in a folder that exists. Otherwise OutputExistsError."""
    p = os.fspath(path)
    if os.path.isdir(p):
        raise OutputExistsError("is a directory", path=p)
    if os.path.exists(p) and not force:
        raise OutputExistsError("exists; use --force to overwrite it", path=p)
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d):
        raise OutputExistsError(f"output folder {d} does not exist", path=p)
    return p


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, force: bool = False,
                what: str = "") -> Iterator[str]:
    """A temporary path beside *path* to write to; on success it is renamed over *path*,
    on any error it is removed (nothing is left behind). Refuses an existing *path*
    unless *force* (:func:`check_output`). An OSError while writing (disk full,
    read-only folder) becomes one :class:`~fswlog.errors.FswlogError` naming *path*.
    The temporary file gets the usual permissions of the umask."""
    import uuid

    from .errors import FswlogError

    p = check_output(path, force=force)
    tmp = os.path.join(os.path.dirname(os.path.abspath(p)),
                       f".fswlog-{uuid.uuid4().hex}.part")
    try:
        yield tmp
        if not os.path.exists(tmp):
            raise FswlogError(f"nothing was written{what}", path=p)
        os.replace(tmp, p)
    except OSError as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise FswlogError(f"cannot write{what}: {err.strerror or err}", path=p) from err
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[IO[bytes]]:
    """Open a temporary file next to *path* for writing; on success rename it over
    *path*, on any error delete it (see :func:`atomic_path`). Refuse an existing *path*
    unless *force*."""
    with atomic_path(path, force=force) as tmp, open(tmp, "xb") as f:
        yield f


# --- reading ---------------------------------------------------------------------------


@dataclass
class ChannelInfo:
    id: int
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    metadata: dict[str, str]
    schema_id: int = 0


@dataclass
class McapContents:
    """Everything read from an MCAP file.

    ``columns[topic]`` maps field names to float64 arrays (``log_time_ns`` included) for
    every channel with an fswlog schema; ``unknown`` lists channels that were not
    decoded (another tool's encodings), with their message counts.
    """

    path: str
    channels: dict[int, ChannelInfo]
    columns: dict[str, dict[str, np.ndarray]]
    text_columns: dict[str, list[list[str]]]
    metadata: dict[str, dict[str, str]]
    attachments: list[tuple[str, str, int]]  # name, media type, size
    unknown: dict[str, int]
    truncated_at: int | None = None
    chunks: int = 0
    size_bytes: int = 0


def _parse_fields(payload: bytes) -> list[tuple[int, int, int]] | None:
    """Walk one protobuf payload: [(field_number, wire_type, n_values)] or None if it has
    anything but doubles and packed doubles."""
    out = []
    i, n = 0, len(payload)
    while i < n:
        v, shift = 0, 0
        while True:
            if i >= n:
                return None
            b = payload[i]
            i += 1
            v |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                break
        num, wt = v >> 3, v & 7
        if wt == 1:
            i += 8
            out.append((num, 1, 1))
        elif wt == 2:
            ln, shift = 0, 0
            while True:
                if i >= n:
                    return None
                b = payload[i]
                i += 1
                ln |= (b & 0x7F) << shift
                shift += 7
                if not b & 0x80:
                    break
            if ln % 8:
                return None
            i += ln
            out.append((num, 2, ln // 8))
        else:
            return None
    if i != n:
        return None
    return out


def _wire_types(payload: bytes) -> list[tuple[int, int]]:
    """(field number, wire type) of every field of a protobuf payload, as far as it can be
    walked (a malformed tail is left to the protobuf library's error)."""
    out: list[tuple[int, int]] = []
    i, n = 0, len(payload)

    def varint() -> int | None:
        nonlocal i
        v, shift = 0, 0
        while i < n:
            b = payload[i]
            i += 1
            v |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                return v
        return None

    while i < n:
        key = varint()
        if key is None:
            break
        num, wt = key >> 3, key & 7
        out.append((num, wt))
        if wt == 0:
            if varint() is None:
                break
        elif wt == 1:
            i += 8
        elif wt == 2:
            ln = varint()
            if ln is None:
                break
            i += ln
        elif wt == 5:
            i += 4
        else:
            break
    return out


class _ChannelDecoder:
    """Collects decoded blocks of one channel."""

    def __init__(self, info: ChannelInfo) -> None:
        from .schema import EXTRA, EXTRA_TEXT, REPLAY, WELD, field_numbers

        self.info = info
        self.numbers = field_numbers(info.schema_name)
        self.by_number = {v: k for k, v in self.numbers.items()}
        #: wire type per field number: 1 for a double, 2 for packed / repeated values
        self.expected_wt = {num: (2 if name == "values" else 1)
                            for name, num in self.numbers.items()}
        self.text = info.schema_name == EXTRA_TEXT
        self.known = info.schema_name in (WELD, REPLAY, EXTRA, EXTRA_TEXT)
        del WELD, REPLAY, EXTRA
        self.blocks: list[dict[str, np.ndarray]] = []
        self.sink: Any = None  # streaming: called with each block instead of keeping it
        self.drop: frozenset[str] | set[str] = frozenset()  # fields not to decode
        self.capacity = 0  # message count from the summary: preallocate the columns
        self.arrays: dict[str, np.ndarray] | None = None
        self.filled = 0
        self.text_rows: list[list[str]] = []
        self.text_times: list[int] = []
        self._layout: _Layout | None = None
        self._layout_key: bytes | None = None

    def check_wire_types(self, payload: bytes, log_time: int | None = None) -> None:
        """A field of the schema encoded with another wire type is not silently dropped
        (as the protobuf library would): McapError naming the field."""
        for num, wt in _wire_types(payload):
            want = self.expected_wt.get(num)
            if want is not None and wt != want:
                at = "" if log_time is None else f" (message at log time {log_time / 1e9:.9g} s)"
                kind = {0: "a varint", 1: "a double", 2: "a length-delimited field",
                        5: "a 32-bit value"}.get(wt, f"wire type {wt}")
                raise McapError(
                    f"channel {self.info.topic!r}: field {self.by_number[num]!r} (field "
                    f"{num}) is encoded as {kind}, but schema {self.info.schema_name} says "
                    f"{'double' if want == 1 else 'repeated (length-delimited)'}{at}")

    def layout_for(self, payload: bytes) -> _Layout | None:
        parsed = _parse_fields(payload)
        if parsed is None:
            return None
        for num, wt, _cnt in parsed:
            want = self.expected_wt.get(num)
            if want is not None and wt != want:
                self.check_wire_types(payload)
        kinds = ["f8" if wt == 1 else f"p{cnt}" for _num, wt, cnt in parsed]
        names = [self.by_number.get(num, f"field_{num}") for num, _wt, _c in parsed]
        return _Layout(names, [p[0] for p in parsed], kinds)

    def add_slow(self, log_time: int, payload: bytes) -> None:
        """Decode one message with the protobuf library."""
        from .schema import message_class

        cls = message_class(self.info.schema_name)
        try:
            msg = cls.FromString(payload)
        except Exception as err:  # noqa: BLE001 - protobuf raises DecodeError subclasses
            raise McapError(f"channel {self.info.topic!r}: undecodable message at log time "
                            f"{log_time / 1e9:.9g} s ({err})") from err
        self.check_wire_types(payload, log_time)
        if self.text:
            if self.sink is not None:
                self.sink(self.info.topic, {"log_time_ns": np.array([log_time], dtype=np.uint64),
                                            "text_values": [list(msg.values)]})
                return
            self.text_times.append(log_time)
            self.text_rows.append(list(msg.values))
            return
        row: dict[str, np.ndarray] = {"log_time_ns": np.array([log_time], dtype=np.uint64)}
        for name in self.numbers:
            if name == "values":
                row[name] = np.array([list(msg.values)], dtype=np.float64)
            elif msg.HasField(name):
                row[name] = np.array([getattr(msg, name)], dtype=np.float64)
        self.add_block(row)

    def add_block(self, block: dict[str, np.ndarray]) -> None:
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

    def add_run(self, rec: np.ndarray, layout: _Layout) -> None:
        self.add_block(self.make_block(rec, layout))

    def make_block(self, rec: np.ndarray, layout: _Layout) -> dict[str, np.ndarray]:
        """One run of fixed-layout records as float64 columns (thread-safe). The columns
        are strided views into the chunk buffer; whoever keeps them copies them."""
        block: dict[str, np.ndarray] = {"log_time_ns": rec["lt"]}
        for i, name in enumerate(layout.names):
            if name in self.drop:
                continue
            if layout.kinds[i] == "f8":
                block[name] = rec[f"v{i}"]
            elif int(layout.kinds[i][1:]):
                block[name] = rec[f"v{i}"]
            else:
                block[name] = np.zeros((len(rec), 0), dtype=np.float64)
        return block

    def result(self) -> dict[str, np.ndarray]:
        if self.arrays is not None:
            out = {k: (v if self.filled == self.capacity else v[:self.filled])
                   for k, v in self.arrays.items()}
            out["log_time_ns"] = out["log_time_ns"].astype(np.uint64, copy=False)
            lt = out["log_time_ns"]
            if len(lt) > 1 and np.any(lt[1:] < lt[:-1]):
                order = np.argsort(lt, kind="stable")
                out = {k: v[order] for k, v in out.items()}
            return out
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
        lt = out["log_time_ns"]
        if len(lt) > 1 and np.any(lt[1:] < lt[:-1]):
            order = np.argsort(lt, kind="stable")
            out = {k: v[order] for k, v in out.items()}
        return out


_HEADER_DTYPES: dict[int, np.dtype] = {}


def _message_index(data: bytes) -> dict[int, tuple[np.ndarray, np.ndarray]]:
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
        if op != OP_MESSAGE or size < _MSG_HEADER or pos + size > n:
            pos += size
            continue
        (ch,) = struct.unpack_from("<H", data, pos + 9)
        dt = _HEADER_DTYPES.get(size)
        if dt is None:
            dt = np.dtype({"names": ["op", "len", "ch", "lt"],
                           "formats": ["u1", "<u8", "<u2", "<u8"],
                           "offsets": [0, 1, 9, 15], "itemsize": size})
            _HEADER_DTYPES[size] = dt
        count = (n - pos) // size
        view = np.ndarray((count,), dtype=dt, buffer=buf, offset=pos)
        ok = (view["op"] == OP_MESSAGE) & (view["len"] == length) & (view["ch"] == ch)
        run = count if ok.all() else max(1, int(np.argmin(ok)))
        offs = pos + np.arange(run, dtype="<u8") * np.uint64(size)
        parts.setdefault(ch, []).append((view["lt"][:run].astype("<u8"), offs))
        pos += run * size
    return {ch: (np.concatenate([p[0] for p in ps]), np.concatenate([p[1] for p in ps]))
            for ch, ps in parts.items()}


class _NeedsSync(Exception):
    """A chunk defines schemas or channels: decode it in order, on the main thread."""


def _decode_chunk_records(data: bytes, decoders: dict[int, _ChannelDecoder],
                          on_record: Any = None,
                          skipped: frozenset[int] | set[int] = frozenset()) -> list[tuple]:
    """Decode the records of one decompressed chunk into items to apply in file order:
    ``("block", channel, columns)``, ``("slow", channel, log_time, payload)``,
    ``("unknown", channel)``. Without *on_record* (on a worker thread), a Schema or
    Channel record inside the chunk raises :class:`_NeedsSync`."""
    items: list[tuple] = []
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
        if op != OP_MESSAGE:
            if op in (OP_SCHEMA, OP_CHANNEL):
                if on_record is None:
                    raise _NeedsSync
                on_record(op, data[pos + 9: pos + rec_size])
            pos += rec_size
            continue
        (ch,) = struct.unpack_from("<H", data, pos + 9)
        dec = decoders.get(ch)
        if dec is None or not dec.known:
            if dec is None and ch not in skipped:
                items.append(("unknown", ch))
            pos += rec_size
            continue
        payload = data[pos + _MSG_HEADER: pos + rec_size]
        layout = None if dec.text else dec.layout_for(payload)
        if layout is None or layout.dtype.itemsize != rec_size:
            (lt,) = struct.unpack_from("<Q", data, pos + 15)
            items.append(("slow", ch, lt, payload))
            pos += rec_size
            continue
        count = (n - pos) // rec_size
        view = np.ndarray((count,), dtype=layout.dtype, buffer=buf, offset=pos)
        ok = (view["op"] == OP_MESSAGE) & (view["len"] == length) & (view["ch"] == ch)
        for i, tag in enumerate(layout.tags):
            ok &= view[f"tag{i}"] == np.void(tag)
            if layout.kinds[i] != "f8":
                ok &= view[f"n{i}"] == np.void(layout.lens[i])
        run = count if ok.all() else int(np.argmin(ok))
        run = max(run, 1)
        items.append(("block", ch, dec.make_block(view[:run], layout)))
        pos += run * rec_size
    return items


def _apply_items(items: list[tuple], decoders: dict[int, _ChannelDecoder],
                 unknown: dict[int, int]) -> None:
    for item in items:
        kind, ch = item[0], item[1]
        if kind == "block":
            decoders[ch].add_block(item[2])
        elif kind == "slow":
            decoders[ch].add_slow(item[2], item[3])
        else:
            unknown[ch] = unknown.get(ch, 0) + 1


def _chunk_data(body: bytes, where: str) -> tuple[int, int, bytes]:
    """Decompress one Chunk record body and check its CRC: (start, end time, data)."""
    t0, t1, usize, ucrc = struct.unpack_from("<QQQI", body, 0)
    (clen,) = struct.unpack_from("<I", body, 28)
    comp = body[32:32 + clen].decode()
    (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
    raw = body[40 + clen: 40 + clen + dlen]
    data = _decompress(comp, raw, usize, where)
    if ucrc != 0 and zlib.crc32(data) != ucrc:
        raise McapError("chunk CRC mismatch: the file is corrupt", where=where)
    return t0, t1, data


def _chunk_job(body: bytes, where: str, decoders: dict[int, _ChannelDecoder],
               skipped: set[int]) -> tuple[int, list[tuple] | None, bytes | None]:
    try:
        _t0, t1, data = _chunk_data(body, where)
    except (struct.error, UnicodeDecodeError, IndexError) as err:
        raise McapError(f"malformed chunk record: {err}", where=where) from err
    try:
        return t1, _decode_chunk_records(data, dict(decoders), None, skipped), data
    except _NeedsSync:
        return t1, None, data


def read(path: str | os.PathLike[str], *, topics: set[str] | None = None,
         drop: dict[str, set[str]] | None = None) -> McapContents:
    """Read an MCAP file: every fswlog channel into numpy columns, the metadata, the
    attachment list. *topics* limits the channels decoded; *drop* names fields per topic
    not to decode (to save memory).

    The records are walked linearly with chunk and data-section CRC validation. A file
    that ends early (truncated, no footer) keeps every complete chunk; the loss is
    reported with a :class:`~fswlog.errors.FswlogWarning` and ``truncated_at``.

    Raises
    ------
    McapError
        Not an MCAP file, a CRC mismatch, a malformed record, an unknown compression.
    """
    return _with_file(path, lambda f, p: _read_stream(f, p, topics, drop=drop))


def _with_file(path: str | os.PathLike[str], fn: Any) -> Any:
    """Open *path* for reading and run ``fn(file, path)``; every McapError raised names
    the file."""
    p = os.fspath(path)
    try:
        f = open(p, "rb")
    except IsADirectoryError:
        raise McapError("is a directory, not an MCAP file", path=p) from None
    except OSError as err:
        raise McapError(f"cannot read: {err.strerror or err}", path=p) from err
    with f:
        try:
            return fn(f, p)
        except McapError as err:
            if err.path is None:
                raise McapError(err.message, path=p, where=err.where) from err
            raise


def scan(path: str | os.PathLike[str], *, on_block: Any, on_metadata: Any = None,
         on_channel: Any = None, on_chunk: Any = None,
         topics: set[str] | None = None) -> McapContents:
    """Stream an MCAP file: like :func:`read`, but every decoded block is handed to
    ``on_block(topic, columns)`` in file order instead of being kept (constant memory).
    ``on_metadata(name, values)`` and ``on_channel(ChannelInfo)`` are called as the
    records are met; ``on_chunk(record_body, decompressed)`` with each CRC-checked chunk,
    before its blocks. Returns the contents without columns."""
    return _with_file(path, lambda f, p: _read_stream(
        f, p, topics, hooks=(on_block, on_metadata, on_channel, on_chunk)))


def _read_stream(f: IO[bytes], p: str, topics: set[str] | None,
                 hooks: tuple[Any, Any, Any, Any] | None = None,
                 drop: dict[str, set[str]] | None = None) -> McapContents:
    on_block, on_metadata, on_channel, on_chunk = hooks or (None, None, None, None)
    size = os.fstat(f.fileno()).st_size
    head = f.read(8)
    if len(head) < 8 or head != MAGIC:
        if size == 0:
            raise McapError("is empty (0 bytes), not an MCAP file")
        raise McapError("is not an MCAP file (bad magic bytes at byte 0)")
    counts = _summary_counts(f, size) if hooks is None else {}
    f.seek(8)
    schemas: dict[int, tuple[str, str]] = {}
    channels: dict[int, ChannelInfo] = {}
    decoders: dict[int, _ChannelDecoder] = {}
    unknown_counts: dict[int, int] = {}
    skipped: set[int] = set()
    metadata: dict[str, dict[str, str]] = {}
    attachments: list[tuple[str, str, int]] = []
    pos = 8
    crc = zlib.crc32(head)
    truncated_at: int | None = None
    saw_footer = False
    in_summary = False
    from mcap.data_stream import ReadDataStream
    from mcap.records import Attachment, Channel, Metadata, Schema

    def on_record(op: int, body: bytes) -> None:
        if op == OP_SCHEMA:
            sch = Schema.read(ReadDataStream(_BytesIO(body)))
            schemas.setdefault(sch.id, (sch.name, sch.encoding))
        else:
            ch = Channel.read(ReadDataStream(_BytesIO(body)))
            if ch.id not in channels:
                register_channel(ch)

    def register_channel(ch: Channel) -> None:
        sname, senc = schemas.get(ch.schema_id, ("", ""))
        info = ChannelInfo(ch.id, ch.topic, sname, senc, ch.message_encoding, dict(ch.metadata),
                           ch.schema_id)
        channels[ch.id] = info
        if topics is not None and ch.topic not in topics:
            skipped.add(ch.id)
        else:
            if (sname in FSWLOG_SCHEMAS and info.message_encoding == "protobuf"
                    and senc == "protobuf"):
                decoders[ch.id] = _ChannelDecoder(info)
                decoders[ch.id].sink = on_block
                decoders[ch.id].drop = set((drop or {}).get(ch.topic, ()))
                decoders[ch.id].capacity = int(counts.get(ch.id, 0))
        if on_channel is not None:
            on_channel(info)

    workers = max(1, min(4, os.cpu_count() or 1))
    pool = None
    if workers > 1 and size > (4 << 20):
        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(workers, thread_name_prefix="fswlog-mcap-read")
    from collections import deque

    pending: deque = deque()
    sync_mode = False
    state = {"nchunks": 0, "last": None, "loose": 0}

    def done_chunk(t1: int) -> None:
        state["nchunks"] += 1
        state["last"] = t1 if state["last"] is None else max(state["last"], t1)

    def finish_one() -> None:
        nonlocal sync_mode
        body, where, fut = pending.popleft()
        t1, items, data = fut.result()
        if on_chunk is not None:
            on_chunk(body, data)
        if items is None:  # schemas/channels inside: decode in order from here on
            sync_mode = True
            _apply_items(_decode_chunk_records(data, decoders, on_record, skipped),
                         decoders, unknown_counts)
            done_chunk(t1)
            rest = list(pending)
            pending.clear()
            for b, w, fu in rest:
                fu.cancel()
                _t0, t1b, d = _chunk_data(b, w)
                if on_chunk is not None:
                    on_chunk(b, d)
                _apply_items(_decode_chunk_records(d, decoders, on_record, skipped),
                             decoders, unknown_counts)
                done_chunk(t1b)
            return
        _apply_items(items, decoders, unknown_counts)
        done_chunk(t1)

    def drain() -> None:
        while pending:
            finish_one()

    while True:
        hdr = f.read(9)
        if len(hdr) == 0:
            truncated_at = pos
            break
        if len(hdr) < 9:
            truncated_at = pos
            break
        op = hdr[0]
        (length,) = struct.unpack_from("<Q", hdr, 1)
        if op == 0x89 and hdr[:8] == MAGIC[:8]:
            break
        if length > size - pos - 9:
            truncated_at = pos
            break
        body = f.read(length)
        if len(body) < length:
            truncated_at = pos
            break
        crc_before = crc
        if not in_summary:
            crc = zlib.crc32(body, zlib.crc32(hdr, crc))
        where = f"record at byte {pos}"
        try:
            if op in (OP_SCHEMA, OP_CHANNEL):
                on_record(op, body)
            elif op == OP_CHUNK:
                if pool is None or sync_mode:
                    drain()
                    _t0, t1, data = _chunk_data(body, where)
                    if on_chunk is not None:
                        on_chunk(body, data)
                    _apply_items(_decode_chunk_records(data, decoders, on_record, skipped),
                                 decoders, unknown_counts)
                    done_chunk(t1)
                else:
                    pending.append((body, where, pool.submit(_chunk_job, body, where,
                                                             decoders, skipped)))
                    while len(pending) > 2 * workers:
                        finish_one()
            elif op == OP_MESSAGE and not in_summary:
                state["loose"] += 1
                if on_chunk is not None:
                    on_chunk(None, body)  # a message outside any chunk
                (ch,) = struct.unpack_from("<H", body, 0)
                dec = decoders.get(ch)
                if dec is None:
                    if ch not in skipped:
                        unknown_counts[ch] = unknown_counts.get(ch, 0) + 1
                else:
                    (lt,) = struct.unpack_from("<Q", body, 6)
                    dec.add_slow(lt, body[_MSG_HEADER - 9:])
            elif op == OP_METADATA:
                m = Metadata.read(ReadDataStream(_BytesIO(body)))
                metadata[m.name] = dict(m.metadata)
                if on_metadata is not None:
                    drain()  # blocks before the record are delivered first
                    on_metadata(m.name, dict(m.metadata))
            elif op == OP_ATTACHMENT:
                a = Attachment.read(ReadDataStream(_BytesIO(body)))
                attachments.append((a.name, a.media_type, len(a.data)))
            elif op == OP_DATA_END:
                (dcrc,) = struct.unpack_from("<I", body, 0)
                if dcrc != 0 and dcrc != crc_before:
                    raise McapError("data section CRC mismatch: the file is corrupt",
                                    where=where)
                in_summary = True
            elif op == OP_FOOTER:
                saw_footer = True
        except McapError:
            raise
        except (struct.error, UnicodeDecodeError, ValueError, IndexError, KeyError) as err:
            raise McapError(f"malformed record (opcode 0x{op:02x}): {err}", where=where) from err
        pos += 9 + length
        if saw_footer:
            tail = f.read(8)
            if tail != MAGIC:
                if MAGIC.startswith(tail):
                    truncated_at = pos + len(tail)
                    warn(f"truncated at byte {pos + len(tail)}: the closing magic bytes are "
                         "incomplete; all records were read", path=p)
                else:
                    raise McapError("footer is not followed by the closing magic bytes",
                                    where=f"byte {pos}")
            break
    drain()
    if pool is not None:
        pool.shutdown()
    nchunks, last_good_time = state["nchunks"], state["last"]
    if (truncated_at is not None or not saw_footer) and nchunks == 0 and not state["loose"]:
        raise McapError(f"is truncated at byte {truncated_at if truncated_at is not None else pos}"
                        " before any complete data (no chunk, no message)")
    if (truncated_at is not None or not saw_footer) and not saw_footer:
        if in_summary:
            lost = "; every data record was read (only the summary or footer is missing)"
        else:
            lost = "" if last_good_time is None else (
                f"; data after log time {last_good_time / 1e9:.6f} s is lost")
        warn(f"truncated at byte {truncated_at if truncated_at is not None else pos} "
             f"(no footer): kept {nchunks} complete chunk(s){lost}", path=p)
        truncated_at = truncated_at if truncated_at is not None else pos
    columns: dict[str, dict[str, np.ndarray]] = {}
    text_columns: dict[str, list[list[str]]] = {}
    for cid, dec in decoders.items():
        topic = channels[cid].topic
        if dec.text:
            if dec.text_rows:
                text_columns[topic] = dec.text_rows
                columns[topic] = {"log_time_ns": np.array(dec.text_times, dtype=np.uint64)}
            continue
        res = dec.result()
        if res:
            columns[topic] = res
    unknown = {channels[c].topic if c in channels else f"channel {c}": n
               for c, n in unknown_counts.items()}
    return McapContents(path=p, channels=channels, columns=columns, text_columns=text_columns,
                        metadata=metadata, attachments=attachments, unknown=unknown,
                        truncated_at=truncated_at, chunks=nchunks, size_bytes=size)


def _summary_counts(f: IO[bytes], size: int) -> dict[int, int]:
    """Per-channel message counts from the Statistics record of the summary (to
    preallocate); empty when the file has no (valid) footer or statistics."""
    try:
        if size < 8 + 37 + 8:
            return {}
        f.seek(size - 8 - 29)
        foot = f.read(29 + 8)
        if foot[-8:] != MAGIC or foot[0] != OP_FOOTER:
            return {}
        summary_start, _so_start = struct.unpack_from("<QQ", foot, 9)
        (summary_crc,) = struct.unpack_from("<I", foot, 25)
        if not summary_start or summary_start >= size - 8 - 29:
            return {}
        f.seek(summary_start)
        data = f.read(size - 8 - 29 - summary_start)
        if summary_crc and zlib.crc32(foot[:25], zlib.crc32(data)) != summary_crc:
            return {}  # a damaged summary is not trusted for allocation sizes
        pos = 0
        while pos + 9 <= len(data):
            op = data[pos]
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            if op == OP_STATISTICS:
                body = data[pos + 9: pos + 9 + length]
                (total,) = struct.unpack_from("<Q", body, 0)
                (n_bytes,) = struct.unpack_from("<I", body, 42)
                out = {}
                for i in range(n_bytes // 10):
                    cid, cnt = struct.unpack_from("<HQ", body, 46 + 10 * i)
                    if cnt <= total and cnt < (1 << 34):
                        out[cid] = cnt
                return out
            pos += 9 + length
    except (OSError, struct.error, ValueError):
        return {}
    return {}


class _BytesIO:
    """Minimal reader over bytes for mcap's ReadDataStream."""

    __slots__ = ("_b", "_i")

    def __init__(self, b: bytes) -> None:
        self._b = b
        self._i = 0

    def read(self, n: int = -1) -> bytes:
        if n < 0:
            n = len(self._b) - self._i
        out = self._b[self._i:self._i + n]
        if len(out) < n:
            raise McapError("record shorter than its fields")
        self._i += n
        return out


def _decompress(comp: str, raw: bytes, usize: int, where: str) -> bytes:
    try:
        if comp == "":
            return raw
        if comp == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompress(raw, max_output_size=usize)
        if comp == "lz4":
            import lz4.frame

            return lz4.frame.decompress(raw)
    except McapError:
        raise
    except Exception as err:  # noqa: BLE001 - zstd/lz4 raise their own error types
        raise McapError(f"cannot decompress {comp} chunk ({err}): the file is corrupt",
                        where=where) from err
    raise McapError(f"unsupported chunk compression {comp!r}", where=where)
