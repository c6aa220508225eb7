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

from . import mcapio
from .errors import InputError, McapError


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
    from mcap.data_stream import ReadDataStream
    from mcap.records import Attachment, Metadata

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
    with f, mcapio.atomic_output(output, force=force) as out:
        head = f.read(8)
        if head != mcapio.MAGIC:
            raise McapError("is not an MCAP file (bad magic bytes at byte 0)"
                            if size else "is empty (0 bytes), not an MCAP file", path=in_path)
        w = mcapio.Writer(out, library="fswlog repair")
        pos = 8
        saw_footer = False
        seen_schema: set[int] = set()
        seen_channel: set[int] = set()
        in_summary = False
        while True:
            hdr = f.read(9)
            if len(hdr) < 9 or hdr[:8] == mcapio.MAGIC[:8]:
                if len(hdr) < 9 and not saw_footer:
                    res.truncated_at = pos
                break
            op = hdr[0]
            (length,) = struct.unpack_from("<Q", hdr, 1)
            if length > size - pos - 9:
                res.truncated_at = pos
                break
            body = f.read(length)
            where = f"record at byte {pos}"
            pos += 9 + length
            try:
                if op == mcapio.OP_DATA_END:
                    in_summary = True
                elif op == mcapio.OP_FOOTER:
                    saw_footer = True
                elif op in (mcapio.OP_SCHEMA, mcapio.OP_CHANNEL):
                    _copy_definition(op, body, w, seen_schema, seen_channel)
                elif in_summary:
                    continue
                elif op == mcapio.OP_CHUNK:
                    try:
                        t0, t1, data = mcapio._chunk_data(body, where)
                    except McapError as err:
                        res.dropped.append(f"{where}: {err.message}")
                        continue
                    _define_inside(data, w, seen_schema, seen_channel)
                    before = sum(w._counts.values())
                    w.add_raw_chunk(body, data)
                    res.kept_messages += sum(w._counts.values()) - before
                    res.kept_chunks += 1
                    res.last_log_time_ns = max(res.last_log_time_ns or 0, t1)
                elif op == mcapio.OP_MESSAGE:
                    w.add_raw_message(body)
                    res.kept_messages += 1
                elif op == mcapio.OP_METADATA:
                    m = Metadata.read(ReadDataStream(mcapio._BytesIO(body)))
                    w.add_metadata(m.name, dict(m.metadata))
                    res.kept_metadata += 1
                elif op == mcapio.OP_ATTACHMENT:
                    a = Attachment.read(ReadDataStream(mcapio._BytesIO(body)))
                    if zlib.crc32(body[:-4]) != struct.unpack_from("<I", body, len(body) - 4)[0] \
                            and struct.unpack_from("<I", body, len(body) - 4)[0] != 0:
                        res.dropped.append(f"{where}: attachment {a.name!r} failed its CRC")
                        continue
                    w.add_attachment(a.name, a.data, media_type=a.media_type,
                                     log_time=a.log_time, create_time=a.create_time)
                    res.kept_attachments += 1
            except (struct.error, UnicodeDecodeError, ValueError, McapError) as err:
                res.dropped.append(f"{where}: malformed record (opcode 0x{op:02x}): {err}")
        if res.kept_chunks == 0 and res.kept_messages == 0 and not seen_channel:
            raise McapError(f"nothing to recover: no complete record after the header "
                            f"(the file ends at byte {size})", path=in_path)
        res.intact = saw_footer and not res.dropped and res.truncated_at is None
        w.finish()
    return res


def _define_inside(data: bytes, w: mcapio.Writer, seen_schema: set[int],
                   seen_channel: set[int]) -> None:
    """Schemas and channels declared inside a chunk (other writers do that) are also
    declared outside it, before the chunk, so the summary lists them."""
    pos = 0
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if op in (mcapio.OP_SCHEMA, mcapio.OP_CHANNEL):
            _copy_definition(op, data[pos + 9: pos + 9 + length], w, seen_schema,
                             seen_channel)
        pos += 9 + length


def _copy_definition(op: int, body: bytes, w: mcapio.Writer, seen_schema: set[int],
                     seen_channel: set[int]) -> None:
    """Declare a Schema or Channel record in the output once, with its own id."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Schema

    if op == mcapio.OP_SCHEMA:
        s = Schema.read(ReadDataStream(mcapio._BytesIO(body)))
        if s.id not in seen_schema:
            seen_schema.add(s.id)
            w.add_schema(s.name, s.data, s.encoding, id=s.id)
    else:
        c = Channel.read(ReadDataStream(mcapio._BytesIO(body)))
        if c.id not in seen_channel:
            seen_channel.add(c.id)
            w.add_channel(c.topic, c.schema_id, metadata=dict(c.metadata),
                          message_encoding=c.message_encoding, id=c.id)
