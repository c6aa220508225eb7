"""Repair an MCAP file that a crash or a dropped link cut short: keep every complete,
CRC-valid record and write a valid file with a fresh summary, saying what was lost.

Works on any MCAP file (not only fswlog's): schemas, channels, complete chunks (copied
byte for byte, with new message indexes), loose messages, metadata and attachments are
kept; a chunk whose CRC fails is dropped and reported; everything after the point where
the file ends early is lost.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field

from mcap.records import Attachment, Channel, Metadata, Schema

from . import mcap
from .errors import InputError, McapError
from .mcap import Opcode
from .outputs import atomic_output


@dataclass
class RepairResult:
    """What :func:`repair` kept and lost."""

    output: str
    size_bytes: int
    kept_chunks: int = 0
    kept_messages: int = 0
    kept_metadata: int = 0
    kept_attachments: int = 0
    dropped: list[str] = field(default_factory=list)
    truncated_at: int | None = None
    last_log_time_ns: int | None = None
    intact: bool = False

    def lines(self) -> list[str]:
        out = [f"wrote {self.output}: {self.kept_chunks} chunk(s), {self.kept_messages} "
               f"message(s), {self.kept_metadata} metadata and {self.kept_attachments} "
               "attachment record(s) kept"]
        if self.intact:
            out.append("  the input was intact: nothing was lost")
        if self.truncated_at is not None:
            t = ("" if self.last_log_time_ns is None else
                 f"; data after log time {self.last_log_time_ns / 1e9:.6f} s is lost")
            out.append(f"  the input ends early at byte {self.truncated_at} of "
                       f"{self.size_bytes}{t}")
        out += [f"  dropped: {d}" for d in self.dropped]
        return out


def repair(in_path: str, output: str, *, force: bool = False) -> RepairResult:
    """Write a valid copy of *in_path* to *output* (atomically).

    Raises
    ------
    McapError
        Not an MCAP file, or nothing recoverable (no complete record after the header).
    """
    if os.path.abspath(in_path) == os.path.abspath(output):
        raise InputError("output would overwrite the input", path=output)
    try:
        size = os.path.getsize(in_path)
        f = open(in_path, "rb")
    except IsADirectoryError:
        raise McapError("is a directory, not an MCAP file", path=in_path) from None
    except OSError as err:
        raise McapError(f"cannot read: {err.strerror or err}", path=in_path) from err
    res = RepairResult(output=output, size_bytes=size)
    with f, atomic_output(output, force=force) as out:
        head = f.read(8)
        if head != mcap.MAGIC:
            raise McapError("is not an MCAP file (bad magic bytes at byte 0)"
                            if size else "is empty (0 bytes), not an MCAP file", path=in_path)
        copy = _Copy(mcap.Writer(out, library="fswlog repair"), res)
        walker = mcap.iter_records(f, size)
        for rec in walker:
            try:
                copy.record(rec)
            except (struct.error, UnicodeDecodeError, ValueError, McapError) as err:
                res.dropped.append(f"{rec.where}: malformed record (opcode 0x{rec.opcode:02x}): "
                                   f"{err}")
        if walker.cut or (len(walker.tail) < 9 and not copy.saw_footer):
            res.truncated_at = walker.pos
        if res.kept_chunks == 0 and res.kept_messages == 0 and not copy.channels:
            raise McapError(f"nothing to recover: no complete record after the header "
                            f"(the file ends at byte {size})", path=in_path)
        res.intact = copy.saw_footer and not res.dropped and res.truncated_at is None
        copy.writer.finish()
    return res


class _Copy:
    """Copies the records worth keeping into a writer, counting them in *res*."""

    def __init__(self, writer: mcap.Writer, res: RepairResult) -> None:
        self.writer, self.res = writer, res
        self.schemas: set[int] = set()
        self.channels: set[int] = set()
        self.in_summary = False
        self.saw_footer = False

    def record(self, rec: mcap.RawRecord) -> None:
        op, body, res, w = rec.opcode, rec.body, self.res, self.writer
        if op == Opcode.DATA_END:
            self.in_summary = True
        elif op == Opcode.FOOTER:
            self.saw_footer = True
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            self.definition(op, body)
        elif self.in_summary:
            return
        elif op == Opcode.CHUNK:
            try:
                head, data = mcap.chunk_data(body, rec.where)
            except McapError as err:
                res.dropped.append(f"{rec.where}: {err.message}")
                return
            for inner_op, start, length in mcap.iter_buffer_records(data):
                if inner_op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    # declared outside the chunk too, so the summary lists them
                    self.definition(inner_op, data[start: start + length])
            res.kept_messages += w.add_raw_chunk(body, data)
            res.kept_chunks += 1
            res.last_log_time_ns = max(res.last_log_time_ns or 0, head.end_time_ns)
        elif op == Opcode.MESSAGE:
            w.add_raw_message(body)
            res.kept_messages += 1
        elif op == Opcode.METADATA:
            m = mcap.parse(Metadata, body)
            w.add_metadata(m.name, dict(m.metadata))
            res.kept_metadata += 1
        elif op == Opcode.ATTACHMENT:
            a = mcap.parse(Attachment, body)
            (crc,) = struct.unpack_from("<I", body, len(body) - 4)
            if crc != 0 and zlib.crc32(body[:-4]) != crc:
                res.dropped.append(f"{rec.where}: attachment {a.name!r} failed its CRC")
                return
            w.add_attachment(a.name, a.data, media_type=a.media_type, log_time=a.log_time,
                             create_time=a.create_time)
            res.kept_attachments += 1

    def definition(self, op: int, body: bytes) -> None:
        """Declare a Schema or Channel record in the output once, with its own id."""
        if op == Opcode.SCHEMA:
            s = mcap.parse(Schema, body)
            if s.id not in self.schemas:
                self.schemas.add(s.id)
                self.writer.add_schema(s.name, s.data, s.encoding, id=s.id)
        else:
            c = mcap.parse(Channel, body)
            if c.id not in self.channels:
                self.channels.add(c.id)
                self.writer.add_channel(c.topic, c.schema_id, metadata=dict(c.metadata),
                                        message_encoding=c.message_encoding, id=c.id)
