"""Tests of fswlog.mcapio: the vectorised MCAP Writer, atomic_output and read().

Files are checked three ways: fswlog's own read(), the official mcap library (with CRC
validation) and ``rerun mcap check``. Corrupt inputs are built from good files in tmp_path.
"""

from __future__ import annotations

import io
import json
import re
import struct
import subprocess
import sys
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from fswlog import mcapio, schema
from fswlog.errors import FswlogError, FswlogWarning, McapError, OutputExistsError
from fswlog.signals import LOG_BY_NAME, REPLAY_BY_NAME

RERUN = Path(sys.executable).parent / "rerun"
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
    w = mcapio.Writer(stream, library="fswlog-test", **writer_kw)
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


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    """(path, data) of a small sample file written through atomic_output."""
    path = tmp_path_factory.mktemp("mcap") / "sample.mcap"
    with mcapio.atomic_output(path) as f:
        data = write_sample(f)
    return path, data


def rerun_check(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(RERUN), "mcap", "check", str(path)], capture_output=True,
                          text=True, timeout=60)


def summary_of(path: Path):
    with open(path, "rb") as f:
        return make_reader(f, validate_crcs=True).get_summary()


def footer(raw: bytes) -> tuple[int, int, int]:
    """(summary_start, summary_offset_start, summary_crc) of a complete file."""
    assert raw[-8:] == MAGIC
    op, length, s, so, crc = struct.unpack_from("<BQQQI", raw, len(raw) - 8 - 29)
    assert (op, length) == (0x02, 20)
    return s, so, crc


def read_quiet(path, **kw) -> mcapio.McapContents:
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)  # a good file warns about nothing
        return mcapio.read(path, **kw)


# --- write → read -------------------------------------------------------------------------


