"""The mcap layer's threads: the on/off switch, the read-ahead and the running CRC."""

from __future__ import annotations

import io
import os
import threading
import zlib

import numpy as np
import pytest

from fswlog import schema
from fswlog.mcap import Writer, pipeline
from fswlog.mcap.pipeline import ReadAhead, RunningCrc, set_threads, threads

FDS = schema.file_descriptor_set()


@pytest.fixture
def restore_threads():
    yield
    set_threads(None)


class TestSwitch:
    def test_default_is_one_per_core(self, restore_threads, monkeypatch):
        monkeypatch.delenv(pipeline.THREADS_ENV, raising=False)
        set_threads(None)
        assert threads() == (os.cpu_count() or 1)

    def test_set_threads_wins_over_the_environment(self, restore_threads, monkeypatch):
        monkeypatch.setenv(pipeline.THREADS_ENV, "3")
        set_threads(None)
        assert threads() == 3
        set_threads(1)
        assert threads() == 1
        set_threads(0)
        assert threads() == (os.cpu_count() or 1)

    @pytest.mark.parametrize("raw", ["", "0", "x", "-2"])
    def test_environment_without_a_count_means_one_per_core(self, restore_threads,
                                                              monkeypatch, raw):
        monkeypatch.setenv(pipeline.THREADS_ENV, raw)
        set_threads(None)
        assert threads() == (os.cpu_count() or 1)

    def test_negative_is_refused(self, restore_threads):
        with pytest.raises(ValueError, match="must be >= 0"):
            set_threads(-1)

    def test_writer_follows_the_switch(self, restore_threads):
        set_threads(1)
        w = Writer(io.BytesIO())
        assert w._pool is None  # everything on the calling thread
        w.finish()
        set_threads(2)
        w = Writer(io.BytesIO())
        assert w._pool is not None
        w.finish()


class TestReadAhead:
    def test_items_in_order_small_and_large(self):
        items = [b"x" * (1 if i % 3 else pipeline.BATCH_BYTES) for i in range(50)]
        items += [b"y"] * (2 * pipeline.BATCH_ITEMS + 5)  # many small: several batches
        with ReadAhead(iter(items), len) as ra:
            got = list(ra)
        assert got == items

    def test_error_comes_after_the_items_before_it(self):
        def source():
            yield 1
            yield 2
            raise OSError("disk gone")

        got = []
        with pytest.raises(OSError, match="disk gone"):
            for x in ReadAhead(source()):
                got.append(x)
        assert got == [1, 2]

    def test_close_stops_the_thread_early(self):
        produced = []

        def source():
            for i in range(10**9):
                produced.append(i)
                yield b"z" * pipeline.BATCH_BYTES  # one batch each

        ra = ReadAhead(source(), len, depth=2)
        it = iter(ra)
        assert next(it) == b"z" * pipeline.BATCH_BYTES
        ra.close()
        assert not ra._thread.is_alive()
        assert len(produced) <= 2 + 3  # the bounded look-ahead, not the source
        assert not any(t.name == "fswlog-mcap-readahead" and t is ra._thread
                       for t in threading.enumerate())


class TestRunningCrc:
    @pytest.mark.parametrize("threaded", [False, True])
    def test_same_as_one_crc_of_everything(self, threaded):
        rng = np.random.default_rng(1)
        parts = [rng.bytes(int(n)) for n in rng.integers(0, 600_000, 40)]
        parts += [rng.bytes(int(n)) for n in rng.integers(0, 20, 200)]
        rng.shuffle(parts)
        crc = RunningCrc(7, threaded=threaded, depth=2)
        for i in range(0, len(parts), 3):
            crc.update(*parts[i:i + 3])
            if i == 30:  # a value in between waits for what came before
                assert crc.value() == zlib.crc32(b"".join(parts[:33]), 7)
        assert crc.value() == zlib.crc32(b"".join(parts), 7)
        crc.close()
        assert crc.value() == zlib.crc32(b"".join(parts), 7)


def _write(threads_: int, message_indexes: bool) -> bytes:
    buf = io.BytesIO()
    w = Writer(buf, chunk_bytes=4096, threads=threads_, message_indexes=message_indexes)
    cid = w.add_channel("/weld", w.add_schema(schema.WELD, FDS))
    rng = np.random.default_rng(5)
    for block in range(7):
        n = 1000 + 37 * block
        t = np.arange(n, dtype=np.uint64) * 1_000_000 + np.uint64(block * 10**10)
        w.write_columns(cid, t, [("time_s", 1, t / 1e9),
                                 ("spindle_torque_nm", 2, rng.normal(size=n))])
        if block == 3:
            w.add_metadata("run", {"a": "b"})  # a record between chunks
    w.finish()
    return buf.getvalue()


@pytest.mark.parametrize("message_indexes", [True, False])
def test_written_bytes_do_not_depend_on_the_threads(message_indexes):
    serial = _write(1, message_indexes)
    assert len(serial) > 10 * 4096 // 4  # many chunks
    assert _write(2, message_indexes) == serial
    assert _write(3, message_indexes) == serial
