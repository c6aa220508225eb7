"""Reading an MCAP file into numpy columns (:func:`read`), or streaming it block by
block through named hooks (:func:`scan`).

The records are walked linearly (:func:`~fswlog.mcap.records.iter_records`) with chunk
and data-section CRC validation; on a file of more than a few MiB (and unless
:func:`fswlog.mcap.pipeline.set_threads` turned the threads off) the next records are
read ahead on a thread, chunks are decompressed, CRC-checked and decoded on worker
threads and the data-section CRC runs on its own thread, everything applied in file
order: the values and the errors are those of the serial walk. A file that ends early
keeps every complete chunk and says what was lost.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import IO, TypeVar

import numpy as np
from mcap.records import Attachment, Channel, Metadata, Schema

from ..errors import McapError, warn
from ..progress import task as progress_task
from . import pipeline
from .chunks import chunk_data, message_counts
from .decode import (
    FSWLOG_SCHEMAS,
    Block,
    ChannelDecoder,
    ChannelInfo,
    Item,
    apply_items,
    decode_chunk_records,
)
from .layout import MESSAGE_HEADER_SIZE
from .pipeline import RunningCrc
from .records import (
    MAGIC,
    SUMMARY_OPCODES,
    Footer,
    Opcode,
    RawRecord,
    ShortRecordError,
    iter_buffer_records,
    iter_records,
    parse,
    read_footer,
)


@dataclass(frozen=True, slots=True)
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


class ScanHooks:
    """What :func:`scan` hands over while it walks a file; override what you need.

    Every method is called in file order. Call :meth:`stop` from any of them to end the
    scan there (then :func:`scan` returns None).
    """

    stopped: bool = False

    #: True: every chunk's per-channel message counts
    #: (:func:`~fswlog.mcap.chunks.message_counts`) go to :meth:`chunk_counts` before
    #: :meth:`chunk`, computed on the reader's worker threads (for
    #: :meth:`fswlog.mcap.Writer.add_raw_chunk`, which then does not walk the chunk).
    want_counts: bool = False

    def stop(self) -> None:
        """End the scan after the current call."""
        self.stopped = True

    def channel(self, info: ChannelInfo) -> None:
        """A Channel record, as it is met."""

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """A Metadata record; every block before it was delivered first."""

    def chunk_record(self, offset: int) -> None:
        """The byte offset of the Chunk record whose :meth:`chunk` and blocks come next
        (for :func:`read_chunks`)."""

    def chunk_counts(self, counts: dict[int, int]) -> None:
        """Channel → Message records of the chunk whose :meth:`chunk` comes next (only
        when :attr:`want_counts` is set; not for a Message record outside any chunk)."""

    def chunk(self, body: bytes | None, data: bytes) -> None:
        """A CRC-checked Chunk record (*body* after opcode and length; *data* its
        decompressed records), before its blocks; ``body=None`` for a Message record
        outside any chunk (*data* is that record's body)."""

    def block(self, topic: str, columns: Block) -> None:
        """Decoded columns of a run of messages of *topic* (views into the chunk: copy
        what you keep)."""

    def text(self, topic: str, log_time_ns: int, values: list[str]) -> None:
        """One message of an ``fswlog.ExtraTextSample`` channel."""

    def attachment(self, record: Attachment) -> None:
        """A CRC-checked Attachment record (every block before it was delivered first)."""


def read(path: str | os.PathLike[str], *, topics: set[str] | None = None,
         drop: dict[str, set[str]] | None = None,
         fields: dict[str, set[str]] | None = None) -> McapContents:
    """Read an MCAP file: every fswlog channel into numpy columns, the metadata, the
    attachment list. *topics* limits the channels decoded; *drop* names fields per topic
    not to decode (to save memory); *fields* names, per topic, the only fields to decode
    (``log_time_ns`` always is; a topic not named decodes every field).

    The records are walked linearly with chunk and data-section CRC validation. A file
    that ends early (truncated, no footer) keeps every complete chunk; the loss is
    reported with a :class:`~fswlog.errors.FswlogWarning` and ``truncated_at``.

    Raises
    ------
    McapError
        Not an MCAP file, a CRC mismatch, a malformed record, an unknown compression.
    """
    out = _with_file(path, lambda f, p: _Scan(f, p, topics, None, drop, fields).run())
    assert out is not None  # only hooks stop a scan
    return out


def scan(path: str | os.PathLike[str], hooks: ScanHooks, *,
         topics: set[str] | None = None,
         fields: dict[str, set[str]] | None = None) -> McapContents | None:
    """Stream an MCAP file: like :func:`read`, but every decoded block goes to
    ``hooks.block`` in file order instead of being kept (constant memory), and the
    channels, metadata and chunks to the other :class:`ScanHooks` methods as they are
    met. *fields* selects the fields decoded per topic, as in :func:`read` (a block
    then holds ``log_time_ns`` and those of them its messages have). Returns the
    contents without columns, or None when the hooks stopped the scan.

    Raises
    ------
    McapError
        As :func:`read`.
    """
    return _with_file(path, lambda f, p: _Scan(f, p, topics, hooks, None, fields).run())


def read_chunks(path: str | os.PathLike[str], offsets: list[int],
                channels: list[ChannelInfo], fields: dict[str, set[str]] | None = None,
                ) -> list[list[tuple[str, Block]]]:
    """Decode the Chunk records at *offsets* (as :meth:`ScanHooks.chunk_record` gave
    them during a :func:`scan` of the same file): per offset, the blocks of the
    *channels* (fswlog schemas) it holds, in order, as ``(topic, columns)`` with the
    columns copied; *fields* selects fields per topic as in :func:`read`. Each chunk's
    CRC is checked; nothing else of the file is read.

    Raises
    ------
    McapError
        An offset that is not a Chunk record, a CRC mismatch, an undecodable message.
    """
    p = os.fspath(path)
    sel = fields or {}

    def run(f: IO[bytes], _p: str) -> list[list[tuple[str, Block]]]:
        size = os.fstat(f.fileno()).st_size
        out: list[list[tuple[str, Block]]] = []
        for off in offsets:
            got: list[tuple[str, Block]] = []
            decoders: dict[int, ChannelDecoder] = {}
            for info in channels:
                dec = ChannelDecoder(info)
                if info.topic in sel:
                    dec.keep = set(sel[info.topic])
                dec.sink = lambda topic, cols, got=got: got.append(
                    (topic, {k: np.array(v) for k, v in cols.items()}))
                decoders[info.id] = dec
            f.seek(off)
            head = f.read(9)
            if len(head) < 9 or head[0] != Opcode.CHUNK:
                raise McapError("no Chunk record here", where=f"byte {off}")
            (length,) = struct.unpack_from("<Q", head, 1)
            body = f.read(length)
            if len(body) != length:
                raise McapError("the Chunk record runs past the end of the file",
                                where=f"byte {off}")
            _h, data = chunk_data(body, f"chunk at byte {off}", size)
            items = decode_chunk_records(data, decoders, on_definition=lambda _o, _b: True)
            apply_items(items or [], decoders, {}, lambda: False)
            out.append(got)
        return out

    return _with_file(p, run)


T = TypeVar("T")


class _Attachments(ScanHooks):
    def __init__(self) -> None:
        self.found: list[Attachment] = []

    def attachment(self, record: Attachment) -> None:
        self.found.append(record)


def read_attachments(path: str | os.PathLike[str]) -> list[Attachment]:
    """The CRC-checked attachments of an MCAP file, in file order (no channel is
    decoded). Raises :class:`~fswlog.errors.McapError` as :func:`read`."""
    hooks = _Attachments()
    scan(path, hooks, topics=set())
    return hooks.found


def _with_file(path: str | os.PathLike[str], fn: Callable[[IO[bytes], str], T]) -> T:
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


_ChunkResult = tuple[int, list[Item] | None, bytes, dict[int, int] | None]


def _chunk_job(body: bytes, where: str, file_size: int, decoders: dict[int, ChannelDecoder],
               skipped: set[int], counts: bool) -> _ChunkResult:
    """Decompress and decode one chunk on a worker thread: (end time, items or None
    when the chunk defines schemas or channels, data, its message counts if *counts*)."""
    try:
        head, data = chunk_data(body, where, file_size)
    except (struct.error, UnicodeDecodeError, IndexError) as err:
        raise McapError(f"malformed chunk record: {err}", where=where) from err
    items = decode_chunk_records(data, dict(decoders), skipped)
    return head.end_time_ns, items, data, message_counts(data) if counts else None


class _Scan:
    """One pass over a file: the records met so far, the channel decoders, the chunks
    being decoded on worker threads."""

    def __init__(self, f: IO[bytes], path: str, topics: set[str] | None,
                 hooks: ScanHooks | None, drop: dict[str, set[str]] | None,
                 fields: dict[str, set[str]] | None = None) -> None:
        self.f, self.path, self.topics, self.hooks = f, path, topics, hooks
        self.drop = drop or {}
        self.fields = fields or {}
        self.size = os.fstat(f.fileno()).st_size
        self.counts: dict[int, int] = {}
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.decoders: dict[int, ChannelDecoder] = {}
        self.unknown_counts: dict[int, int] = {}
        self.skipped: set[int] = set()
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: list[tuple[str, str, int]] = []
        self.crc = RunningCrc(threaded=False)  # the data section's, so far
        self.in_summary = False
        self.saw_footer = False
        self.footer: Footer | None = None  # the Footer the file ends with, if any
        self.summary_from: int | None = None  # where the summary section starts
        self.summary_crc = 0
        self.records = 0
        self.truncated_at: int | None = None
        self.nchunks = 0
        self.last_time: int | None = None
        self.loose = 0
        self.workers = min(4, pipeline.threads())
        self.pool: ThreadPoolExecutor | None = None
        self.pending: deque[tuple[bytes, str, Future[_ChunkResult], int]] = deque()
        self.sync_mode = False  # a chunk defined channels: decode in order from then on

    def stopped(self) -> bool:
        return self.hooks is not None and self.hooks.stopped

    def run(self) -> McapContents | None:
        head = self.f.read(8)
        if len(head) < 8 or head != MAGIC:
            if self.size == 0:
                raise McapError("is empty (0 bytes), not an MCAP file")
            raise McapError("is not an MCAP file (bad magic bytes at byte 0)")
        self.footer = read_footer(self.f, self.size)
        if self.hooks is None:
            self.counts = _summary_counts(self.f, self.size, self.footer)
        self.f.seek(8)
        threaded = self.workers > 1 and self.size > pipeline.THREADED_MIN_FILE_BYTES
        self.crc = RunningCrc(zlib.crc32(head), threaded=threaded)
        if threaded:
            self.pool = ThreadPoolExecutor(self.workers, thread_name_prefix="fswlog-mcap-read")
        walker = iter_records(self.f, self.size)
        records = pipeline.ReadAhead(walker, lambda r: len(r.body)) if threaded else None
        try:
            done = 0
            with progress_task(f"reading {os.path.basename(self.path)}", self.size) as bar:
                for rec in walker if records is None else records:
                    try:
                        self.record(rec)
                    except McapError:
                        self.drain()  # what a chunk before says comes first
                        if self.stopped():
                            return None
                        raise
                    bar.update(rec.end - done)
                    done = rec.end
                    if self.stopped():
                        return None
                    if self.saw_footer:
                        end = rec.end
                        self.drain()  # what a chunk before says comes first
                        if self.stopped():
                            return None
                        self.closing_magic(end)
                        break
                else:
                    end = walker.pos
                    if self.footer is not None:
                        self.drain()  # what a chunk before says comes first
                        if self.stopped():
                            return None
                        raise McapError(
                            "the records do not walk to the footer: "
                            + ("a record length runs past the end of the file" if walker.cut
                               else "the records stop") + " although the file ends with a "
                            f"footer (byte {self.footer.offset}) and the closing magic: the "
                            "file is corrupt, not truncated", where=f"record at byte {end}")
                    if walker.tail[:8] != MAGIC or len(walker.tail) < 9:
                        self.truncated_at = end  # the records end without a closing magic
            self.drain()
            if self.stopped():
                return None
        finally:
            if records is not None:
                records.close()
            self.crc.close()
            if self.pool is not None:
                for _b, _w, fut, _o in self.pending:
                    fut.cancel()
                self.pool.shutdown()
        return self.contents(end)

    def record(self, rec: RawRecord) -> None:
        op, body, where = rec.opcode, rec.body, rec.where
        crc_before = 0
        if not self.in_summary:
            if op == Opcode.DATA_END:
                crc_before = self.crc.value()
            self.crc.update(rec.header, rec.body)
        elif op != Opcode.FOOTER:
            self.summary_crc = zlib.crc32(rec.body, zlib.crc32(rec.header, self.summary_crc))
        self.records += 1
        if self.records == 1 and op != Opcode.HEADER:
            raise McapError("the first record is not a Header record: the file is corrupt",
                            where=where)
        if self.in_summary and op not in SUMMARY_OPCODES:
            raise McapError(f"a record with opcode 0x{op:02x} in the summary section: the "
                            "file is corrupt", where=where)
        try:
            if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                self.definition(op, body)
            elif op == Opcode.CHUNK:
                self.chunk(body, where, rec.offset)
            elif op == Opcode.MESSAGE and not self.in_summary:
                self.message(body)
            elif op == Opcode.METADATA:
                m = parse(Metadata, body)
                self.metadata[m.name] = dict(m.metadata)
                if self.hooks is not None:
                    self.drain()  # blocks before the record are delivered first
                    if not self.stopped():
                        self.hooks.metadata(m.name, dict(m.metadata))
            elif op == Opcode.ATTACHMENT:
                a = parse(Attachment, body)
                (stored,) = struct.unpack_from("<I", body, len(body) - 4)
                if stored and zlib.crc32(body[:-4]) != stored:
                    raise McapError(f"attachment {a.name!r} CRC mismatch: the file is corrupt",
                                    where=where)
                self.attachments.append((a.name, a.media_type, len(a.data)))
                if self.hooks is not None:
                    self.drain()
                    if not self.stopped():
                        self.hooks.attachment(a)
            elif op == Opcode.DATA_END:
                (dcrc,) = struct.unpack_from("<I", body, 0)
                if dcrc != 0 and dcrc != crc_before:
                    raise McapError("data section CRC mismatch: the file is corrupt",
                                    where=where)
                self.in_summary = True
                self.summary_from = rec.end
            elif op == Opcode.FOOTER:
                self.footer_record(rec)
                self.saw_footer = True
        except ShortRecordError as err:
            raise McapError(f"malformed record (opcode 0x{op:02x}): {err.message}",
                            where=where) from err
        except McapError:
            raise
        except (struct.error, UnicodeDecodeError, ValueError, IndexError, KeyError) as err:
            raise McapError(f"malformed record (opcode 0x{op:02x}): {err}", where=where) from err

    def footer_record(self, rec: RawRecord) -> None:
        """The Footer: a Data End before it, its summary offset and CRC."""
        if self.summary_from is None:
            raise McapError("footer without a Data End record before it: the file is corrupt",
                            where=rec.where)
        start, _offsets, crc = struct.unpack_from("<QQI", rec.body, 0)
        if start not in (0, self.summary_from) or (start == 0) != (rec.offset
                                                                 == self.summary_from):
            raise McapError(f"the footer's summary_start {start} does not point at the "
                            f"summary section (byte {self.summary_from}): the file is "
                            "corrupt", where=rec.where)
        if crc and zlib.crc32(rec.body[:16], zlib.crc32(rec.header, self.summary_crc)) != crc:
            raise McapError("summary CRC mismatch: the file is corrupt", where=rec.where)

    def closing_magic(self, pos: int) -> None:
        """After the footer: the closing magic, or what is left of it."""
        self.f.seek(pos)  # the read-ahead may have read on
        tail = self.f.read(8)
        if tail == MAGIC and pos + 8 != self.size:
            raise McapError(f"{self.size - pos - 8} byte(s) after the closing magic bytes: "
                            "the file is corrupt", where=f"byte {pos + 8}")
        if tail != MAGIC:
            if MAGIC.startswith(tail):
                self.truncated_at = pos + len(tail)
                warn(f"truncated at byte {pos + len(tail)}: the closing magic bytes are "
                     "incomplete; all records were read", path=self.path)
            else:
                raise McapError("footer is not followed by the closing magic bytes",
                                where=f"byte {pos}")

    def definition(self, op: int, body: bytes) -> bool:
        """A Schema or Channel record (also inside a chunk); False once stopped."""
        if op == Opcode.SCHEMA:
            sch = parse(Schema, body)
            self.schemas.setdefault(sch.id, (sch.name, sch.encoding))
        else:
            ch = parse(Channel, body)
            if ch.id not in self.channels:
                self.register_channel(ch)
        return not self.stopped()

    def register_channel(self, ch: Channel) -> None:
        sname, senc = self.schemas.get(ch.schema_id, ("", ""))
        info = ChannelInfo(ch.id, ch.topic, sname, senc, ch.message_encoding, dict(ch.metadata),
                           ch.schema_id)
        self.channels[ch.id] = info
        if self.topics is not None and ch.topic not in self.topics:
            self.skipped.add(ch.id)
        elif (sname in FSWLOG_SCHEMAS and info.message_encoding == "protobuf"
                and senc == "protobuf"):
            dec = ChannelDecoder(info)
            if self.hooks is not None:
                dec.sink, dec.text_sink = self.hooks.block, self.hooks.text
            dec.drop = set(self.drop.get(ch.topic, ()))
            if ch.topic in self.fields:
                dec.keep = set(self.fields[ch.topic])
            dec.capacity = int(self.counts.get(ch.id, 0))
            self.decoders[ch.id] = dec
        if self.hooks is not None:
            self.hooks.channel(info)

    def chunk(self, body: bytes, where: str, offset: int) -> None:
        if self.pool is None or self.sync_mode:
            self.drain()
            if self.stopped():
                return
            head, data = chunk_data(body, where, self.size)
            self.apply_chunk(body, data, head.end_time_ns, offset=offset)
        else:
            self.pending.append((body, where, self.pool.submit(
                _chunk_job, body, where, self.size, self.decoders, self.skipped,
                self.hooks is not None and self.hooks.want_counts), offset))
            while len(self.pending) > 2 * self.workers and not self.stopped():
                self.finish_one()

    def apply_chunk(self, body: bytes, data: bytes, end_time: int,
                    items: list[Item] | None = None, *, offset: int,
                    counts: dict[int, int] | None = None) -> None:
        """Deliver one decompressed chunk (decoding it here unless *items* are given;
        counting its messages here unless *counts* are given and the hooks want them)."""
        if self.hooks is not None:
            self.hooks.chunk_record(offset)
            if self.hooks.want_counts:
                self.hooks.chunk_counts(message_counts(data) if counts is None else counts)
            self.hooks.chunk(body, data)
            if self.stopped():
                return
        if items is None:
            items = decode_chunk_records(data, self.decoders, self.skipped, self.definition)
            if items is None or self.stopped():
                return
        apply_items(items, self.decoders, self.unknown_counts, self.stopped)
        self.nchunks += 1
        self.last_time = end_time if self.last_time is None else max(self.last_time, end_time)

    def finish_one(self) -> None:
        body, _where, fut, offset = self.pending.popleft()
        t1, items, data, counts = fut.result()
        if items is not None:
            self.apply_chunk(body, data, t1, items, offset=offset, counts=counts)
            return
        # schemas or channels inside: decode in order from here on
        self.sync_mode = True
        self.apply_chunk(body, data, t1, offset=offset, counts=counts)
        rest = list(self.pending)
        self.pending.clear()
        for _b, _w, fu, _o in rest:
            fu.cancel()
        for b, w, _fu, o in rest:
            if self.stopped():
                return
            head, d = chunk_data(b, w, self.size)
            self.apply_chunk(b, d, head.end_time_ns, offset=o)

    def drain(self) -> None:
        while self.pending and not self.stopped():
            self.finish_one()

    def message(self, body: bytes) -> None:
        """A Message record outside any chunk."""
        self.loose += 1
        if self.hooks is not None:
            self.hooks.chunk(None, body)
            if self.stopped():
                return
        (ch,) = struct.unpack_from("<H", body, 0)
        dec = self.decoders.get(ch)
        if dec is None:
            if ch not in self.skipped:
                self.unknown_counts[ch] = self.unknown_counts.get(ch, 0) + 1
        else:
            (lt,) = struct.unpack_from("<Q", body, 6)
            dec.add_slow(lt, body[MESSAGE_HEADER_SIZE - 9:])

    def contents(self, pos: int) -> McapContents:
        """The end of the file: report a truncation, collect the columns."""
        truncated_at = self.truncated_at
        if (truncated_at is not None or not self.saw_footer) and self.nchunks == 0 \
                and not self.loose:
            at = truncated_at if truncated_at is not None else pos
            raise McapError(f"is truncated at byte {at} before any complete data (no chunk, "
                            "no message)")
        columns: dict[str, dict[str, np.ndarray]] = {}
        text_columns: dict[str, list[list[str]]] = {}
        for cid, dec in self.decoders.items():
            topic = self.channels[cid].topic
            if dec.text:
                if dec.text_rows:
                    text_columns[topic] = dec.text_rows
                    columns[topic] = {"log_time_ns": np.array(dec.text_times, dtype=np.uint64)}
                continue
            res = dec.result()
            if res:
                columns[topic] = res
        if not self.saw_footer:
            if self.in_summary:
                lost = "; every data record was read (only the summary or footer is missing)"
            else:
                lost = loss_text({t: int(c["log_time_ns"][-1]) for t, c in columns.items()
                                  if len(c["log_time_ns"])}, self.last_time)
            at = truncated_at if truncated_at is not None else pos
            warn(f"truncated at byte {at} (no footer): kept {self.nchunks} complete "
                 f"chunk(s){lost}", path=self.path)
            truncated_at = at
        unknown = {self.channels[c].topic if c in self.channels else f"channel {c}": n
                   for c, n in self.unknown_counts.items()}
        return McapContents(path=self.path, channels=self.channels, columns=columns,
                            text_columns=text_columns, metadata=self.metadata,
                            attachments=self.attachments, unknown=unknown,
                            truncated_at=truncated_at, chunks=self.nchunks,
                            size_bytes=self.size)


def loss_text(last_ns: dict[str, int], overall_ns: int | None) -> str:
    """``"; data after log time … is lost"`` for a file cut short: per channel, from the
    last log time kept of each (*last_ns*, topic → [ns]), else the last chunk's end
    (*overall_ns*); ``""`` when nothing was kept."""
    if last_ns:
        per = ", ".join(f"{t / 1e9:.9g} s on {topic}" for topic, t in sorted(last_ns.items()))
        return f"; data after log time {per} is lost"
    if overall_ns is None:
        return ""
    return f"; data after log time {overall_ns / 1e9:.9g} s is lost"


def _summary_counts(f: IO[bytes], size: int, footer: Footer | None) -> dict[int, int]:
    """Per-channel message counts from the Statistics record of the summary (to
    preallocate, at most one message per 8 bytes of the file); empty when the file has
    no (valid) footer or statistics."""
    try:
        if footer is None or not footer.summary_start or footer.summary_start >= footer.offset:
            return {}
        f.seek(footer.summary_start)
        data = f.read(footer.offset - footer.summary_start)
        f.seek(footer.offset)
        foot = f.read(25)
        if footer.summary_crc and zlib.crc32(foot, zlib.crc32(data)) != footer.summary_crc:
            return {}  # a damaged summary is not trusted for allocation sizes
        for op, start, length in iter_buffer_records(data):
            if op == Opcode.STATISTICS:
                body = data[start: start + length]
                (total,) = struct.unpack_from("<Q", body, 0)
                (n_bytes,) = struct.unpack_from("<I", body, 42)
                out = {}
                for i in range(n_bytes // 10):
                    cid, cnt = struct.unpack_from("<HQ", body, 46 + 10 * i)
                    if cnt <= total and cnt <= size // 8:
                        out[cid] = cnt
                return out
    except (OSError, struct.error, ValueError):
        return {}
    return {}