class TestRoundTrip:
    def test_columns_bit_identical(self, sample):
        path, data = sample
        c = read_quiet(path)
        assert set(c.columns) == {"/weld", "/replay", "/extra", "/text"}
        for topic, want in data.items():
            got = c.columns[topic]
            assert list(got) == list(want)
            assert got["log_time_ns"].dtype == np.uint64
            assert np.array_equal(got["log_time_ns"], want["log_time_ns"])
            for name, arr in want.items():
                if name != "log_time_ns":
                    assert_bit_identical(got[name], arr)

    def test_nan_payload_kept(self, sample):
        path, _ = sample
        tq = read_quiet(path).columns["/weld"]["spindle_torque_nm"]
        assert tq.view(np.uint64)[len(SPECIALS)] == 0xFFF8_0000_DEAD_BEEF
        assert str(tq[3]) == "-0.0"

    def test_text_columns(self, sample):
        path, _ = sample
        c = read_quiet(path)
        assert c.text_columns == {"/text": TEXT_ROWS}
        assert c.columns["/text"]["log_time_ns"].tolist() == [10, 1_000_010, 2_000_010]

    def test_metadata_and_attachments(self, sample):
        path, _ = sample
        c = read_quiet(path)
        assert c.metadata == METADATA
        name, media, blob = ATTACHMENT
        assert c.attachments == [(name, media, len(blob))]

    def test_bookkeeping(self, sample):
        path, _ = sample
        c = read_quiet(path)
        assert c.unknown == {}
        assert c.truncated_at is None
        assert c.chunks == 4
        assert c.size_bytes == path.stat().st_size
        assert c.path == str(path)

    def test_channels(self, sample):
        path, _ = sample
        ch = read_quiet(path).channels
        assert [(i.id, i.topic, i.schema_name, i.schema_encoding, i.message_encoding)
                for i in ch.values()] == [
            (1, "/weld", schema.WELD, "protobuf", "protobuf"),
            (2, "/replay", schema.REPLAY, "protobuf", "protobuf"),
            (3, "/extra", schema.EXTRA, "protobuf", "protobuf"),
            (4, "/text", schema.EXTRA_TEXT, "protobuf", "protobuf")]
        assert ch[1].metadata == {"fswlog.role": "base", "fields": ",".join(WELD_FIELDS)}
        assert ch[2].metadata == {}

    def test_topic_filter(self, sample):
        path, data = sample
        c = read_quiet(path, topics={"/replay"})
        assert set(c.columns) == {"/replay"}
        assert_bit_identical(c.columns["/replay"]["temperature_hat_replay_c"],
                             data["/replay"]["temperature_hat_replay_c"])

    @pytest.mark.parametrize("compression", ["zstd", ""])
    def test_byte_identical_files(self, tmp_path, compression):
        a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
        with mcapio.atomic_output(a) as f:
            write_sample(f, compression=compression)
        with mcapio.atomic_output(b) as f:
            write_sample(f, compression=compression)
        assert a.read_bytes() == b.read_bytes()
        buf = io.BytesIO()
        write_sample(buf, compression=compression)
        assert buf.getvalue() == a.read_bytes()

    def test_uncompressed_round_trip(self, tmp_path):
        path = tmp_path / "raw.mcap"
        with mcapio.atomic_output(path) as f:
            data = write_sample(f, compression="")
        c = read_quiet(path)
        for topic, want in data.items():
            for name, arr in want.items():
                if name != "log_time_ns":
                    assert_bit_identical(c.columns[topic][name], arr)
        assert {ci.compression for ci in summary_of(path).chunk_indexes} == {""}

    def test_many_chunks(self, tmp_path):
        # a record of time_s + torque is 31 (header) + 9 + 9 = 49 bytes: 4 rows per chunk
        n = 50
        t = np.arange(n) / 7.0
        tq = np.cos(t)
        tq[7] = np.nan
        path = tmp_path / "many.mcap"
        with mcapio.atomic_output(path) as f:
            w = mcapio.Writer(f, chunk_bytes=200)
            cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
            w.write_columns(cid, np.arange(n, dtype=np.uint64) * 10,
                            [("time_s", 1, t), ("spindle_torque_nm", 2, tq)])
            w.finish()
        c = read_quiet(path)
        assert c.chunks == 13
        assert_bit_identical(c.columns["/weld"]["time_s"], t)
        assert_bit_identical(c.columns["/weld"]["spindle_torque_nm"], tq)
        s = summary_of(path)
        assert s.statistics.chunk_count == 13
        assert [ci.uncompressed_size for ci in s.chunk_indexes] == [4 * 49] * 12 + [2 * 49]
        assert [ci.message_start_time for ci in s.chunk_indexes] == list(range(0, 500, 40))
        assert rerun_check(path).returncode == 0

    @pytest.mark.parametrize("compression", ["zstd", ""])
    def test_chunks_of_channels_interleaved(self, tmp_path, compression):
        n, half = 30, 12
        t = np.arange(n) * 0.5
        a = np.sin(t)
        b = np.stack([t, -t], axis=1)
        path = tmp_path / "inter.mcap"
        with mcapio.atomic_output(path) as f:
            w = mcapio.Writer(f, chunk_bytes=300, compression=compression)
            c1 = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
            c2 = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
            lt = np.arange(n, dtype=np.uint64) * 100
            cols = [("time_s", 1, t), ("spindle_torque_nm", 2, a)]
            w.write_columns(c1, lt[:half], [(nm, k, v[:half]) for nm, k, v in cols])
            w.write_columns(c2, lt + 1, [("time_s", 1, t), ("values", 2, b)])
            w.write_columns(c1, lt[half:], [(nm, k, v[half:]) for nm, k, v in cols])
            w.finish()
        c = read_quiet(path)
        assert_bit_identical(c.columns["/weld"]["spindle_torque_nm"], a)
        assert np.array_equal(c.columns["/weld"]["log_time_ns"], lt)
        assert_bit_identical(c.columns["/extra"]["values"], b)
        with open(path, "rb") as f:
            msgs = [(ch.id, m.sequence, m.log_time)
                    for _s, ch, m in make_reader(f, validate_crcs=True).iter_messages(
                        log_time_order=False)]
        # file order: first run of /weld, all of /extra, rest of /weld; sequences continue
        assert msgs == ([(1, i, 100 * i) for i in range(half)]
                        + [(2, i, 100 * i + 1) for i in range(n)]
                        + [(1, i, 100 * i) for i in range(half, n)])
        assert rerun_check(path).returncode == 0

    def test_zero_width_packed_field(self, tmp_path):
        path = tmp_path / "zero.mcap"
        with mcapio.atomic_output(path) as f:
            w = mcapio.Writer(f)
            cid = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
            w.write_columns(cid, np.arange(3, dtype=np.uint64),
                            [("time_s", 1, np.arange(3.0)), ("values", 2, np.zeros((3, 0)))])
            w.finish()
        c = read_quiet(path)
        assert c.columns["/extra"]["values"].shape == (3, 0)
        assert_bit_identical(c.columns["/extra"]["time_s"], np.arange(3.0))

    def test_empty_file(self, tmp_path):
        path = tmp_path / "empty.mcap"
        with mcapio.atomic_output(path) as f:
            w = mcapio.Writer(f)
            cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
            w.write_columns(cid, np.zeros(0, dtype=np.uint64), [("time_s", 1, np.zeros(0))])
            w.finish()
        c = read_quiet(path)
        assert c.columns == {} and c.chunks == 0 and c.truncated_at is None
        assert summary_of(path).statistics.message_count == 0
        assert rerun_check(path).returncode == 0


