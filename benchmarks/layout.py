#!/usr/bin/env python
"""The MCAP storage layout, measured: where the bytes of a replayed file go, and what the
layout options give.

    .venv/bin/python benchmarks/layout.py FILE.replay.mcap [--json out.json]

For each topic: messages, chunk bytes (compressed records), message-index bytes, and the
chunk data recompressed with zstd levels 1, -1, 3, 6 and lz4 (frame, default level), with
the time each takes on one core. Then the layout options, each written with fswlog's own
writer from FILE's columns (FILE must hold every replay output: ``fswlog replay
--outputs all``): the output sets ``all`` and ``main`` (``fswlog.signals.
MAIN_REPLAY_OUTPUTS``), with and without message indexes, at zstd level 1 and -1; and the
same columns stored column-wise (Arrow IPC, zstd level 1) as a comparator. Everything is
per base-clock sample (B/sample). Read-only on FILE; temporary files live in a
``tempfile.TemporaryDirectory``.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import struct
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import lz4.frame
import numpy as np
import pyarrow as pa
import pyarrow.ipc as ipc
import zstandard

from fswlog import mcap
from fswlog.dataset import load, write_mcap
from fswlog.mcap.chunks import chunk_data
from fswlog.mcap.records import Opcode, iter_buffer_records, iter_records
from fswlog.signals import MAIN_REPLAY_OUTPUTS

#: The layout options written: (name, output set, message indexes, zstd level).
OPTIONS = (
    ("all, message indexes, zstd 1 (the previous layout)", "all", True, 1),
    ("all, no message indexes, zstd 1", "all", False, 1),
    ("main, message indexes, zstd 1", "main", True, 1),
    ("main, no message indexes, zstd 1", "main", False, 1),
    ("main, no message indexes, zstd -1 (fswlog replay's default)", "main", False, -1),
)

LEVELS = (1, -1, 3, 6)


def _timed(fn: Any) -> tuple[Any, float]:
    t0 = time.process_time()
    out = fn()
    return out, time.process_time() - t0


def per_topic(path: Path) -> dict[str, dict[str, float]]:
    """Bytes per topic: chunk records, message indexes, data recompressed each way."""
    topics: dict[int, str] = {}
    out: dict[str, dict[str, float]] = {}
    last: str | None = None
    size = path.stat().st_size
    with open(path, "rb") as f:
        f.seek(8)  # after the opening magic
        for rec in iter_records(f, size):
            if rec.opcode == Opcode.CHANNEL:
                (cid,) = struct.unpack_from("<H", rec.body, 0)
                (n,) = struct.unpack_from("<I", rec.body, 4)
                topics[cid] = rec.body[8:8 + n].decode()
            elif rec.opcode == Opcode.CHUNK:
                _head, data = chunk_data(rec.body, "", size)
                cid = None
                msgs = 0
                for op, start, _length in iter_buffer_records(data):
                    if op == Opcode.MESSAGE:
                        msgs += 1
                        if cid is None:
                            (cid,) = struct.unpack_from("<H", data, start)
                topic = topics.get(cid, "?") if cid is not None else "(definitions)"
                d = out.setdefault(topic, {"messages": 0, "chunk_bytes": 0, "raw_bytes": 0,
                                           "index_bytes": 0, "lz4": 0, "lz4_cpu_s": 0.0,
                                           **{f"zstd{lv}": 0 for lv in LEVELS},
                                           **{f"zstd{lv}_cpu_s": 0.0 for lv in LEVELS}})
                d["messages"] += msgs
                d["chunk_bytes"] += len(rec.body) + 9
                d["raw_bytes"] += len(data)
                for lv in LEVELS:
                    c, s = _timed(lambda lv=lv: zstandard.ZstdCompressor(level=lv).compress(data))
                    d[f"zstd{lv}"] += len(c)
                    d[f"zstd{lv}_cpu_s"] += s
                c, s = _timed(lambda: lz4.frame.compress(data))
                d["lz4"] += len(c)
                d["lz4_cpu_s"] += s
                last = topic
            elif rec.opcode == Opcode.MESSAGE_INDEX and last is not None:
                out[last]["index_bytes"] += len(rec.body) + 9
            elif rec.opcode == Opcode.DATA_END:
                break
    return out


def alternatives(path: Path, tmp: Path) -> dict[str, Any]:
    """Bytes of the file written in each layout option of :data:`OPTIONS` (with the CPU
    seconds of writing it), and of the /weld and /replay columns stored column-wise
    (Arrow IPC, zstd 1)."""
    log = load(path)
    assert log.replay, "not a replayed file"
    full = dict(log.replay)
    options: dict[str, Any] = {}
    for name, outputs, indexes, level in OPTIONS if len(full) == 16 else ():
        # (every output is needed to rewrite the file each way: fswlog replay --outputs all)
        keep = full if outputs == "all" else {k: v for k, v in full.items()
                                              if k in MAIN_REPLAY_OUTPUTS}
        log.replay = keep
        out = tmp / "option.mcap"
        with open(out, "wb") as f:
            _, cpu = _timed(lambda f=f: write_mcap(log, f, message_indexes=indexes,
                                                   level=level))
        options[name] = {"bytes": out.stat().st_size, "write_cpu_s": cpu}
    log.replay = full
    c = mcap.read(path)
    cols: dict[str, Any] = {}
    for topic in ("/weld", "/replay"):
        for k, v in c.columns.get(topic, {}).items():
            if k != "log_time_ns" and v.ndim == 1:
                cols[f"{topic}:{k}"] = v
    n = len(log.time_s)
    sizes = {}
    for name, keep in (("columnar_all", cols),
                       ("columnar_weld", {k: v for k, v in cols.items() if k.startswith("/weld:")}),
                       ("columnar_replay", {k: v for k, v in cols.items()
                                            if k.startswith("/replay:")})):
        sink = io.BytesIO()
        table = pa.table({k: pa.array(np.asarray(v)) for k, v in keep.items() if len(v) == n})
        with ipc.new_file(sink, table.schema,
                          options=ipc.IpcWriteOptions(compression=pa.Codec("zstd", 1))) as w:
            w.write_table(table, max_chunksize=1 << 16)
        sizes[name] = len(sink.getvalue())
    return {"rows": n, "file_bytes": path.stat().st_size, "options": options, **sizes}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", type=Path)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="fswlog-layout-") as d:
        alt = alternatives(args.file, Path(d))
    topics = per_topic(args.file)
    n = alt["rows"]
    doc = {"file": os.fspath(args.file), "alternatives": alt, "topics": topics}
    print(f"{args.file}: {alt['file_bytes'] / n:.1f} B/sample ({n} rows)")
    print(f"{'topic':<22}{'chunks':>8}{'index':>8}{'raw':>8}{'zstd1':>8}{'zstd-1':>8}"
          f"{'zstd3':>8}{'zstd6':>8}{'lz4':>8}   B/sample; CPU s zstd1/-1/3/6/lz4")
    for topic, t in topics.items():
        print(f"{topic:<22}" + "".join(f"{t[k] / n:8.1f}" for k in (
            "chunk_bytes", "index_bytes", "raw_bytes", "zstd1", "zstd-1", "zstd3", "zstd6",
            "lz4")) + "   " + "/".join(f"{t[f'zstd{lv}_cpu_s']:.2f}" for lv in LEVELS)
            + f"/{t['lz4_cpu_s']:.2f}")
    if not alt["options"]:
        print("(the layout options need a file replayed with --outputs all)")
    for name, o in alt["options"].items():
        print(f"{name:<62} file {o['bytes'] / n:6.1f} B/sample, written in "
              f"{o['write_cpu_s']:.2f} CPU s")
    print(f"column-wise (Arrow IPC, zstd 1): /weld {alt['columnar_weld'] / n:.1f}, /replay "
          f"{alt['columnar_replay'] / n:.1f}, both {alt['columnar_all'] / n:.1f} B/sample")
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
