"""MCAP files for the conformance set: every record type and option combination of the
official ``mcap`` Python writer, plus a file by fswlog's own writer and hand-built files
(the NoData kind: a header and nothing else)."""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from fswlog import dataset
from fswlog.mcap import MAGIC, Opcode


@dataclass(frozen=True)
class Options:
    chunked: bool = True
    compression: str = "zstd"
    summary: bool = True  # statistics, indexes, repeated definitions, summary offsets
    data_crc: bool = True
    attachments: bool = True
    metadata: bool = True

    @property
    def name(self) -> str:
        parts = ["chunked-" + (self.compression or "none") if self.chunked else "unchunked",
                 "summary" if self.summary else "nosummary",
                 "crc" if self.data_crc else "nocrc"]
        if not self.attachments:
            parts.append("noatt")
        if not self.metadata:
            parts.append("nometa")
        return "_".join(parts)


OPTIONS = [
    Options(),
    Options(compression="lz4"),
    Options(compression=""),
    Options(chunked=False),
    Options(summary=False),
    Options(chunked=False, summary=False, data_crc=False),
    Options(compression="lz4", data_crc=False, attachments=False),
    Options(summary=False, metadata=False, data_crc=False),
]

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "": CompressionType.NONE}


def official(opts: Options) -> bytes:
    """Two schemas, three channels (one without a schema), 24 messages in several
    chunks, an attachment and a metadata record between them."""
    buf = io.BytesIO()
    w = Writer(buf, chunk_size=200, compression=_COMPRESSION[opts.compression],
               index_types=IndexType.ALL if opts.summary else IndexType.NONE,
               repeat_channels=opts.summary, repeat_schemas=opts.summary,
               use_chunking=opts.chunked, use_statistics=opts.summary,
               use_summary_offsets=opts.summary, enable_data_crcs=opts.data_crc)
    w.start(profile="", library="conformance")
    s1 = w.register_schema(name="a", encoding="jsonschema", data=b'{"type":"object"}')
    s2 = w.register_schema(name="b", encoding="jsonschema", data=b"{}")
    chans = [w.register_channel(topic="/a", message_encoding="json", schema_id=s1,
                                metadata={"k": "v"}),
             w.register_channel(topic="/b", message_encoding="json", schema_id=s2),
             w.register_channel(topic="/raw", message_encoding="raw", schema_id=0)]
    for i in range(24):
        w.add_message(chans[i % 3], log_time=1000 * i + 7, publish_time=1000 * i,
                      data=(b'{"i":%d}' % i) * (1 + i % 4), sequence=i)
        if i == 11 and opts.attachments:
            w.add_attachment(create_time=5, log_time=6, name="notes.txt",
                             media_type="text/plain", data=b"attached bytes")
        if i == 15 and opts.metadata:
            w.add_metadata("params", {"K_i": "1000.0", "operator": "a"})
    w.finish()
    return buf.getvalue()


def fswlog_file() -> bytes:
    """A small weld log by fswlog's own writer (one channel per chunk, zstd)."""
    n = 400
    rng = np.random.default_rng(1)
    log = dataset.WeldLog(time_s=np.arange(n) * 0.001)
    log.signals["spindle_torque_nm"] = rng.normal(110, 1, n)
    log.signals["spindle_speed_rpm"] = rng.normal(1000, 1, n)
    log.signals["axial_force_n"] = rng.normal(8300, 9, n)
    keep = np.arange(0, n, 100)
    log.sparse["temperature_c"] = (log.time_s[keep], rng.normal(450, 2, len(keep)))
    log.metadata["provenance"] = {"source_file": "x.csv"}
    buf = io.BytesIO()
    dataset.write_mcap(log, buf)
    return buf.getvalue()


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def no_data(data_crc: bool = True) -> bytes:
    """A valid file without any channel: Header, Data End, Footer (the NoData kind)."""
    head = MAGIC + _record(Opcode.HEADER, struct.pack("<I", 0) + struct.pack("<I", 2) + b"nd")
    crc = zlib.crc32(head) if data_crc else 0
    data = head + _record(Opcode.DATA_END, struct.pack("<I", crc))
    foot_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, 0, 0)
    return data + foot_head + struct.pack("<I", zlib.crc32(foot_head)) + MAGIC


def record_offsets(raw: bytes) -> list[tuple[int, int, int]]:
    """``(offset, opcode, length)`` of every top-level record (the walk of the spec)."""
    out, pos = [], 8
    while pos + 9 <= len(raw) - 8:
        (n,) = struct.unpack_from("<Q", raw, pos + 1)
        out.append((pos, raw[pos], n))
        pos += 9 + n
    return out