# --- the official mcap library and rerun agree --------------------------------------------


class TestMcapLibraryAgrees:
    def test_statistics(self, sample):
        path, data = sample
        s = summary_of(path)
        st_ = s.statistics
        n = len(data["/weld"]["time_s"])
        assert st_.message_count == 3 * n + len(TEXT_ROWS)
        assert dict(st_.channel_message_counts) == {1: n, 2: n, 3: n, 4: len(TEXT_ROWS)}
        assert (st_.schema_count, st_.channel_count, st_.chunk_count) == (4, 4, 4)
        assert (st_.metadata_count, st_.attachment_count) == (2, 1)
        assert st_.message_start_time == 0
        assert st_.message_end_time == (n - 1) * 1_000_000 + 2
        assert [sc.name for sc in s.schemas.values()] == [
            schema.WELD, schema.REPLAY, schema.EXTRA, schema.EXTRA_TEXT]
        assert all(sc.data == FDS and sc.encoding == "protobuf" for sc in s.schemas.values())
        assert [ch.topic for ch in s.channels.values()] == ["/weld", "/replay", "/extra",
                                                            "/text"]

    def test_header(self, sample):
        path, _ = sample
        with open(path, "rb") as f:
            h = make_reader(f).get_header()
        assert (h.profile, h.library) == ("", "fswlog-test")

    @pytest.mark.parametrize("log_time_order", [True, False])
    def test_messages_agree(self, sample, log_time_order):
        path, data = sample
        with open(path, "rb") as f:
            msgs = list(make_reader(f, validate_crcs=True).iter_messages(
                log_time_order=log_time_order))
        n = len(data["/weld"]["time_s"])
        assert len(msgs) == 3 * n + len(TEXT_ROWS)
        times = [m.log_time for _s, _c, m in msgs]
        if log_time_order:
            assert times == sorted(times)
        else:  # file order: one chunk per channel, in write order
            assert [c.topic for _s, c, _m in msgs] == (
                ["/weld"] * n + ["/replay"] * n + ["/extra"] * n + ["/text"] * len(TEXT_ROWS))
        seen = {t: 0 for t in ("/weld", "/replay", "/extra", "/text")}
        for sch, ch, m in msgs:
            cls = schema.message_class(sch.name)
            msg = cls.FromString(m.data)
            i = seen[ch.topic]
            seen[ch.topic] += 1
            assert m.sequence == i
            assert m.publish_time == m.log_time
            if ch.topic == "/text":
                assert list(msg.values) == TEXT_ROWS[i]
                assert msg.time_s == float(i)
                continue
            want = data[ch.topic]
            assert m.log_time == int(want["log_time_ns"][i])
            if ch.topic == "/extra":
                got = {"time_s": np.array(msg.time_s), "values": np.array(msg.values)}
                assert_bit_identical(got["values"], want["values"][i])
                assert_bit_identical(got["time_s"], want["time_s"][i])
                continue
            fields = WELD_FIELDS if ch.topic == "/weld" else REPLAY_FIELDS
            assert [f.name for f, _v in msg.ListFields()] == fields
            for f in fields:
                assert_bit_identical(np.array(getattr(msg, f)), want[f][i])

    def test_payload_is_what_protobuf_writes(self, sample):
        """The vectorised encoder produces exactly the protobuf library's bytes."""
        path, data = sample
        with open(path, "rb") as f:
            msgs = list(make_reader(f).iter_messages(topics=["/weld", "/extra"],
                                                     log_time_order=False))
        weld_cls = schema.message_class(schema.WELD)
        extra_cls = schema.message_class(schema.EXTRA)
        d, e = data["/weld"], data["/extra"]
        n = len(d["time_s"])
        for i, (_s, _c, m) in enumerate(msgs[:n]):
            want = weld_cls(**{f: float(d[f][i]) for f in WELD_FIELDS})
            assert m.data == want.SerializeToString(deterministic=True)
        for i, (_s, _c, m) in enumerate(msgs[n:]):
            want = extra_cls(time_s=float(e["time_s"][i]), values=e["values"][i].tolist())
            assert m.data == want.SerializeToString(deterministic=True)

    def test_metadata_and_attachments(self, sample):
        path, _ = sample
        with open(path, "rb") as f:
            r = make_reader(f, validate_crcs=True)
            assert {m.name: m.metadata for m in r.iter_metadata()} == METADATA
            atts = list(r.iter_attachments())
        name, media, blob = ATTACHMENT
        assert [(a.name, a.media_type, a.data, a.log_time, a.create_time) for a in atts] == [
            (name, media, blob, 5, 6)]

    def test_crcs(self, sample):
        """Data-section CRC (over magic + every data record), summary CRC (summary start
        to the footer's CRC field) and chunk CRCs are right."""
        path, _ = sample
        raw = path.read_bytes()
        s_start, so_start, crc = footer(raw)
        assert so_start > s_start
        assert zlib.crc32(raw[s_start: len(raw) - 8 - 4]) == crc
        de = s_start - 13
        assert raw[de] == 0x0F
        (dcrc,) = struct.unpack_from("<I", raw, de + 9)
        assert dcrc == zlib.crc32(raw[:de]) != 0
        # the library's streaming reader validates the data-section and chunk CRCs
        with open(path, "rb") as f:
            kinds = [type(r).__name__ for r in StreamReader(f, validate_crcs=True,
                                                                emit_chunks=True).records]
        assert kinds.count("Chunk") == 4 and kinds.count("MessageIndex") == 4
        assert kinds[-1] == "Footer"

    def test_chunk_indexes_point_at_chunks(self, sample):
        path, _ = sample
        raw = path.read_bytes()
        for ci in summary_of(path).chunk_indexes:
            assert raw[ci.chunk_start_offset] == 0x06
            for off in ci.message_index_offsets.values():
                assert raw[off] == 0x07
            assert raw[ci.chunk_start_offset + ci.chunk_length] == 0x07

    def test_rerun_check(self, sample):
        path, _ = sample
        res = rerun_check(path)
        assert res.returncode == 0, res.stdout + res.stderr
        for topic in ("/weld", "/replay", "/extra", "/text"):
            assert re.search(rf"^ok\s+\d+\s+1\s+{re.escape(topic)}\s", res.stdout, re.M), (
                res.stdout)


