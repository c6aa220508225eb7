"""Tests of fswlog.mcap.reader: corrupt, truncated and foreign files, and arbitrary
bytes. Corrupt inputs are built from good files in tmp_path."""

from __future__ import annotations

import io
import json
import re
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fswlog import schema
from fswlog.errors import FswlogError, FswlogWarning, McapError
from fswlog.mcap import McapContents, ScanHooks, Writer, pipeline, read, scan
from fswlog.mcap.chunks import message_counts
from tests.helpers import rerun_check
from tests.mcap.samples import (
    FDS,
    MAGIC,
    assert_bit_identical,
    chunk_indexes,
    footer,
    put,
    read_quiet,
    write_sample,
)


@pytest.fixture(scope="module", autouse=True, params=["serial", "threaded"])
def mcap_threads(request):
    """Every test runs on the calling thread and again with the thread pipeline on for
    any file size (read-ahead, decompression on workers, CRC lane): the same values,
    the same errors at the same places."""
    with pytest.MonkeyPatch.context() as mp:
        if request.param == "threaded":
            mp.setattr(pipeline, "THREADED_MIN_FILE_BYTES", 0)
            pipeline.set_threads(2)
        else:
            pipeline.set_threads(1)
        yield request.param
        pipeline.set_threads(None)


# --- bad inputs ---------------------------------------------------------------------------


@pytest.fixture
def good(tmp_path) -> tuple[bytes, dict]:
    """Bytes of a file with /weld spread over many chunks, plus its columns."""
    buf = io.BytesIO()
    n = 40
    t = np.arange(n) * 0.01
    tq = np.sqrt(t)
    w = Writer(buf, chunk_bytes=200)  # 4 rows of 49 bytes per chunk: 10 chunks
    cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
    w.write_columns(cid, np.arange(n, dtype=np.uint64) * 10_000_000,
                    [("time_s", 1, t), ("spindle_torque_nm", 2, tq)])
    w.add_metadata("run", {"operator": "a"})
    w.finish()
    return buf.getvalue(), {"time_s": t, "spindle_torque_nm": tq}


def expect_error(path: Path, pattern: str) -> McapError:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        with pytest.raises(McapError, match="^" + re.escape(f"{path}: ") + pattern) as info:
            read(path)
    assert info.value.path == str(path)
    assert isinstance(info.value, FswlogError)
    return info.value


