"""Repair an MCAP file that a crash, a dropped link or a damaged disk left invalid: keep
every complete, CRC-valid record and write a valid file with a fresh summary, naming
every loss.

Works on any MCAP file (not only fswlog's). Two passes over the input: the first checks
every record (chunk, attachment, data-section and summary CRCs, the definitions every
message needs) and decides what is kept; the second copies it (chunks byte for byte,
with new message indexes). Records without a CRC of their own (metadata, messages
outside chunks, attachments without a CRC) are kept only when the data-section CRC
confirms them. A file that ends with a footer but whose records do not walk to it is
corrupt: the walk resumes at the next record the (CRC-valid) summary indexes. The output
passes :func:`fswlog.mcap.validate.validate` before it is renamed into place.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import IO

import numpy as np
from mcap.records import Attachment, Channel, Metadata, Schema

from . import mcap
from .errors import FswlogError, McapError
from .mcap import Opcode
from .mcap.chunks import message_index
from .mcap.reader import loss_text
from .mcap.records import RECORD_HEADER_SIZE, Footer, RawRecord, read_footer
from .mcap.validate import validate
from .outputs import atomic_path, check_not_input


@dataclass
class RepairResult:
    """What :func:`repair` kept and lost: ``dropped`` names every loss by its place,
    ``notes`` every damage that lost nothing (a summary written anew, a corrected chunk
    header, records that could not be verified separately)."""

    output: str
    size_bytes: int
    kept_chunks: int = 0
    kept_messages: int = 0
    kept_metadata: int = 0
    kept_attachments: int = 0
    dropped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    truncated_at: int | None = None
    last_log_time_ns: int | None = None
    last_log_times_ns: dict[str, int] = field(default_factory=dict)  # topic -> [ns]
    summary_only: bool = False  # cut inside the summary: every data record was kept
    intact: bool = False

    def lines(self) -> list[str]:
        out = [f"wrote {self.output}: {self.kept_chunks} chunk(s), {self.kept_messages} "
               f"message(s), {self.kept_metadata} metadata and {self.kept_attachments} "
               "attachment record(s) kept"]
        if self.intact:
            out.append("  the input was intact: nothing was lost")
        if self.truncated_at is not None:
            t = ("; only the summary is lost (written anew): every data record was kept"
                 if self.summary_only else
                 loss_text(self.last_log_times_ns, self.last_log_time_ns))
            out.append(f"  the input ends early at byte {self.truncated_at} of "
                       f"{self.size_bytes}{t}")
        out += [f"  dropped: {d}" for d in self.dropped]
        out += [f"  note: {d}" for d in self.notes]
        return out


def repair(in_path: str, output: str, *, force: bool = False) -> RepairResult:
    """Write a valid copy of *in_path* to *output* (atomically, validated first).

    Raises
    ------
    McapError
        Not an MCAP file, or nothing recoverable (the message names why).
    """
    check_not_input(output, [in_path])
    try:
        size = os.path.getsize(in_path)
        f = open(in_path, "rb")
    except IsADirectoryError:
        raise McapError("is a directory, not an MCAP file", path=in_path) from None
    except OSError as err:
        raise McapError(f"cannot read: {err.strerror or err}", path=in_path) from err
    res = RepairResult(output=output, size_bytes=size)
    with f:
        head = f.read(8)
        if head != mcap.MAGIC:
            raise McapError("is not an MCAP file (bad magic bytes at byte 0)"
                            if size else "is empty (0 bytes), not an MCAP file", path=in_path)
        plan = _Plan(f, size, res)
        plan.check()
        if not plan.keep and (res.dropped or not plan.valid_file):
            why = res.dropped[0] if res.dropped else (
                f"no complete record after the header (the file ends at byte {size})")
            raise McapError(f"nothing to recover: {why}", path=in_path)
        res.intact = (plan.valid_file and not res.dropped and not res.notes
                      and res.truncated_at is None)
        with atomic_path(output, force=force, inputs=[in_path]) as tmp:
            with open(tmp, "xb") as out:
                plan.copy(mcap.Writer(out, library="fswlog repair"))
            try:
                validate(tmp)
            except McapError as err:
                raise FswlogError(f"internal error: the repaired file fails validation "
                                  f"({err.where}: {err.message}); nothing was written, "
                                  "please report it", path=output) from err
    return res


@dataclass
class _Kept:
    """One record to copy: its offset, opcode and (for chunks) a corrected body."""

    offset: int
    opcode: int
    end: int  # the offset after the record
    body: bytes | None = None  # a chunk body whose header times were corrected
    verified: bool = False  # its own CRC passed


class _Plan:
    """Pass 1 (:meth:`check`): which records are kept; pass 2 (:meth:`copy`): write them."""

    def __init__(self, f: IO[bytes], size: int, res: RepairResult) -> None:
        self.f, self.size, self.res = f, size, res
        self.footer: Footer | None = read_footer(f, size)
        self.keep: list[_Kept] = []
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.unverified: list[tuple[int, str]] = []  # records only the data CRC confirms
        self.after_chunk: dict[int, tuple[np.ndarray, np.ndarray]] | None = None
        self.after_dropped = False  # the indexes of a dropped chunk go with it
        self.valid_file = False

    # -- pass 1 ------------------------------------------------------------------------
    def check(self) -> None:
        res = self.res
        crc = zlib.crc32(mcap.MAGIC)
        data_crc_ok: bool | None = None
        in_summary = saw_footer = False
        start = len(mcap.MAGIC)
        resumed = False
        while True:
            self.f.seek(start)
            walker = mcap.iter_records(self.f, self.size, start)
            for rec in walker:
                if in_summary:
                    if rec.opcode == Opcode.FOOTER:
                        saw_footer = True
                        self.footer_record(rec)
                        break
                    continue
                if rec.opcode == Opcode.DATA_END:
                    in_summary = True
                    (stored,) = struct.unpack_from("<I", rec.body, 0) if len(rec.body) >= 4 \
                        else (0,)
                    if stored and not resumed:
                        data_crc_ok = stored == crc
                    elif resumed:
                        data_crc_ok = False
                    continue
                crc = zlib.crc32(rec.body, zlib.crc32(rec.header, crc))
                if rec.opcode != Opcode.MESSAGE_INDEX:
                    self.after_chunk, self.after_dropped = None, False
                try:
                    self.record(rec)
                except (struct.error, UnicodeDecodeError, ValueError, McapError) as err:
                    msg = err.message if isinstance(err, McapError) else str(err)
                    self.drop_suspect(rec.offset)
                    res.dropped.append(f"{rec.where}: malformed record (opcode "
                                       f"0x{rec.opcode:02x}): {msg}")
            if saw_footer:
                break
            if in_summary and walker.tail[:8] == mcap.MAGIC:
                res.notes.append(f"byte {walker.pos}: the closing magic follows no Footer "
                                 "record: the summary was written anew")
                break
            if self.footer is None:
                if walker.cut or len(walker.tail) < 9 or walker.tail[:8] != mcap.MAGIC:
                    res.truncated_at = walker.pos
                    res.summary_only = in_summary
                break
            nxt = self.resume_point(walker.pos)
            self.drop_suspect(walker.pos)
            res.dropped.append(
                f"record at byte {walker.pos}: its length runs past the records although the "
                f"file ends with a footer (byte {self.footer.offset}): the file is corrupt; "
                + (f"bytes {walker.pos}..{nxt} are lost, the walk resumes at the next indexed "
                   "record" if nxt is not None else "every record after it is lost"))
            if nxt is None:
                break
            start, resumed = nxt, True
        self.summary(saw_footer)
        if data_crc_ok is False:
            self.data_crc_mismatch(resumed)
        self.check_definitions()
        self.valid_file = saw_footer and res.truncated_at is None

    def footer_record(self, rec: RawRecord) -> None:
        """The Footer must be 20 bytes and followed by the closing magic, at the end."""
        if len(rec.body) != 20 or self.footer is None or self.footer.offset != rec.offset:
            self.res.notes.append(f"{rec.where}: a malformed Footer (not 20 bytes followed "
                                  "by the closing magic at the end of the file): the "
                                  "summary was written anew")

    def drop_suspect(self, pos: int) -> None:
        """The walk broke at *pos*: the record before it may carry the damaged length.
        It is dropped unless its own CRC vouches for it (a chunk, an attachment)."""
        if not self.keep:
            return
        last = self.keep[-1]
        if last.end != pos or last.verified:
            return
        self.res.dropped.append(f"record at byte {last.offset}: the record before the "
                                f"damaged one (opcode "
                                f"0x{last.opcode:02x}), its length may be what is damaged: "
                                "not kept")
        self.unverified = [(i, w) for i, w in self.unverified if i != len(self.keep) - 1]
        self.keep.pop()

    def message_index(self, rec: RawRecord) -> None:
        """A Message Index must follow its chunk and match it (it is written anew)."""
        if self.after_chunk is None:
            if self.after_dropped:
                return
            self.res.dropped.append(f"{rec.where}: a message index record that follows no "
                                    "chunk: not kept")
            return
        (cid, n) = struct.unpack_from("<HI", rec.body, 0)
        pairs = np.frombuffer(rec.body, dtype="<u8", count=2 * (n // 16),
                              offset=6).reshape(-1, 2) if n % 16 == 0 else None
        want = self.after_chunk.get(cid)
        if pairs is None or want is None or len(pairs) != len(want[0]) or not (
                np.array_equal(pairs[:, 0], want[0]) and np.array_equal(pairs[:, 1], want[1])):
            self.res.notes.append(f"{rec.where}: the message index of channel {cid} does not "
                                  "match its chunk (written anew)")

    def record(self, rec: RawRecord) -> None:
        op, body, res = rec.opcode, rec.body, self.res
        if op == Opcode.MESSAGE_INDEX:
            self.message_index(rec)
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            self.definition(op, body)
            self.keep.append(_Kept(rec.offset, op, rec.end))
        elif op == Opcode.CHUNK:
            self.after_dropped = True  # until it is kept
            try:
                head, data = mcap.chunk_data(body, rec.where, self.size)
            except (McapError, struct.error, UnicodeDecodeError) as err:
                msg = err.message if isinstance(err, McapError) else f"malformed header ({err})"
                res.dropped.append(f"chunk at byte {rec.offset}: {msg}")
                return
            for inner_op, start, length in mcap.iter_buffer_records(data):
                if inner_op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self.definition(inner_op, data[start: start + length])
            index = message_index(data)
            undefined = sorted(set(index) - set(self.channels))
            if undefined:
                res.dropped.append(f"chunk at byte {rec.offset}: holds messages of channel(s) "
                                   f"{undefined}, not defined before it: not kept")
                return
            self.after_chunk = index
            fixed = None
            if index:
                t0 = min(int(lt.min()) for lt, _o in index.values())
                t1 = max(int(lt.max()) for lt, _o in index.values())
                if (t0, t1) != (head.start_time_ns, head.end_time_ns):
                    fixed = struct.pack("<QQ", t0, t1) + body[16:]
                    res.notes.append(f"chunk at byte {rec.offset}: its header's message "
                                       "times disagree with its messages (corrected)")
            self.keep.append(_Kept(rec.offset, op, rec.end, fixed,
                                   verified=head.uncompressed_crc != 0))
        elif op == Opcode.MESSAGE:
            (cid,) = struct.unpack_from("<HIQQ", body, 0)[:1]
            if cid not in self.channels:
                res.dropped.append(f"{rec.where}: a message on channel {cid}, not defined "
                                   "before it: not kept")
                return
            self.keep.append(_Kept(rec.offset, op, rec.end))
            self.unverified.append((len(self.keep) - 1, "message outside chunks"))
        elif op == Opcode.METADATA:
            m = mcap.parse(Metadata, body)
            self.keep.append(_Kept(rec.offset, op, rec.end))
            self.unverified.append((len(self.keep) - 1, f"metadata {m.name!r}"))
        elif op == Opcode.ATTACHMENT:
            a = mcap.parse(Attachment, body)
            (stored,) = struct.unpack_from("<I", body, len(body) - 4)
            if stored != 0 and zlib.crc32(body[:-4]) != stored:
                res.dropped.append(f"{rec.where}: attachment {a.name!r} failed its CRC")
                return
            self.keep.append(_Kept(rec.offset, op, rec.end, verified=stored != 0))
            if stored == 0:
                self.unverified.append((len(self.keep) - 1, f"attachment {a.name!r}"))
        elif op != Opcode.HEADER:
            self.drop_suspect(rec.offset)
            res.dropped.append(f"{rec.where}: a record with opcode 0x{op:02x}, unknown in the "
                               "data section: not kept")

    def definition(self, op: int, body: bytes) -> None:
        if op == Opcode.SCHEMA:
            s = mcap.parse(Schema, body)
            if s.id == 0:
                raise McapError("schema id 0 is reserved")
            self.schemas.setdefault(s.id, s)
        else:
            c = mcap.parse(Channel, body)
            self.channels.setdefault(c.id, c)

    def resume_point(self, pos: int) -> int | None:
        """The first record after *pos* that the summary indexes (chunks, metadata,
        attachments), when the summary is CRC-valid; else None."""
        ft = self.footer
        if ft is None or not ft.summary_start or ft.summary_start >= ft.offset:
            return None
        self.f.seek(ft.summary_start)
        data = self.f.read(ft.offset - ft.summary_start)
        self.f.seek(ft.offset)
        foot = self.f.read(25)
        if zlib.crc32(foot, zlib.crc32(data)) != ft.summary_crc:
            return None
        starts: list[int] = []
        for op, s, n in mcap.iter_buffer_records(data):
            body = data[s:s + n]
            try:
                if op == Opcode.CHUNK_INDEX:
                    starts.append(struct.unpack_from("<Q", body, 16)[0])
                elif op in (Opcode.METADATA_INDEX, Opcode.ATTACHMENT_INDEX):
                    starts.append(struct.unpack_from("<Q", body, 0)[0])
            except struct.error:
                continue
        later = [s for s in starts if pos < s < ft.summary_start]
        return min(later) if later else None

    def summary(self, saw_footer: bool) -> None:
        """A summary CRC mismatch is a finding (the summary is written anew anyway)."""
        ft = self.footer
        if not saw_footer or ft is None or not ft.summary_crc:
            return
        start = ft.summary_start or ft.offset
        self.f.seek(start)
        data = self.f.read(ft.offset + 25 - start)
        if zlib.crc32(data) != ft.summary_crc:
            self.res.notes.append(f"Footer at byte {ft.offset}: summary CRC mismatch: the "
                                    "damaged summary was not used (written anew)")

    def data_crc_mismatch(self, resumed: bool) -> None:
        """The data-section CRC fails. Explained by damage found above (a chunk or an
        attachment failing its own CRC, lost bytes), the records without a CRC of their
        own are kept with a note; unexplained, the damage is in one of them: they are
        dropped, named."""
        kinds: dict[str, int] = {}
        for _i, w in self.unverified:
            kinds[w] = kinds.get(w, 0) + 1
        whats = ", ".join(w if n == 1 else f"{n} × {w}" for w, n in kinds.items()) or "none"
        explained = any("CRC" in d for d in self.res.dropped)
        if explained and not resumed:
            self.res.notes.append("the data section CRC fails, explained by the damage "
                                  "above; the records without a CRC of their own "
                                  f"({whats}) could not be verified separately")
            return
        self.res.dropped.append("the data section CRC fails and no record with a CRC of its "
                                "own explains it: the damage is in a record without one "
                                f"({whats}), a record header or the CRC itself")
        self.drop_unverified("data section CRC fails")

    def drop_unverified(self, reason: str) -> None:
        for i, what in self.unverified:
            self.res.dropped.append(f"record at byte {self.keep[i].offset}: {what} has no "
                                    f"CRC of its own and the {reason}: not kept")
        gone = {i for i, _w in self.unverified}
        self.keep = [k for i, k in enumerate(self.keep) if i not in gone]
        self.unverified = []

    def check_definitions(self) -> None:
        """Drop channels whose schema is missing, and messages of undefined channels."""
        for cid, ch in list(self.channels.items()):
            if ch.schema_id and ch.schema_id not in self.schemas:
                self.res.dropped.append(f"channel {cid} ({ch.topic!r}): its schema "
                                        f"{ch.schema_id} is lost; the channel and its "
                                        "messages are not kept")
                del self.channels[cid]

    # -- pass 2 ------------------------------------------------------------------------
    def copy(self, w: mcap.Writer) -> None:
        res, declared_s, declared_c = self.res, set(), set()
        lost_msgs: dict[int, int] = {}
        # when data was lost, a channel is declared with its first kept message: one
        # whose messages are all lost is left out, as a salvaging reader leaves it out
        # (a multi-rate channel without samples would read as an all-NaN column)
        lazy = bool(res.dropped) or (res.truncated_at is not None and not res.summary_only)

        def declare_schema(sid: int) -> None:
            s = self.schemas.get(sid)
            if s is not None and sid not in declared_s:
                w.add_schema(s.name, s.data, s.encoding, id=s.id)
                declared_s.add(s.id)

        def declare(cid: int) -> bool:
            ch = self.channels.get(cid)
            if ch is None:
                return False
            declare_schema(ch.schema_id)
            if cid not in declared_c:
                w.add_channel(ch.topic, ch.schema_id, metadata=dict(ch.metadata),
                              message_encoding=ch.message_encoding, id=ch.id)
                declared_c.add(cid)
            return True

        for k in self.keep:
            rec = self.read_at(k.offset)
            body = k.body if k.body is not None else rec.body
            if k.opcode == Opcode.SCHEMA:
                declare_schema(mcap.parse(Schema, body).id)
            elif k.opcode == Opcode.CHANNEL:
                if not lazy:
                    declare(mcap.parse(Channel, body).id)
            elif k.opcode == Opcode.CHUNK:
                _h, data = mcap.chunk_data(body, rec.where, self.size)
                index = message_index(data)
                for inner_op, start, length in mcap.iter_buffer_records(data):
                    if inner_op == Opcode.SCHEMA:
                        declare_schema(mcap.parse(Schema, data[start:start + length]).id)
                    elif inner_op == Opcode.CHANNEL:
                        declare(mcap.parse(Channel, data[start:start + length]).id)
                missing = {c for c in index if not declare(c)}
                if missing:
                    res.dropped.append(f"chunk at byte {k.offset}: holds messages of "
                                       f"channel(s) {sorted(missing)} that are not defined "
                                       "(or lost their schema): not kept")
                    continue
                res.kept_messages += w.add_raw_chunk(body, data)
                res.kept_chunks += 1
                for c, (lts, _o) in index.items():
                    t = int(lts.max())
                    topic = self.channels[c].topic
                    res.last_log_times_ns[topic] = max(res.last_log_times_ns.get(topic, t), t)
                    res.last_log_time_ns = max(res.last_log_time_ns or 0, t)
            elif k.opcode == Opcode.MESSAGE:
                (cid,) = struct.unpack_from("<H", body, 0)
                if not declare(cid):
                    lost_msgs[cid] = lost_msgs.get(cid, 0) + 1
                    continue
                w.add_raw_message(body)
                res.kept_messages += 1
                (lt,) = struct.unpack_from("<Q", body, 6)
                topic = self.channels[cid].topic
                res.last_log_times_ns[topic] = max(res.last_log_times_ns.get(topic, lt), lt)
                res.last_log_time_ns = max(res.last_log_time_ns or 0, lt)
            elif k.opcode == Opcode.METADATA:
                m = mcap.parse(Metadata, body)
                w.add_metadata(m.name, dict(m.metadata))
                res.kept_metadata += 1
            elif k.opcode == Opcode.ATTACHMENT:
                a = mcap.parse(Attachment, body)
                w.add_attachment(a.name, a.data, media_type=a.media_type, log_time=a.log_time,
                                 create_time=a.create_time)
                res.kept_attachments += 1
        for cid in sorted(set(self.channels) - declared_c):
            res.dropped.append(f"channel {cid} ({self.channels[cid].topic!r}): none of its "
                               "messages is kept: the channel is left out")
        for cid, n in sorted(lost_msgs.items()):
            res.dropped.append(f"{n} message(s) outside chunks on channel {cid}, which is not "
                               "defined (or lost its schema): not kept")
        w.finish()

    def read_at(self, offset: int) -> RawRecord:
        self.f.seek(offset)
        hdr = self.f.read(RECORD_HEADER_SIZE)
        (n,) = struct.unpack_from("<Q", hdr, 1)
        return RawRecord(hdr[0], self.f.read(n), offset, hdr)


__all__ = ["RepairResult", "repair"]