# --- writer contracts ---------------------------------------------------------------------


class TestWriterContracts:
    def _start(self, buf):
        w = mcapio.Writer(buf)
        cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
        t = np.arange(4.0)
        w.write_columns(cid, np.arange(4, dtype=np.uint64), [("time_s", 1, t),
                                                             ("spindle_torque_nm", 2, t)])
        return w, cid

    def test_layout_change_refused(self, tmp_path):
        buf = io.BytesIO()
        w, cid = self._start(buf)
        before = len(buf.getvalue())
        with pytest.raises(ValueError, match="all messages of a channel must share one layout"):
            w.write_columns(cid, np.arange(4, 8, dtype=np.uint64),
                            [("time_s", 1, np.arange(4.0))])
        assert len(buf.getvalue()) == before
        # the same layout again is fine, and the file stays valid
        w.write_columns(cid, np.arange(4, 8, dtype=np.uint64),
                        [("time_s", 1, np.arange(4.0, 8.0)),
                         ("spindle_torque_nm", 2, np.arange(4.0, 8.0))])
        w.finish()
        path = tmp_path / "layout.mcap"
        path.write_bytes(buf.getvalue())
        c = read_quiet(path)
        assert_bit_identical(c.columns["/weld"]["time_s"], np.arange(8.0))
        assert summary_of(path).statistics.message_count == 8

    @pytest.mark.parametrize("second", [
        [("time_s", 1), ("axial_force_n", 5)],  # same byte size, another field
        [("spindle_torque_nm", 2), ("time_s", 1)],  # same fields, other order
    ], ids=["other_field", "other_order"])
    def test_same_size_layout_change_refused(self, second):
        """Field numbers are part of the layout: records of the same size but other tags
        are another layout and must be refused like a change of size."""
        buf = io.BytesIO()
        w, cid = self._start(buf)
        before = len(buf.getvalue())
        with pytest.raises(ValueError, match="all messages of a channel must share one layout"):
            w.write_columns(cid, np.arange(4, 8, dtype=np.uint64),
                            [(name, num, np.ones(4)) for name, num in second])
        assert len(buf.getvalue()) == before

    def test_packed_width_change_refused(self):
        w = mcapio.Writer(io.BytesIO())
        cid = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
        w.write_columns(cid, np.arange(2, dtype=np.uint64),
                        [("time_s", 1, np.zeros(2)), ("values", 2, np.zeros((2, 3)))])
        with pytest.raises(ValueError, match="share one layout"):
            w.write_columns(cid, np.arange(2, dtype=np.uint64),
                            [("time_s", 1, np.zeros(2)), ("values", 2, np.zeros((2, 4)))])

    @pytest.mark.parametrize("values", [{"a": 1.0}, {"a": "x", "b": None}, {3: "x"}])
    def test_add_metadata_non_str_raises_before_writing(self, tmp_path, values):
        buf = io.BytesIO()
        w, _cid = self._start(buf)
        w.add_metadata("good", {"k": "v"})
        before = buf.getvalue()
        with pytest.raises(TypeError, match=r"^metadata 'bad': .* must map str to str"):
            w.add_metadata("bad", values)
        assert buf.getvalue() == before
        w.finish()
        path = tmp_path / "meta.mcap"
        path.write_bytes(buf.getvalue())
        c = read_quiet(path)
        assert c.metadata == {"good": {"k": "v"}}
        s = summary_of(path)
        assert s.statistics.metadata_count == 1
        with open(path, "rb") as f:
            assert [m.name for m in make_reader(f).iter_metadata()] == ["good"]
        with open(path, "rb") as f:
            assert type(list(StreamReader(f, validate_crcs=True).records)[-1]).__name__ == (
                "Footer")
        assert rerun_check(path).returncode == 0

    def test_add_channel_non_str_metadata_leaves_writer_usable(self, tmp_path):
        """Same contract as add_metadata: a bad value is refused (TypeError) before
        anything is buffered, so the file can still be finished."""
        buf = io.BytesIO()
        w = mcapio.Writer(buf)
        sid = w.add_schema(schema.WELD, FDS)
        with pytest.raises(TypeError):
            w.add_channel("/bad", sid, metadata={"k": 1})  # type: ignore[dict-item]
        cid = w.add_channel("/weld", sid)
        w.write_columns(cid, np.arange(2, dtype=np.uint64), [("time_s", 1, np.ones(2))])
        w.finish()
        path = tmp_path / "chan.mcap"
        path.write_bytes(buf.getvalue())
        c = read_quiet(path)
        assert [i.topic for i in c.channels.values()] == ["/weld"]

    def test_unsupported_compression(self):
        with pytest.raises(ValueError, match="unsupported compression 'lz5'"):
            mcapio.Writer(io.BytesIO(), compression="lz5")


