"""Sample MCAP files and checks shared by the tests of :mod:`fswlog.mcap`."""

from __future__ import annotations

import io
import json
import struct
import warnings
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from fswlog import schema
from fswlog.errors import FswlogWarning
from fswlog.mcap import McapContents, Writer, read
from fswlog.signals import LOG_BY_NAME, REPLAY_BY_NAME

FDS = schema.file_descriptor_set()
MAGIC = b"\x89MCAP0\r\n"

WELD_FIELDS = ["time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"]
REPLAY_FIELDS = ["time_s", "temperature_hat_replay_c"]
SPECIALS = [np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, -1.7976931348623157e308, 1e-310]


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_bit_identical(got: np.ndarray, want: np.ndarray) -> None:
    assert got.dtype == np.float64
    assert got.shape == want.shape
    assert np.array_equal(bits(got), bits(want))


def weird_nan() -> float:
    """A NaN with a payload and the sign bit set: only a bit-exact path keeps it."""
    return float(np.array([0xFFF8_0000_DEAD_BEEF], dtype=np.uint64).view(np.float64)[0])


def make_data(n: int) -> dict[str, dict[str, np.ndarray]]:
    """Columns of the sample file, one dict per topic (log_time_ns included)."""
    rng = np.random.default_rng(1234)
    k = np.arange(n)
    t = k * 1e-3
    weld = {
        "log_time_ns": (k * 1_000_000).astype(np.uint64),
        "time_s": t,
        "spindle_torque_nm": rng.normal(30.0, 5.0, n),
        "spindle_speed_rpm": rng.uniform(0, 3000, n),
        "axial_force_n": rng.normal(8300.0, 100.0, n),
    }
    specials = SPECIALS + [weird_nan()]
    weld["spindle_torque_nm"][: len(specials)] = specials
    weld["axial_force_n"][-len(specials):] = specials[::-1]
    replay = {
        "log_time_ns": (k * 1_000_000 + 1).astype(np.uint64),
        "time_s": t,
        "temperature_hat_replay_c": np.linspace(25.0, 450.0, n),
    }
    replay["temperature_hat_replay_c"][1] = np.nan
    values = rng.normal(size=(n, 3))
    values[0] = [np.nan, -0.0, np.inf]
    extra = {"log_time_ns": (k * 1_000_000 + 2).astype(np.uint64), "time_s": t,
             "values": values}
    return {"/weld": weld, "/replay": replay, "/extra": extra}


TEXT_ROWS = [["ok", "°C"], ["", "warn, \"quoted\""], ["x", "y"]]
METADATA = {"twin": {"K_i": "1000.0", "friction": '"seed"'}, "provenance": {"tool": "test"}}
ATTACHMENT = ("notes.txt", "text/plain", "Schweißnaht 7\n".encode())


def write_sample(stream, n: int = 20, **writer_kw) -> dict[str, dict[str, np.ndarray]]:
    """Write the sample file: four schemas, four channels, metadata and an attachment."""
    data = make_data(n)
    w = Writer(stream, library="fswlog-test", **writer_kw)
    sid = w.add_schema(schema.WELD, FDS)
    rsid = w.add_schema(schema.REPLAY, FDS)
    esid = w.add_schema(schema.EXTRA, FDS)
    tsid = w.add_schema(schema.EXTRA_TEXT, FDS)
    weld = w.add_channel("/weld", sid, metadata={"fswlog.role": "base",
                                                  "fields": ",".join(WELD_FIELDS)})
    replay = w.add_channel("/replay", rsid)
    extra = w.add_channel("/extra", esid, metadata={"columns": json.dumps(["a", "b", "c"])})
    text = w.add_channel("/text", tsid)
    d = data["/weld"]
    w.write_columns(weld, d["log_time_ns"],
                    [(f, LOG_BY_NAME[f].field_number, d[f]) for f in WELD_FIELDS])
    d = data["/replay"]
    w.write_columns(replay, d["log_time_ns"],
                    [(f, REPLAY_BY_NAME[f].field_number, d[f]) for f in REPLAY_FIELDS])
    d = data["/extra"]
    w.write_columns(extra, d["log_time_ns"], [("time_s", 1, d["time_s"]),
                                              ("values", 2, d["values"])])
    cls = schema.message_class(schema.EXTRA_TEXT)
    payloads = [cls(time_s=float(i), values=row).SerializeToString(deterministic=True)
                for i, row in enumerate(TEXT_ROWS)]
    w.write_messages(text, [10 + 1_000_000 * i for i in range(len(TEXT_ROWS))], payloads)
    for name, rec in METADATA.items():
        w.add_metadata(name, rec)
    name, media, blob = ATTACHMENT
    w.add_attachment(name, blob, media_type=media, log_time=5, create_time=6)
    w.finish()
    return data


def summary_of(path: Path):
    with open(path, "rb") as f:
        return make_reader(f, validate_crcs=True).get_summary()


def footer(raw: bytes) -> tuple[int, int, int]:
    """(summary_start, summary_offset_start, summary_crc) of a complete file."""
    assert raw[-8:] == MAGIC
    op, length, s, so, crc = struct.unpack_from("<BQQQI", raw, len(raw) - 8 - 29)
    assert (op, length) == (0x02, 20)
    return s, so, crc


def read_quiet(path, **kw) -> McapContents:
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)  # a good file warns about nothing
        return read(path, **kw)


def put(tmp_path: Path, raw: bytes, name: str = "bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(raw)
    return p


def chunk_indexes(raw: bytes):
    return make_reader(io.BytesIO(raw)).get_summary().chunk_indexes
