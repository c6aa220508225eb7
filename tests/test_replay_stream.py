"""The streaming replay (block by block, constant memory) against the in-memory one."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from mcap.reader import make_reader

from fswlog import dataset, mcap, replay, simulate
from fswlog.errors import InputError, McapError, VerificationError
from fswlog.ingest import ingest
from fswlog.outputs import atomic_output
from fswlog.signals import MAIN_REPLAY_OUTPUTS
from tests.helpers import write_multi_rate_torque_mcap


@pytest.fixture(scope="module")
def closed_loop_mcap(tmp_path_factory):
    """A short simulated closed-loop weld (exp. 11), ingested from its raw CSV."""
    d = tmp_path_factory.mktemp("cl")
    res = simulate.simulate(11, duration_s=12.0)
    csv, toml = simulate.write_raw(res, d, stem="w")
    out = d / "w.mcap"
    ingest(str(csv), str(out), meta=str(toml))
    return out


def in_memory(path):
    log = dataset.read_mcap(path)
    return replay.replay_log(log)


@pytest.mark.parametrize(("block_rows", "outputs"), [(997, "main"), (4096, "all"),
                                                     (1 << 20, None)])
def test_stream_equals_in_memory_bit_for_bit(tmp_path, closed_loop_mcap, block_rows, outputs):
    out = tmp_path / "s.mcap"
    res = replay.stream_replay(str(closed_loop_mcap), str(out), block_rows=block_rows,
                               outputs=outputs)
    assert res is not None and res.streamed
    rep = res.report
    mem_log, mem_rep = in_memory(closed_loop_mcap)
    got = dataset.read_mcap(out)
    assert rep.mode == mem_rep.mode == "closed_loop"
    assert rep.timebase.sample_period_s == mem_rep.timebase.sample_period_s
    assert (rep.held_steps, rep.skipped_steps) == (mem_rep.held_steps, mem_rep.skipped_steps)
    want = set(mem_log.replay) if outputs == "all" else set(MAIN_REPLAY_OUTPUTS)
    assert set(got.replay) == want
    assert len(mem_log.replay) == 16 and want <= set(mem_log.replay)
    for k in want:
        v = mem_log.replay[k]
        assert got.replay[k].view(np.uint64).tolist() == v.view(np.uint64).tolist(), k
    # the input channels travel unchanged
    src = dataset.read_mcap(closed_loop_mcap)
    for k, v in src.signals.items():
        assert np.array_equal(got.signals[k], v, equal_nan=True), k
    t, v = src.sparse["temperature_c"]
    assert np.array_equal(got.sparse["temperature_c"][1], v, equal_nan=True)
    assert got.metadata["replay"]["mode"] == "closed_loop"
    assert got.experiment == src.experiment


def test_stream_verify_is_bit_exact_on_a_simulated_weld(tmp_path, closed_loop_mcap):
    res = replay.stream_replay(str(closed_loop_mcap), None, do_verify=True, block_rows=1500)
    assert res is not None and res.verify is not None
    ver, rep = res.verify, res.report
    assert res.verify_error is None and ver.ok
    assert ver.signals["spindle_speed_set_rpm"].max_abs_diff == 0.0
    assert ver.signals["temperature_hat_c"].max_abs_diff == 0.0
    assert rep.online_max_abs_diff_c == 0.0


def test_stream_verify_finds_a_changed_parameter(closed_loop_mcap):
    res = replay.stream_replay(str(closed_loop_mcap), None, do_verify=True,
                               overrides=("twin.K_i=900",))
    assert res is not None and res.verify is not None
    ver = res.verify
    assert isinstance(res.verify_error, VerificationError)
    assert not ver.ok and ver.signals["temperature_hat_c"].first_step is not None


def test_stream_is_deterministic(tmp_path, closed_loop_mcap):
    for name in ("a.mcap", "b.mcap"):
        replay.stream_replay(str(closed_loop_mcap), str(tmp_path / name), block_rows=2048)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_multi_rate_input_falls_back(tmp_path):
    p = write_multi_rate_torque_mcap(tmp_path / "m.mcap")
    assert replay.stream_replay(str(p), str(tmp_path / "o.mcap")) is None
    assert not (tmp_path / "o.mcap").exists()
    assert [x.name for x in tmp_path.iterdir()] == ["m.mcap"]  # no temp file left


def test_stream_refuses_a_gap_and_leaves_nothing(tmp_path):
    n = 5000
    t = np.arange(n) * 0.001
    t[3000:] += 0.05
    log = dataset.WeldLog(time_s=t)
    for k, v in (("spindle_torque_nm", 110.0), ("spindle_speed_rpm", 1000.0),
                 ("axial_force_n", 8300.0)):
        log.signals[k] = np.full(n, v)
    p = tmp_path / "g.mcap"
    with atomic_output(p) as f:
        dataset.write_mcap(log, f)
    with pytest.raises(InputError, match=r"worst step 0\.051 s at t = 2\.999 s "
                                         r"\(row 3000 → 3001\)"):
        replay.stream_replay(str(p), str(tmp_path / "o.mcap"), block_rows=1000)
    assert not (tmp_path / "o.mcap").exists()
    with pytest.raises(InputError, match=r"worst step 0\.051 s at t = 2\.999 s"):
        replay.replay_log(dataset.read_mcap(p))


def test_stream_of_a_truncated_file_keeps_the_complete_chunks(tmp_path, closed_loop_mcap):
    raw = closed_loop_mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) * 2 // 3])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        res = replay.stream_replay(str(cut), str(tmp_path / "o.mcap"))
    if res is None:  # parameters or channels not reached: the in-memory path handles it
        return
    rep = res.report
    assert any("truncated" in str(w.message) for w in rec)
    assert any("truncated" in w for w in rep.warnings)
    got = dataset.read_mcap(tmp_path / "o.mcap")
    assert 0 < got.n_rows < 12000


def test_replaying_a_replayed_file_replaces_its_replay(tmp_path, closed_loop_mcap):
    first = tmp_path / "r1.mcap"
    second = tmp_path / "r2.mcap"
    replay.stream_replay(str(closed_loop_mcap), str(first))
    res = replay.stream_replay(str(first), str(second), overrides=("twin.K_i=900",))
    assert res is not None  # streamed, not the in-memory fallback
    c = mcap.read(second)
    assert [ch.topic for ch in c.channels.values()].count("/replay") == 1
    got = dataset.read_mcap(second)
    assert got.experiment.twin.K_i == 900.0
    ref = dataset.read_mcap(closed_loop_mcap)
    ref.experiment = replay.params_mod.with_overrides(ref.experiment, ["twin.K_i=900"])
    mem, _ = replay.replay_log(ref)
    assert set(got.replay) == set(MAIN_REPLAY_OUTPUTS)
    for k, v in got.replay.items():
        assert np.array_equal(v, mem.replay[k], equal_nan=True), k


def test_one_verify_path_streamed_or_in_memory(closed_loop_mcap):
    """The streamed verification and the in-memory one find the same, to the bit."""
    kw = dict(do_verify=True, overrides=("twin.K_i=900",))
    streamed = replay.replay_file(str(closed_loop_mcap), None, **kw)
    in_memory = replay.replay_file(str(closed_loop_mcap), None, resample=True, **kw)
    assert streamed.streamed and not in_memory.streamed
    assert streamed.verify is not None and in_memory.verify is not None
    assert streamed.verify == in_memory.verify and not streamed.verify.ok
    assert str(streamed.verify_error) == str(in_memory.verify_error)
    assert streamed.info()["verify"] == in_memory.info()["verify"]


def _ids(path):
    """(schema name, schema id) and (topic, channel id) of an MCAP file, and its
    attachments (name, bytes), read by the official mcap reader."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        atts = [(a.name, a.data) for a in r.iter_attachments()]
    return (sorted((sc.name, sc.id) for sc in s.schemas.values()),
            sorted((c.topic, c.id) for c in s.channels.values()), atts)