class TestBadInputs:
    def test_empty(self, tmp_path):
        p = put(tmp_path, b"")
        expect_error(p, r"is empty \(0 bytes\), not an MCAP file$")

    def test_wrong_magic(self, tmp_path, good):
        raw, _ = good
        p = put(tmp_path, b"\x89MCAP1\r\n" + raw[8:])
        expect_error(p, r"is not an MCAP file \(bad magic bytes at byte 0\)$")

    def test_short_magic(self, tmp_path):
        expect_error(put(tmp_path, MAGIC[:5]), r"is not an MCAP file")

    def test_text_file(self, tmp_path):
        p = put(tmp_path, b"time_s,spindle_torque_nm\n0.0,1.0\n", "log.csv")
        expect_error(p, r"is not an MCAP file \(bad magic bytes at byte 0\)$")

    def test_directory(self, tmp_path):
        d = tmp_path / "dir.mcap"
        d.mkdir()
        expect_error(d, r"is a directory, not an MCAP file$")

    def test_missing(self, tmp_path):
        expect_error(tmp_path / "nope.mcap", r"cannot read: No such file or directory$")

    def test_30_bytes(self, tmp_path, good):
        """The first 30 bytes: the magic and part of the header record. Nothing to keep:
        a clear error naming the file and the byte."""
        raw, _ = good
        p = put(tmp_path, raw[:30])
        expect_error(p, re.escape("is truncated at byte 8 before any complete data"))

    def test_magic_only(self, tmp_path):
        p = put(tmp_path, MAGIC)
        expect_error(p, re.escape("is truncated at byte 8 before any complete data"))

    @pytest.mark.parametrize("compression", ["zstd", ""])
    def test_flipped_byte_in_chunk(self, tmp_path, compression):
        buf = io.BytesIO()
        write_sample(buf, compression=compression)
        raw = bytearray(buf.getvalue())
        ci = chunk_indexes(bytes(raw))[1]
        data_start = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size
        raw[data_start + ci.compressed_size // 2] ^= 0x5A
        p = put(tmp_path, bytes(raw))
        err = expect_error(p, re.escape(f"record at byte {ci.chunk_start_offset}: ")
                           + r"(chunk CRC mismatch|cannot decompress zstd chunk .*): "
                           r"the file is corrupt$")
        assert err.where == f"record at byte {ci.chunk_start_offset}"
        assert rerun_check(p).returncode != 0  # an independent tool agrees it is corrupt

    @pytest.mark.parametrize("target", ["message_index", "metadata"])
    def test_flipped_byte_outside_chunks(self, tmp_path, good, target):
        raw = bytearray(good[0])
        if target == "message_index":
            off = chunk_indexes(bytes(raw))[2].message_index_offsets[1]
            assert raw[off] == 0x07
            raw[off + 9 + 6 + 8 + 1] ^= 0x01  # inside the first entry's chunk offset
        else:
            off = bytes(raw).index(b"operator")
            raw[off + len("operator") + 4] ^= 0x01  # the value "a" becomes "`"
        s_start, _, _ = footer(bytes(raw))
        p = put(tmp_path, bytes(raw))
        expect_error(p, re.escape(f"record at byte {s_start - 13}: ")
                     + r"data section CRC mismatch: the file is corrupt$")

    def test_truncated_mid_chunk(self, tmp_path, good):
        raw, cols = good
        ci = chunk_indexes(raw)[6]
        p = put(tmp_path, raw[: ci.chunk_start_offset + ci.chunk_length // 2])
        with pytest.warns(FswlogWarning) as rec:
            c = read(p)
        msgs = [str(w.message) for w in rec if issubclass(w.category, FswlogWarning)]
        assert len(msgs) == 1
        assert msgs[0] == (f"{p}: truncated at byte {ci.chunk_start_offset} (no footer): "
                           "kept 6 complete chunk(s); data after log time 0.23 s on /weld is lost")
        assert c.truncated_at == ci.chunk_start_offset
        assert c.chunks == 6
        for name, arr in cols.items():
            assert_bit_identical(c.columns["/weld"][name], arr[:24])
        assert c.metadata == {}  # written after the lost chunks

    def test_truncated_inside_the_record_header(self, tmp_path, good):
        raw, cols = good
        ci = chunk_indexes(raw)[3]
        p = put(tmp_path, raw[: ci.chunk_start_offset + 4])
        with pytest.warns(FswlogWarning, match="truncated"):
            c = read(p)
        assert c.truncated_at == ci.chunk_start_offset
        assert_bit_identical(c.columns["/weld"]["time_s"], cols["time_s"][:12])

    def test_missing_footer_and_summary(self, tmp_path, good):
        raw, cols = good
        s_start, _, _ = footer(raw)
        assert raw[s_start - 13] == 0x0F
        p = put(tmp_path, raw[:s_start])  # cut right after the data end record
        with pytest.warns(FswlogWarning,
                          match="^" + re.escape(f"{p}: truncated at byte {s_start}")):
            c = read(p)
        assert c.truncated_at == s_start
        assert c.chunks == 10
        for name, arr in cols.items():
            assert_bit_identical(c.columns["/weld"][name], arr)
        assert c.metadata == {"run": {"operator": "a"}}

    def test_missing_closing_magic(self, tmp_path, good):
        raw, _ = good
        p = put(tmp_path, raw[:-3])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FswlogWarning)
            try:
                c = read(p)
            except McapError as err:
                assert err.path == str(p)
            else:
                assert c.truncated_at is not None

    def test_every_cut_is_handled(self, tmp_path, good):
        """Any prefix of a good file: a McapError naming the file or a truncation
        warning, and never more rows than the file has."""
        raw, cols = good
        p = tmp_path / "cut.mcap"
        n = len(cols["time_s"])
        for cut in range(0, len(raw), 7):
            p.write_bytes(raw[:cut])
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always")
                try:
                    c = read(p)
                except McapError as err:
                    assert err.path == str(p)
                    continue
            assert c.truncated_at is not None, cut
            assert any(issubclass(w.category, FswlogWarning) and "truncated" in str(w.message)
                       for w in rec), cut
            if c.columns:
                got = c.columns["/weld"]["time_s"]
                assert len(got) <= n
                assert_bit_identical(got, cols["time_s"][: len(got)])


def mcap_library_file(use_chunking: bool) -> tuple[bytes, np.ndarray, np.ndarray]:
    """A file from the plain mcap Writer: a JSON channel with a schema fswlog does not
    know, a fswlog.WeldSample and a fswlog.ReplaySample channel, messages of all three
    interleaved (in the same chunks when chunked; the mcap Writer also puts the Schema and
    Channel records into the chunks)."""
    from mcap.writer import Writer

    buf = io.BytesIO()
    w = Writer(buf, use_chunking=use_chunking, chunk_size=512)
    w.start(profile="", library="other-tool")
    js = w.register_schema("acme.Status", "jsonschema",
                           json.dumps({"type": "object"}).encode())
    jc = w.register_channel("/status", "json", js)
    ws = w.register_schema(schema.WELD, "protobuf", FDS)
    wc = w.register_channel("/weld", "protobuf", ws)
    rs = w.register_schema(schema.REPLAY, "protobuf", FDS)
    rc = w.register_channel("/replay", "protobuf", rs)
    cls = schema.message_class(schema.WELD)
    rcls = schema.message_class(schema.REPLAY)
    n = 25
    t = np.arange(n) * 0.01
    tq = np.cos(t)
    tq[3] = np.nan
    for i in range(n):
        w.add_message(wc, log_time=i * 10, publish_time=i * 10, sequence=i,
                      data=cls(time_s=t[i], spindle_torque_nm=tq[i]).SerializeToString())
        w.add_message(rc, log_time=i * 10 + 2, publish_time=i * 10 + 2, sequence=i,
                      data=rcls(time_s=t[i], idle_torque_nm=2 * tq[i]).SerializeToString())
        if i % 5 == 0:
            w.add_message(jc, log_time=i * 10 + 1, publish_time=i * 10 + 1,
                          data=json.dumps({"ok": True, "i": i}).encode())
    w.finish()
    return buf.getvalue(), t, tq


@pytest.mark.parametrize("use_chunking", [True, False], ids=["chunked", "unchunked"])
def test_mcap_library_file_with_unknown_channel(tmp_path, use_chunking):
    raw, t, tq = mcap_library_file(use_chunking)
    p = put(tmp_path, raw, "other.mcap")
    c = read_quiet(p)
    assert c.unknown == {"/status": 5}
    assert set(c.columns) == {"/weld", "/replay"}
    assert_bit_identical(c.columns["/weld"]["time_s"], t)
    assert_bit_identical(c.columns["/weld"]["spindle_torque_nm"], tq)
    assert_bit_identical(c.columns["/replay"]["idle_torque_nm"], 2 * tq)
    assert set(c.columns["/replay"]) == {"log_time_ns", "time_s", "idle_torque_nm"}
    lt = np.arange(25, dtype=np.uint64) * 10
    assert np.array_equal(c.columns["/weld"]["log_time_ns"], lt)
    assert np.array_equal(c.columns["/replay"]["log_time_ns"], lt + 2)
    assert {i.topic: (i.schema_name, i.message_encoding) for i in c.channels.values()} == {
        "/status": ("acme.Status", "json"), "/weld": (schema.WELD, "protobuf"),
        "/replay": (schema.REPLAY, "protobuf")}


def ragged_extra_file() -> bytes:
    """An ExtraSample channel whose messages carry different numbers of values (valid
    protobuf, valid MCAP; the Writer's slow path does not refuse it)."""
    buf = io.BytesIO()
    w = Writer(buf, compression="")
    cid = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
    cls = schema.message_class(schema.EXTRA)
    w.write_messages(cid, [0, 1], [cls(time_s=0.0, values=[1.0, 2.0]).SerializeToString(),
                                   cls(time_s=1.0, values=[1.0, 2.0, 3.0]).SerializeToString()])
    w.finish()
    return buf.getvalue()


def test_ragged_extra_values_is_not_a_crash(tmp_path):
    p = put(tmp_path, ragged_extra_file(), "ragged.mcap")
    try:
        c = read(p)
    except McapError as err:
        assert err.path == str(p)
    else:
        assert len(c.columns["/extra"]["time_s"]) == 2


# --- property: arbitrary bytes never crash read() -----------------------------------------


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=st.binary(max_size=400), with_magic=st.booleans())
@example(body=ragged_extra_file()[8:], with_magic=True)
@example(body=b"\x01" + struct.pack("<Q", 2**63) + b"\x00" * 8, with_magic=True)
@example(body=b"\x06" + struct.pack("<Q", 40) + b"\x00" * 40, with_magic=True)
def test_read_arbitrary_bytes(fuzz_dir, body, with_magic):
    p = fuzz_dir / "f.mcap"
    raw = (MAGIC if with_magic else b"") + body
    p.write_bytes(raw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        try:
            c = read(p)
        except McapError as err:
            assert isinstance(err, FswlogError)
            assert err.path == str(p)
            return
    assert isinstance(c, McapContents)
    assert raw.startswith(MAGIC)  # anything else is not an MCAP file


# --- scan: the streaming hooks ------------------------------------------------------------


class Recorder(ScanHooks):
    """Keeps what the scan hands over; stops at the *stop_at*-th block."""

    def __init__(self, stop_at: int | None = None) -> None:
        self.events: list[str] = []
        self.blocks: list[tuple[str, dict[str, np.ndarray]]] = []
        self.texts: list[tuple[str, int, list[str]]] = []
        self.stop_at = stop_at

    def channel(self, info):
        self.events.append(f"channel {info.topic}")

    def metadata(self, name, values):
        self.events.append(f"metadata {name}")

    def chunk(self, body, data):
        self.events.append("chunk")

    def block(self, topic, columns):
        self.events.append(f"block {topic}")
        self.blocks.append((topic, {k: np.array(v) for k, v in columns.items()}))
        if self.stop_at is not None and len(self.blocks) >= self.stop_at:
            self.stop()

    def text(self, topic, log_time_ns, values):
        self.texts.append((topic, log_time_ns, values))


def test_scan_hands_over_in_file_order(tmp_path):
    p = tmp_path / "s.mcap"
    buf = io.BytesIO()
    data = write_sample(buf)
    p.write_bytes(buf.getvalue())
    rec = Recorder()
    c = scan(p, rec)
    assert c is not None and c.columns == {} and c.chunks == 4
    assert rec.events[:4] == ["channel /weld", "channel /replay", "channel /extra",
                              "channel /text"]
    assert rec.events[4:] == ["chunk", "block /weld", "chunk", "block /replay", "chunk",
                              "block /extra", "chunk", "metadata twin", "metadata provenance"]
    for topic, cols in rec.blocks:
        for name, want in data[topic].items():
            if name != "log_time_ns":
                assert_bit_identical(cols[name], want)
    assert [(t, v) for t, _lt, v in rec.texts] == [("/text", r) for r in
                                                   [["ok", "°C"], ["", "warn, \"quoted\""],
                                                    ["x", "y"]]]


def test_scan_stops_when_the_hooks_say_so(tmp_path, good):
    raw, _ = good
    p = put(tmp_path, raw[: len(raw) // 2])  # truncated: a full scan would warn
    rec = Recorder(stop_at=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)
        assert scan(p, rec) is None
    assert len(rec.blocks) == 2 and rec.events[-1] == "block /weld"


class Counter(ScanHooks):
    """Keeps the message counts handed over before each chunk."""

    want_counts = True

    def __init__(self) -> None:
        self.counts: list[dict[int, int]] = []
        self.chunks = 0

    def chunk_counts(self, counts):
        assert len(self.counts) == self.chunks  # before its chunk
        self.counts.append(counts)

    def chunk(self, body, data):
        self.chunks += 1
        if body is not None:
            assert self.counts[-1] == message_counts(data)


def test_scan_hands_over_message_counts_when_asked(tmp_path, good):
    raw, _ = good
    p = put(tmp_path, raw)
    hooks = Counter()
    assert scan(p, hooks) is not None
    assert hooks.chunks == 10 and len(hooks.counts) == 10
    assert sum(sum(c.values()) for c in hooks.counts) == 40
    plain = Recorder()  # without want_counts nothing is counted
    scan(p, plain)
    assert plain.events.count("chunk") == 10