# --- atomic_output ------------------------------------------------------------------------


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith(".fswlog-"))


class TestAtomicOutput:
    def test_writes_and_renames(self, tmp_path):
        out = tmp_path / "out.mcap"
        with mcapio.atomic_output(out) as f:
            f.write(b"abc")
            assert not out.exists()  # nothing at the final name before success
            assert len(leftovers(tmp_path)) == 1
        assert out.read_bytes() == b"abc"
        assert leftovers(tmp_path) == []

    def test_refuses_existing_without_force(self, tmp_path):
        out = tmp_path / "out.mcap"
        out.write_bytes(b"old")
        with pytest.raises(OutputExistsError,
                           match="^" + re.escape(f"{out}: exists; use --force to overwrite it")):
            with mcapio.atomic_output(out) as f:
                f.write(b"new")  # pragma: no cover - never reached
        assert out.read_bytes() == b"old"
        assert leftovers(tmp_path) == []

    def test_overwrites_with_force(self, tmp_path):
        out = tmp_path / "out.mcap"
        out.write_bytes(b"old")
        with mcapio.atomic_output(out, force=True) as f:
            f.write(b"new")
        assert out.read_bytes() == b"new"
        assert leftovers(tmp_path) == []

    @pytest.mark.parametrize("existing", [False, True])
    def test_body_raises_leaves_nothing(self, tmp_path, existing):
        out = tmp_path / "out.mcap"
        if existing:
            out.write_bytes(b"old")
        with pytest.raises(RuntimeError, match="boom"):
            with mcapio.atomic_output(out, force=True) as f:
                f.write(b"partial")
                raise RuntimeError("boom")
        assert leftovers(tmp_path) == []
        if existing:
            assert out.read_bytes() == b"old"
        else:
            assert not out.exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == (["out.mcap"] if existing else [])

    def test_keyboard_interrupt_leaves_nothing(self, tmp_path):
        out = tmp_path / "out.mcap"
        with pytest.raises(KeyboardInterrupt):
            with mcapio.atomic_output(out):
                raise KeyboardInterrupt
        assert list(tmp_path.iterdir()) == []

    def test_missing_folder(self, tmp_path):
        out = tmp_path / "no" / "such" / "out.mcap"
        with pytest.raises(OutputExistsError, match=re.escape(
                f"{out}: output folder {out.parent} does not exist")):
            with mcapio.atomic_output(out):
                pass  # pragma: no cover
        assert not (tmp_path / "no").exists()

    def test_directory_target(self, tmp_path):
        with pytest.raises(OutputExistsError, match=re.escape(f"{tmp_path}: is a directory")):
            with mcapio.atomic_output(tmp_path, force=True):
                pass  # pragma: no cover