def _both_ways(src, d):
    """The streaming replay of *src* and the in-memory one (replay.write_replay)."""
    s, m = d / "s.mcap", d / "m.mcap"
    assert replay.replay_file(str(src), str(s)).streamed
    log, rep = replay.replay_log(dataset.load(str(src)))
    replay.write_replay(log, rep, str(m))
    return _ids(s), _ids(m)


@pytest.mark.parametrize("attach", [False, True])
def test_streaming_and_in_memory_replay_write_the_same_ids_and_attachments(
        tmp_path, closed_loop_mcap, attach):
    raw = tmp_path / "raw"
    raw.mkdir()
    csv, toml = simulate.write_raw(simulate.simulate(11, duration_s=2.0), raw, stem="w")
    src = tmp_path / "w.mcap"
    ingest(str(csv), str(src), meta=str(toml), attach_source=attach)
    streamed, in_memory_ = _both_ways(src, tmp_path)
    assert streamed == in_memory_
    assert ("fswlog.ReplaySample", 3) in streamed[0] and ("/replay", 3) in streamed[1]
    assert [a[0] for a in streamed[2]] == (["w.csv.gz"] if attach else [])
    if attach:
        assert streamed[2][0][1] == csv.read_bytes()
    # a replay of that replay: the older /replay is replaced, with the same ids
    again = tmp_path / "again"
    again.mkdir()
    assert _both_ways(tmp_path / "s.mcap", again) == (streamed, streamed)


@pytest.fixture
def threads_on_small_files(monkeypatch):
    """The mcap thread pipeline on for any file size (it starts at 4 MiB otherwise)."""
    monkeypatch.setattr(mcap.pipeline, "THREADED_MIN_FILE_BYTES", 0)
    yield
    mcap.pipeline.set_threads(None)


def test_stream_bytes_do_not_depend_on_the_threads(tmp_path, closed_loop_mcap,
                                                   threads_on_small_files):
    outs = []
    for n in (1, 2, 3):
        mcap.pipeline.set_threads(n)
        out = tmp_path / f"t{n}.mcap"
        res = replay.stream_replay(str(closed_loop_mcap), str(out), block_rows=997)
        assert res is not None and res.streamed
        outs.append(out.read_bytes())
    assert outs[1] == outs[0] and outs[2] == outs[0]


def test_threaded_stream_names_the_bad_chunk_and_leaves_nothing(tmp_path, closed_loop_mcap,
                                                                threads_on_small_files):
    raw = bytearray(closed_loop_mcap.read_bytes())
    assert mcap.read(closed_loop_mcap).chunks >= 3
    with open(closed_loop_mcap, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[1]  # a chunk with others after it
    raw[ci.chunk_start_offset + ci.chunk_length - ci.compressed_size // 2] ^= 0x5A
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    errors = []
    for n in (1, 2):
        mcap.pipeline.set_threads(n)
        out = tmp_path / f"o{n}.mcap"
        with pytest.raises(McapError) as info:
            replay.stream_replay(str(bad), str(out))
        errors.append(str(info.value))
        assert not out.exists()
    assert errors[0] == errors[1]
    assert f"record at byte {ci.chunk_start_offset}: " in errors[0]
    assert [p.name for p in tmp_path.iterdir()] == ["bad.mcap"]
