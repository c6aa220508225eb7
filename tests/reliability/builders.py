"""Builders for the reliability tests: good weld logs and the bad inputs made from them,
all written into tmp_path, plus the checks every bad input must pass.

Nothing here is a fixture file: each input is built from a few lines of code, so a
reader sees exactly what is wrong with it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from click.testing import CliRunner, Result

from fswlog import schema
from fswlog.cli import main

TWIN_HEADER = "time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n"
FDS = schema.file_descriptor_set()
#: Temporary files fswlog's atomic writers use (mcapio, view, plots, simulate).
TEMP_PATTERN = re.compile(r"(^\.fswlog-.*\.part$)|(\.part$)|(\.tmp$)")


# --- good logs ----------------------------------------------------------------------------


def weld_columns(n: int = 400, ts: float = 0.01, *, tc_every: int = 10,
                 seed: int = 0) -> dict[str, np.ndarray]:
    """A plausible open-loop weld: torque, speed, force on every row, a thermocouple on
    every *tc_every*-th row (NaN elsewhere: empty cells in a CSV)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    t = k * ts
    T = 420.0 + 60.0 * (1.0 - np.exp(-t / 2.0)) + rng.normal(0, 0.5, n)
    T[k % tc_every != 0] = np.nan
    return {
        "time_s": t,
        "spindle_torque_nm": 21.0 + 2.0 * np.sin(k / 40.0) + rng.normal(0, 0.05, n),
        "spindle_speed_rpm": np.full(n, 1000.0),
        "axial_force_n": 8000.0 + rng.normal(0, 5.0, n),
        "temperature_c": T,
    }


def csv_text(cols: dict[str, np.ndarray], *, header: str | None = None) -> str:
    """A canonical CSV: repr floats, an empty cell for NaN."""
    names = list(cols)
    lines = [header if header is not None else ",".join(names)]
    arrays = [np.asarray(cols[n], dtype=np.float64) for n in names]
    for i in range(len(arrays[0])):
        lines.append(",".join("" if np.isnan(a[i]) else repr(float(a[i])) for a in arrays))
    return "\n".join(lines) + "\n"


def write(path: Path, content: str | bytes) -> Path:
    path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    return path


def good_csv(path: Path, **kw) -> Path:
    return write(path, csv_text(weld_columns(**kw)))


def good_mcap(tmp: Path, name: str = "weld", **kw) -> Path:
    """A CSV ingested by the command line (so it is what a user has)."""
    src = good_csv(tmp / f"{name}.csv", **kw)
    out = tmp / f"{name}.mcap"
    r = cli("ingest", src, "-o", out)
    assert r.exit_code == 0, r.output
    src.unlink()
    return out


def foreign_mcap(path: Path, *, weld_schema: str = schema.WELD, weld_encoding: str = "protobuf",
                 payload=None, n: int = 300, ts: float = 0.01) -> Path:
    """A file written by another tool with the plain mcap library: a JSON status channel
    (a schema fswlog does not know), a CBOR channel without schema, and a /weld channel
    of fswlog.WeldSample protobuf messages (schema from fswlog.schema.file_descriptor_set).
    *payload(i, data)* may replace message i's bytes."""
    from mcap.writer import Writer

    cls = schema.message_class(schema.WELD)
    cols = weld_columns(n, ts)
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=4096)
        w.start(profile="", library="acme-logger 3.1")
        js = w.register_schema("acme.Status", "jsonschema",
                               json.dumps({"type": "object"}).encode())
        jc = w.register_channel("/status", "json", js)
        cc = w.register_channel("/camera/meta", "cbor", 0)
        ws = w.register_schema(weld_schema, "protobuf", FDS)
        wc = w.register_channel("/weld", weld_encoding, ws)
        for i in range(n):
            lt = int(round(cols["time_s"][i] * 1e9))
            fields = {k: float(v[i]) for k, v in cols.items() if not np.isnan(v[i])}
            data = cls(**fields).SerializeToString()
            if payload is not None:
                data = payload(i, data)
            w.add_message(wc, log_time=lt, publish_time=lt, sequence=i, data=data)
            if i % 10 == 0:
                w.add_message(jc, log_time=lt + 1, publish_time=lt + 1,
                              data=json.dumps({"ok": True, "i": i}).encode())
                w.add_message(cc, log_time=lt + 2, publish_time=lt + 2, data=b"\xa0")
        w.finish()
    return path


def chunk_indexes(raw: bytes):
    from mcap.reader import make_reader

    return make_reader(io.BytesIO(raw)).get_summary().chunk_indexes


# --- running the command line and checking what it left -----------------------------------


def cli(*args) -> Result:
    """Run ``fswlog ARGS`` in this process (stdout and stderr apart)."""
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def tree(root: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under *root* (folders as 'dir')."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for name in filenames:
            p = os.path.join(dirpath, name)
            try:
                with open(p, "rb") as f:
                    out[os.path.relpath(p, root)] = hashlib.sha256(f.read()).hexdigest()
            except OSError:
                out[os.path.relpath(p, root)] = "unreadable"
    return out


def error_line(result: Result, *, allow: Sequence[str] = (), internal: bool = False) -> str:
    """The one ``error: …`` line of a failed command. Every other non-empty stderr line
    must match one of the regular expressions *allow* (progress, a report's summary).
    An internal error (exit 70, a bug) is refused unless *internal*."""
    assert result.exit_code != 0, result.output
    text = result.stderr
    assert "Traceback" not in text and "Traceback" not in result.stdout, text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error: ")]
    assert len(errors) == 1, text
    others = [ln for ln in lines if not ln.startswith("error: ")
              and not any(re.search(a, ln) for a in allow)]
    assert not others, f"more than the error line on stderr:\n{text}"
    assert internal or "internal error" not in errors[0], errors[0]
    return errors[0]


def warning_lines(result: Result) -> list[str]:
    return [ln for ln in result.stderr.splitlines()
            if ln.startswith("warning: ") or ln.startswith("note: ")]


def assert_nothing_left(before: dict[str, str], after: dict[str, str]) -> None:
    """No new file (output, partial output, temporary file) and every old file intact."""
    new = sorted(set(after) - set(before))
    assert not new, f"left behind: {new}"
    changed = sorted(k for k in before if after.get(k) != before[k])
    assert not changed, f"changed or removed: {changed}"


def temp_files(root: Path) -> list[str]:
    return [k for k in tree(root) if TEMP_PATTERN.search(os.path.basename(k))]