# --- bad inputs ---------------------------------------------------------------------------


@pytest.fixture
def good(tmp_path) -> tuple[bytes, dict]:
    """Bytes of a file with /weld spread over many chunks, plus its columns."""
    buf = io.BytesIO()
    n = 40
    t = np.arange(n) * 0.01
    tq = np.sqrt(t)
    w = mcapio.Writer(buf, chunk_bytes=200)  # 4 rows of 49 bytes per chunk: 10 chunks
    cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
    w.write_columns(cid, np.arange(n, dtype=np.uint64) * 10_000_000,
                    [("time_s", 1, t), ("spindle_torque_nm", 2, tq)])
    w.add_metadata("run", {"operator": "a"})
    w.finish()
    return buf.getvalue(), {"time_s": t, "spindle_torque_nm": tq}


def put(tmp_path: Path, raw: bytes, name: str = "bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(raw)
    return p


def chunk_indexes(raw: bytes):
    return make_reader(io.BytesIO(raw)).get_summary().chunk_indexes


def expect_error(path: Path, pattern: str) -> McapError:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        with pytest.raises(McapError, match="^" + re.escape(f"{path}: ") + pattern) as info:
            mcapio.read(path)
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
            c = mcapio.read(p)
        msgs = [str(w.message) for w in rec if issubclass(w.category, FswlogWarning)]
        assert len(msgs) == 1
        assert msgs[0] == (f"{p}: truncated at byte {ci.chunk_start_offset} (no footer): "
                           "kept 6 complete chunk(s); data after log time 0.230000 s is lost")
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
            c = mcapio.read(p)
        assert c.truncated_at == ci.chunk_start_offset
        assert_bit_identical(c.columns["/weld"]["time_s"], cols["time_s"][:12])

    def test_missing_footer_and_summary(self, tmp_path, good):
        raw, cols = good
        s_start, _, _ = footer(raw)
        assert raw[s_start - 13] == 0x0F
        p = put(tmp_path, raw[:s_start])  # cut right after the data end record
        with pytest.warns(FswlogWarning,
                          match="^" + re.escape(f"{p}: truncated at byte {s_start}")):
            c = mcapio.read(p)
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
                c = mcapio.read(p)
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
                    c = mcapio.read(p)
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
    w = mcapio.Writer(buf, compression="")
    cid = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
    cls = schema.message_class(schema.EXTRA)
    w.write_messages(cid, [0, 1], [cls(time_s=0.0, values=[1.0, 2.0]).SerializeToString(),
                                   cls(time_s=1.0, values=[1.0, 2.0, 3.0]).SerializeToString()])
    w.finish()
    return buf.getvalue()


def test_ragged_extra_values_is_not_a_crash(tmp_path):
    p = put(tmp_path, ragged_extra_file(), "ragged.mcap")
    try:
        c = mcapio.read(p)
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
            c = mcapio.read(p)
        except McapError as err:
            assert isinstance(err, FswlogError)
            assert err.path == str(p)
            return
    assert isinstance(c, mcapio.McapContents)
    assert raw.startswith(MAGIC)  # anything else is not an MCAP file
