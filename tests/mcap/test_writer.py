"""Tests of fswlog.mcap.writer: files written from columns read back bit for bit, and
agree with the official mcap library (with CRC validation) and ``rerun mcap check``."""

from __future__ import annotations

import io
import re
import struct
import zlib

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from fswlog import schema
from fswlog.mcap import Writer
from fswlog.mcap.chunks import chunk_data
from fswlog.mcap.validate import validate
from fswlog.outputs import atomic_output
from tests.helpers import rerun_check
from tests.mcap.samples import (
    ATTACHMENT,
    FDS,
    METADATA,
    REPLAY_FIELDS,
    SPECIALS,
    TEXT_ROWS,
    WELD_FIELDS,
    assert_bit_identical,
    footer,
    read_quiet,
    summary_of,
    write_sample,
)


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    """(path, data) of a small sample file written through atomic_output."""
    path = tmp_path_factory.mktemp("mcap") / "sample.mcap"
    with atomic_output(path) as f:
        data = write_sample(f)
    return path, data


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
        with atomic_output(a) as f:
            write_sample(f, compression=compression)
        with atomic_output(b) as f:
            write_sample(f, compression=compression)
        assert a.read_bytes() == b.read_bytes()
        buf = io.BytesIO()
        write_sample(buf, compression=compression)
        assert buf.getvalue() == a.read_bytes()

    def test_uncompressed_round_trip(self, tmp_path):
        path = tmp_path / "raw.mcap"
        with atomic_output(path) as f:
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
        with atomic_output(path) as f:
            w = Writer(f, chunk_bytes=200)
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
        with atomic_output(path) as f:
            w = Writer(f, chunk_bytes=300, compression=compression)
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
        with atomic_output(path) as f:
            w = Writer(f)
            cid = w.add_channel("/extra", w.add_schema(schema.EXTRA, FDS))
            w.write_columns(cid, np.arange(3, dtype=np.uint64),
                            [("time_s", 1, np.arange(3.0)), ("values", 2, np.zeros((3, 0)))])
            w.finish()
        c = read_quiet(path)
        assert c.columns["/extra"]["values"].shape == (3, 0)
        assert_bit_identical(c.columns["/extra"]["time_s"], np.arange(3.0))

    def test_empty_file(self, tmp_path):
        path = tmp_path / "empty.mcap"
        with atomic_output(path) as f:
            w = Writer(f)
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
        w = Writer(buf)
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
        w = Writer(io.BytesIO())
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
        w = Writer(buf)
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
            Writer(io.BytesIO(), compression="lz5")


# --- without message indexes (the replay output's layout) ---------------------------------


class TestWithoutMessageIndexes:
    """``Writer(message_indexes=False)``: the same chunks, no Message Index records, empty
    message index offsets in the chunk indexes; every reader still reads the file."""

    @pytest.fixture(scope="class")
    def lean(self, tmp_path_factory):
        d = tmp_path_factory.mktemp("lean")
        paths = {}
        for name, kw in (("indexed", {}), ("lean", {"message_indexes": False})):
            paths[name] = d / f"{name}.mcap"
            with atomic_output(paths[name]) as f:
                data = write_sample(f, **kw)
        return paths, data

    def test_no_message_index_records_and_empty_offsets(self, lean):
        paths, _data = lean
        ops = []
        with open(paths["lean"], "rb") as f:
            for rec in StreamReader(f, emit_chunks=True).records:
                ops.append(type(rec).__name__)
        assert "MessageIndex" not in ops and "Chunk" in ops
        s = summary_of(paths["lean"])
        assert s.chunk_indexes and all(ci.message_index_offsets == {} and
                                       ci.message_index_length == 0 for ci in s.chunk_indexes)
        full = summary_of(paths["indexed"])
        assert all(ci.message_index_offsets for ci in full.chunk_indexes)
        assert s.statistics.channel_message_counts == full.statistics.channel_message_counts
        # 16 bytes per message and a record header per chunk and channel less
        n = s.statistics.message_count
        assert paths["indexed"].stat().st_size - paths["lean"].stat().st_size >= 16 * n

    def test_every_reader_reads_it(self, lean):
        paths, data = lean
        path = paths["lean"]
        validate(path)
        c = read_quiet(path)
        for topic, want in data.items():
            for name, arr in want.items():
                if name != "log_time_ns":
                    assert_bit_identical(c.columns[topic][name], arr)
        with open(path, "rb") as f:
            counts: dict[str, int] = {}
            for _s, ch, _m in make_reader(f, validate_crcs=True).iter_messages():
                counts[ch.topic] = counts.get(ch.topic, 0) + 1
        assert counts == {"/weld": 20, "/replay": 20, "/extra": 20, "/text": len(TEXT_ROWS)}
        assert rerun_check(path).returncode == 0

    def test_raw_chunks_are_copied_and_counted(self, lean, tmp_path):
        paths, _data = lean
        out = tmp_path / "copy.mcap"
        src = paths["indexed"].read_bytes()
        with open(paths["indexed"], "rb") as f:
            summ = make_reader(f).get_summary()
        with atomic_output(out) as f:
            w = Writer(f, message_indexes=False)
            for sc in sorted(summ.schemas.values(), key=lambda x: x.id):
                w.add_schema(sc.name, sc.data, id=sc.id)
            for ch in sorted(summ.channels.values(), key=lambda x: x.id):
                w.add_channel(ch.topic, ch.schema_id, metadata=dict(ch.metadata), id=ch.id)
            copied = 0
            for ci in summ.chunk_indexes:
                body = src[ci.chunk_start_offset + 9: ci.chunk_start_offset + ci.chunk_length]
                _head, records = chunk_data(body, "chunk", len(src))
                copied += w.add_raw_chunk(body, records)
            w.finish()
        assert copied == summ.statistics.message_count
        s = summary_of(out)
        assert s.statistics.channel_message_counts == summ.statistics.channel_message_counts
        assert all(ci.message_index_offsets == {} for ci in s.chunk_indexes)
        validate(out)
