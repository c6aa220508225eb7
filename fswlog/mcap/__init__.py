"""MCAP files as fswlog writes and reads them.

Layout of a file fswlog writes (see docs/architecture.md):

- one message per sample per channel, protobuf-encoded with the schemas of
  :mod:`fswlog.schema`, so Rerun's MCAP loader decodes the fields into columns;
- every chunk holds one run of messages of one channel; all messages of a channel have
  the same byte layout, so a chunk is encoded from, and decoded into, numpy arrays in
  one step (no per-message Python code);
- chunks are zstd-compressed and carry their CRC; message indexes, chunk indexes,
  statistics, metadata and attachment indexes and summary offsets are written, so
  generic MCAP tools (``rerun mcap check``, the mcap library) read the file normally.

Modules: :mod:`~fswlog.mcap.wire` (protobuf wire format), :mod:`~fswlog.mcap.layout`
(message byte layouts), :mod:`~fswlog.mcap.records` (opcodes, the record walker),
:mod:`~fswlog.mcap.chunks` (chunk header, decompression, message index),
:mod:`~fswlog.mcap.decode` (messages to columns), :mod:`~fswlog.mcap.writer` and
:mod:`~fswlog.mcap.reader`, :mod:`~fswlog.mcap.pipeline` (their threads: the on/off
switch :func:`~fswlog.mcap.pipeline.set_threads`). Errors are :class:`fswlog.errors.McapError`.
"""

from __future__ import annotations

from .chunks import ChunkHeader, chunk_data
from .decode import FSWLOG_SCHEMAS, ChannelInfo
from .reader import McapContents, ScanHooks, read, read_attachments, read_chunks, scan
from .records import (
    MAGIC,
    Opcode,
    RawRecord,
    RecordWalker,
    iter_buffer_records,
    iter_records,
    parse,
)
from .writer import Writer

__all__ = [
    "FSWLOG_SCHEMAS",
    "MAGIC",
    "ChannelInfo",
    "ChunkHeader",
    "McapContents",
    "Opcode",
    "RawRecord",
    "RecordWalker",
    "ScanHooks",
    "Writer",
    "chunk_data",
    "iter_buffer_records",
    "iter_records",
    "parse",
    "read",
    "read_attachments",
    "read_chunks",
    "scan",
]
