"""Properties of fswlog's readers, model, engine and round trips (hypothesis).

Already covered elsewhere, and not repeated here:

- the CSV reader on arbitrary bytes with no required signal:
  tests/io/test_tabular.py::test_garbage_gives_input_error_or_table; repr floats read
  back bit for bit: ::test_repr_round_trip_is_bit_identical;
- fswlog.mcap.read on arbitrary bytes and on every prefix of a good file:
  tests/mcap/test_reader.py::test_read_arbitrary_bytes, ::TestBadInputs::test_every_cut_is_handled;
- M_p non-increasing in T for the Table A1 materials, T in [-50, 700] °C:
  tests/model/test_torque.py::test_process_torque_non_increasing_in_T;
- the observer's steady state at six fixed points (seed friction):
  tests/model/test_observer.py::test_converges_to_constant_input_steady_state;
- fswlog.engine.run cut into random chunks with the state carried equals one pass:
  tests/test_engine.py::test_chunked_equals_one_pass_compiled / _reference;
- the streaming replay equals the in-memory one at three block sizes:
  tests/test_replay_stream.py::test_stream_equals_in_memory_bit_for_bit.

Added here (mostly across modules): the CSV reader with the default required signals on
arbitrary and on mutated good files (plain and gzip); the Parquet / MAT / MF4 readers
on arbitrary and mutated bytes; dataset.read_mcap and the streaming replay on mutated
good MCAP files (they raise only fswlog's errors, and what they return is a prefix of
the original); read_mcap on well-formed MCAP files with odd layouts (it raises only
fswlog's errors, and what it returns exports); M_p non-increasing for *any valid*
material and tool, both variants, and the same bits from both engines there; the
observer converging for any well-conditioned constant input; the streaming replay
equal to the in-memory one at any block size; CSV → ingest → export (CSV and
Parquet) giving back the same float64 bits, for any line ending.

Every bug these found is pinned with @example (see the comments beside them).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gzip
import io
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from fswlog import dataset, engine, mcap, params, replay, schema
from fswlog.errors import FswlogError, FswlogWarning
from fswlog.io import read_table
from fswlog.model import spindle, torque
from fswlog.params import ALLOY_TABLE, Experiment, ExperimentInfo, Material, Tool, Twin
from fswlog.signals import LOG_SIGNALS, MAGNITUDE_SIGNALS, MAIN_REPLAY_OUTPUTS
from tests.reliability.builders import cli, csv_text, weld_columns

RAW = Path(__file__).resolve().parent.parent / "data" / "raw"
FIXTURE_HEALTH = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def same_bits(a, b) -> bool:
    """Equal float64 bits, every NaN counting as the same NaN."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return False
    nan = np.isnan(a) & np.isnan(b)
    return bool(np.array_equal(bits(a)[~nan], bits(b)[~nan]) and np.array_equal(
        np.isnan(a), np.isnan(b)))


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("props")


@contextlib.contextmanager
def quiet():
    """Warnings are not what these properties are about (the corpus tests them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


# --- mutations of a good file -------------------------------------------------------------


@st.composite
def mutations(draw, size: int, pieces: list[bytes]):
    """A list of edits of a file of *size* bytes: flip, insert, delete, duplicate, cut."""
    out = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "insert", "delete", "duplicate", "cut"]))
        pos = draw(st.integers(0, max(0, size - 1)))
        if kind == "flip":
            out.append((kind, pos, draw(st.integers(1, 255))))
        elif kind == "insert":
            piece = st.sampled_from(pieces) | st.binary(min_size=1, max_size=8)
            out.append((kind, pos, draw(piece)))
        else:
            out.append((kind, pos, draw(st.integers(1, 64))))
    return out


def mutate(raw: bytes, edits) -> bytes:
    b = bytearray(raw)
    for kind, pos, arg in edits:
        pos = min(pos, max(0, len(b) - 1))
        if not b:
            break
        if kind == "flip":
            b[pos] ^= arg
        elif kind == "insert":
            b[pos:pos] = arg
        elif kind == "delete":
            del b[pos:pos + arg]
        elif kind == "duplicate":
            b[pos:pos] = b[pos:pos + arg]
        else:
            del b[pos:]
    return bytes(b)


# --- the CSV reader ------------------------------------------------------------------------

GOOD_CSV = ("# a comment line\n" + csv_text(weld_columns(30))).encode()
CSV_PIECES = [b",", b";", b"\t", b"\n", b"\r\n", b"\r", b'"', b"#", b" ", b"nan", b"inf",
              b"-", b"1e999", b"1e-999", b"x", b"\xff", b"\x00", b"\xef\xbb\xbf",
              b"time_s", b"axial_force_n [kN]", b"controller_active", b",,,,,,", b"\n\n"]


def read_csv_bytes(work: Path, name: str, raw: bytes):
    p = work / name
    p.write_bytes(raw)
    with quiet():
        try:
            t = read_table(p)
        except FswlogError as err:
            assert err.path is not None and str(p) in str(err)
            return None
    t_s = t.columns["time_s"]
    assert t.n_rows >= 1 and len(t_s) == t.n_rows
    assert np.all(np.isfinite(t_s)) and np.all(np.diff(t_s) > 0)
    for name_, col in t.columns.items():
        assert col.dtype == np.float64 and len(col) == t.n_rows, name_
    return t


@settings(max_examples=120, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(blob=st.one_of(st.binary(max_size=300),
                      st.lists(st.sampled_from(CSV_PIECES + [b"0", b"1", b".", b"2"]),
                               max_size=60).map(b"".join)),
       suffix=st.sampled_from([".csv", ".tsv", ".txt", ".csv.gz"]))
@example(blob=b"time_s\r" + b"1\r" * 3, suffix=".csv")
def test_csv_reader_on_arbitrary_bytes_raises_only_fswlog_errors(work, blob, suffix):
    raw = gzip.compress(blob, mtime=0) if suffix.endswith(".gz") else blob
    read_csv_bytes(work, "fuzz" + suffix, raw)


@settings(max_examples=150, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(edits=mutations(len(GOOD_CSV), CSV_PIECES), gz=st.booleans())
# a file whose line ends are all CR (classic Mac) was read as one line: now read as rows
@example(edits=[("flip", i, 0x0A ^ 0x0D) for i, c in enumerate(GOOD_CSV) if c == 0x0A],
         gz=False)
def test_csv_reader_on_mutated_good_file_raises_only_fswlog_errors(work, edits, gz):
    raw = mutate(GOOD_CSV, edits)
    t = read_csv_bytes(work, "mut.csv.gz" if gz else "mut.csv",
                       gzip.compress(raw, mtime=0) if gz else raw)
    if edits and all(e[0] == "flip" and e[2] == 0x0A ^ 0x0D for e in edits) and t is not None:
        assert t.n_rows == 30  # CR-only line ends read as the same rows


# --- the binary readers ----------------------------------------------------------------------

BINARY = {".parquet": RAW / "canonical.parquet", ".mat": RAW / "canonical.mat",
          ".mf4": RAW / "foreign.mf4"}


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(suffix=st.sampled_from(sorted(BINARY)), data=st.data())
def test_binary_readers_on_mutated_files_raise_only_fswlog_errors(work, suffix, data):
    if suffix == ".mf4":
        pytest.importorskip("asammdf")
    good = BINARY[suffix].read_bytes()
    raw = data.draw(st.one_of(st.binary(max_size=200),
                              mutations(len(good), [b"\x00" * 8, b"\xff" * 8]).map(
                                  lambda e: mutate(good, e))))
    p = work / f"bin{suffix}"
    p.write_bytes(raw)
    import logging

    logging.getLogger("asammdf").setLevel(logging.CRITICAL)
    with quiet():
        try:
            t = read_table(p, required=())
        except FswlogError as err:
            assert str(p) in str(err)
            return
    assert np.all(np.diff(t.columns["time_s"]) > 0)


# --- MCAP: mutated good files --------------------------------------------------------------


def _good_log(n: int = 240) -> dataset.WeldLog:
    cols = weld_columns(n, 0.01, tc_every=10)
    t = cols["time_s"]
    log = dataset.WeldLog(time_s=t, experiment=Experiment())
    for k in ("spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"):
        log.signals[k] = cols[k]
    T = cols["temperature_c"]
    ok = ~np.isnan(T)
    log.sparse["temperature_c"] = (t[ok], T[ok])
    log.extra["coolant_l_min"] = np.linspace(0.0, 1.0, n)
    log.extra_text["operator_note"] = [f"row {i}" for i in range(n)]
    log.metadata["provenance"] = {"source_file": "w.csv"}
    return log


def _good_mcap_bytes() -> bytes:
    buf = io.BytesIO()
    dataset.write_mcap(_good_log(), buf)
    return buf.getvalue()


GOOD_MCAP = _good_mcap_bytes()
GOOD_LOG = _good_log()
MCAP_PIECES = [mcap.MAGIC, b"\x00" * 9, b"\xff" * 9, b"\x06" + b"\xff" * 8]


def check_prefix(log: dataset.WeldLog) -> None:
    """What a damaged file yields is the original's beginning, bit for bit."""
    n = log.n_rows
    assert 0 < n <= GOOD_LOG.n_rows
    assert same_bits(log.time_s, GOOD_LOG.time_s[:n])
    for k, v in log.signals.items():
        assert same_bits(v, GOOD_LOG.signals[k][:n]), k
    for k, (ts, vs) in log.sparse.items():
        t0, v0 = GOOD_LOG.sparse[k]
        m = len(ts)
        assert same_bits(ts, t0[:m]) and same_bits(vs, v0[:m]), k
    for k, v in log.extra.items():
        assert same_bits(v, GOOD_LOG.extra[k][:n]), k
    for k, v in log.extra_text.items():
        assert v == GOOD_LOG.extra_text[k][:n], k


@settings(max_examples=200, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(edits=mutations(len(GOOD_MCAP), MCAP_PIECES))
@example(edits=[("cut", 30, 1)])  # the 30-byte file
def test_read_mcap_on_mutated_good_file(work, edits):
    p = work / "mut.mcap"
    p.write_bytes(mutate(GOOD_MCAP, edits))
    with quiet():
        try:
            log = dataset.read_mcap(p)
        except FswlogError as err:
            assert err.path == str(p) or str(p) in str(err)
            return
    check_prefix(log)


@settings(max_examples=80, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(edits=mutations(len(GOOD_MCAP), MCAP_PIECES))
def test_streaming_replay_on_mutated_good_file(work, edits):
    """The streaming replay reads with mcapio.scan: only fswlog's errors, no output and
    no temporary file when it fails, a readable output with at most the original rows
    when it does not."""
    d = work / "stream"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    p = d / "mut.mcap"
    p.write_bytes(mutate(GOOD_MCAP, edits))
    out = d / "out.mcap"
    with quiet():
        try:
            res = replay.stream_replay(str(p), str(out))
            if res is None:  # not streamable: the command falls back to this
                log, rep = replay.replay_log(dataset.load(p))
                replay.write_replay(log, rep, str(out))
        except FswlogError:
            assert sorted(x.name for x in d.iterdir()) == ["mut.mcap"]
            return
        got = dataset.read_mcap(out)
    assert 0 < got.n_rows <= GOOD_LOG.n_rows
    assert same_bits(got.time_s, GOOD_LOG.time_s[:got.n_rows])
    assert sorted(x.name for x in d.iterdir()) == ["mut.mcap", "out.mcap"]


# --- MCAP: well-formed files with odd layouts (another tool, a hand-made file) -------------

WELD = schema.message_class(schema.WELD)
REPLAY_MSG = schema.message_class(schema.REPLAY)
EXTRA_MSG = schema.message_class(schema.EXTRA)
TEXT_MSG = schema.message_class(schema.EXTRA_TEXT)


def _payload(kind: str, i: int, t: float) -> bytes:
    if kind == "weld":
        return WELD(time_s=t, spindle_torque_nm=20.0 + i, spindle_speed_rpm=1000.0,
                    axial_force_n=8000.0, temperature_c=400.0 + i).SerializeToString()
    if kind == "weld_no_time":
        return WELD(spindle_torque_nm=20.0).SerializeToString()
    if kind == "replay":
        return REPLAY_MSG(time_s=t, temperature_hat_replay_c=400.0).SerializeToString()
    if kind == "extra2":
        return EXTRA_MSG(time_s=t, values=[1.0, 2.0]).SerializeToString()
    if kind == "extra_ragged":
        return EXTRA_MSG(time_s=t, values=[1.0] * (1 + i % 3)).SerializeToString()
    if kind == "text":
        return TEXT_MSG(time_s=t, values=["a", "b"]).SerializeToString()
    if kind == "empty":
        return b""
    return b"\xff\xfe\x01"  # garbage


CHANNEL = st.fixed_dictionaries({
    "topic": st.sampled_from(["/weld", "/weld/temperature_c", "/weld/spindle_speed_set_rpm",
                              "/weld/extra", "/weld/extra_text", "/replay", "/weld/foo",
                              "/imu"]),
    "schema": st.sampled_from([schema.WELD, schema.REPLAY, schema.EXTRA, schema.EXTRA_TEXT,
                               "acme.Thing"]),
    "encoding": st.sampled_from(["protobuf", "protobuf", "json"]),
    "columns": st.sampled_from([None, '["a", "b"]', '["a"]', "{not json", "5", "[1, 2]"]),
    "n": st.integers(0, 6),
    "payload": st.sampled_from(["weld", "weld_no_time", "replay", "extra2", "extra_ragged",
                                "text", "empty", "garbage"]),
    "time": st.sampled_from(["up", "up", "flat", "down", "nan"]),
})


def _odd_mcap(path: Path, channels: list[dict], with_base: bool) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(library="odd")
        fds = schema.file_descriptor_set()
        sids: dict[str, int] = {}
        specs = ([{"topic": "/weld", "schema": schema.WELD, "encoding": "protobuf",
                   "columns": None, "n": 6, "payload": "weld", "time": "up"}]
                 if with_base else []) + channels
        for c in specs:
            if c["schema"] not in sids:
                sids[c["schema"]] = w.register_schema(c["schema"], "protobuf", fds)
            meta = {} if c["columns"] is None else {"columns": c["columns"]}
            cid = w.register_channel(c["topic"], c["encoding"], sids[c["schema"]],
                                     metadata=meta)
            for i in range(c["n"]):
                t = {"up": i * 0.01, "flat": 0.5, "down": 1.0 - i * 0.01,
                     "nan": math.nan if i == 2 else i * 0.01}[c["time"]]
                w.add_message(cid, log_time=i, publish_time=i, sequence=i,
                              data=_payload(c["payload"], i, t))
        w.finish()


@settings(max_examples=250, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(channels=st.lists(CHANNEL, max_size=4), with_base=st.booleans())
# each of these crashed read_mcap (JSONDecodeError, TypeError, IndexError, KeyError) or
# gave a log whose channels had other row counts than /weld (export then crashed):
@example(channels=[{"topic": "/weld/extra", "schema": schema.EXTRA, "encoding": "protobuf",
                    "columns": "{not json", "n": 6, "payload": "extra2", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/weld/extra", "schema": schema.EXTRA, "encoding": "protobuf",
                    "columns": "5", "n": 6, "payload": "extra2", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/weld/extra", "schema": schema.EXTRA, "encoding": "protobuf",
                    "columns": '["a"]', "n": 6, "payload": "extra2", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/weld/temperature_c", "schema": schema.WELD,
                    "encoding": "protobuf", "columns": None, "n": 3,
                    "payload": "weld_no_time", "time": "up"}], with_base=True)
@example(channels=[{"topic": "/replay", "schema": schema.WELD, "encoding": "protobuf",
                    "columns": None, "n": 6, "payload": "weld", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/replay", "schema": schema.REPLAY, "encoding": "protobuf",
                    "columns": None, "n": 3, "payload": "replay", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/weld/extra", "schema": schema.EXTRA, "encoding": "protobuf",
                    "columns": '["a", "b"]', "n": 2, "payload": "extra2", "time": "up"}],
         with_base=True)
@example(channels=[{"topic": "/weld", "schema": schema.WELD, "encoding": "protobuf",
                    "columns": None, "n": 6, "payload": "weld", "time": "down"}],
         with_base=False)
@example(channels=[{"topic": "/weld", "schema": schema.WELD, "encoding": "protobuf",
                    "columns": None, "n": 6, "payload": "weld", "time": "nan"}],
         with_base=False)
def test_read_mcap_on_odd_layouts(work, channels, with_base):
    """Valid MCAP, odd content: read_mcap raises only fswlog's errors, and a log it
    returns is consistent (every per-row channel has the rows of /weld, clocks strictly
    increasing) so that export and the base-clock view work."""
    p = work / "odd.mcap"
    _odd_mcap(p, channels, with_base)
    from fswlog.export import table

    with quiet():
        try:
            log = dataset.read_mcap(p)
        except FswlogError as err:
            assert str(p) in str(err)
            return
        n = log.n_rows
        assert n >= 1 and np.all(np.isfinite(log.time_s)) and np.all(np.diff(log.time_s) > 0)
        for group in (log.signals, log.extra, log.replay or {}):
            assert all(len(v) == n and v.ndim == 1 for v in group.values())
        assert all(len(v) == n for v in log.extra_text.values())
        for ts, vs in log.sparse.values():
            assert len(ts) == len(vs) and np.all(np.diff(ts) > 0)
        tbl, _held = table(log)
        assert tbl.num_rows == n


# --- the torque model -----------------------------------------------------------------------


@st.composite
def valid_material_and_tool(draw):
    """Any material and tool params.validate accepts (within generous physical ranges)."""
    alloy = draw(st.sampled_from(list(ALLOY_TABLE)))
    base = ALLOY_TABLE[alloy]
    logu = lambda lo, hi: st.floats(math.log(lo), math.log(hi)).map(math.exp)  # noqa: E731
    T_inf = draw(st.floats(-50.0, 100.0))
    mat = Material(**{**base, **{
        "mu": draw(st.floats(0.0, 2.0)), "j": draw(logu(0.1, 5000.0)),
        "A_mpa": draw(logu(1.0, 2000.0)), "B_mpa": draw(st.floats(0.0, 2000.0)),
        "C": draw(st.floats(0.0, 0.5)), "m": draw(logu(0.05, 10.0)),
        "k": draw(logu(0.05, 2.0)), "eps0_per_s": draw(logu(1e-3, 1e3)),
        "T_inf_c": T_inf, "T_m_c": T_inf + draw(st.floats(50.0, 1500.0)),
        "w_mm": draw(logu(0.01, 10.0)), "E_mpa": draw(logu(1e3, 5e5)),
    }})
    r_s = draw(st.floats(3.0, 40.0))
    tool = Tool(r_s_mm=r_s, r_p_mm=draw(st.floats(0.5, r_s / 3)),
                l_p_mm=draw(st.floats(0.0, 10.0)), alpha_p_deg=draw(st.floats(0.0, 20.0)))
    exp = Experiment(experiment=ExperimentInfo(alloy=alloy), tool=tool, material=mat)
    try:
        params.validate(exp)
    except FswlogError:
        assume(False)
    return mat, tool


@settings(max_examples=400, deadline=None)
@given(mt=valid_material_and_tool(), friction=st.sampled_from(["seed", "coulomb"]),
       T1=st.floats(-300.0, 2500.0), dT=st.floats(0.0, 2000.0), n=st.floats(0.0, 1e5),
       F=st.floats(0.0, 1e7))
# j = 2000 (coulomb): (τ_f/τ_s)^j underflowed to 0, so M_p was 0 at low T and rose to
# τ_f's torque at high T; the sliding limit fixed it
@example(mt=(dataclasses.replace(Material(**ALLOY_TABLE["EN AW-6082-T6"]), j=2000.0), Tool()),
         friction="coulomb", T1=500.0, dT=60.0, n=1000.0, F=8000.0)
# j = 2000 (seed) near T_m: CPython's float ** raised OverflowError (reference engine crash)
@example(mt=(dataclasses.replace(Material(**ALLOY_TABLE["EN AW-6082-T6"]), j=2000.0), Tool()),
         friction="seed", T1=587.0, dT=0.9, n=1000.0, F=8000.0)
def test_process_torque_never_increases_with_temperature(mt, friction, T1, dT, n, F):
    mat, tool = mt
    m1 = torque.process_torque_nm(T1, n, F, mat, tool, friction)
    m2 = torque.process_torque_nm(T1 + dT, n, F, mat, tool, friction)
    assert m1 >= 0.0 and m2 >= 0.0
    assert m2 <= m1 * (1 + 1e-12) + 1e-12
    arr = torque.process_torque_nm(np.array([T1, T1 + dT]), n, F, mat, tool, friction)
    assert arr[1] <= arr[0] * (1 + 1e-12) + 1e-12
    s = torque.process_torque_sensitivity_nm_per_k(T1, n, F, mat, tool, friction)
    assert s >= 0.0 and math.isfinite(s)


@pytest.mark.parametrize("friction", ["seed", "coulomb"])
@pytest.mark.parametrize("j", [2.0, 60.0, 2000.0])
def test_both_engines_agree_where_the_sliding_limit_applies(friction, j):
    """The sliding limit and the overflow rule are in the kernel and the reference path
    alike: same bits, for forces from 1e-300 N (deep in the limit) to 3e4 N."""
    mat = dataclasses.replace(Material(**ALLOY_TABLE["EN AW-6082-T6"]), j=j)
    exp = Experiment(material=mat, twin=Twin(friction=friction))
    rng = np.random.default_rng(7)
    N = 400
    F = 10.0 ** rng.uniform(-300, 4.5, N)
    inputs = engine.ReplayInputs(rng.uniform(0.0, 60.0, N), rng.uniform(0.0, 3000.0, N), F)
    a = engine.run(inputs, exp, 0.001, engine="compiled")
    b = engine.run(inputs, exp, 0.001, engine="reference")
    for k in a.outputs:
        assert same_bits(a.outputs[k], b.outputs[k]), k


# --- the observer ----------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(alloy=st.sampled_from(list(ALLOY_TABLE)), friction=st.sampled_from(["seed", "coulomb"]),
       n=st.floats(300.0, 3000.0), F=st.floats(2000.0, 30000.0), u=st.floats(0.02, 0.99),
       start=st.floats(0.0, 1.0))
def test_observer_settles_where_the_model_torque_matches(alloy, friction, n, F, u, start):
    """Constant inputs, for long enough: T̂ settles to the T where the model torque equals
    the measured torque, from any start value, wherever the model can resolve T
    (sensitivity at or above the ill-conditioning threshold)."""
    mat = Material(**ALLOY_TABLE[alloy])
    T_true = mat.T_inf_c + u * (mat.T_m_c - mat.T_inf_c)
    T_init = mat.T_inf_c + start * (mat.T_m_c - mat.T_inf_c)
    exp = Experiment(experiment=ExperimentInfo(alloy=alloy), material=mat,
                     twin=Twin(friction=friction, T_init_c=T_init))
    sens = torque.process_torque_sensitivity_nm_per_k(T_true, n, F, mat, exp.tool, friction)
    assume(sens >= exp.twin.sensitivity_threshold_nm_per_k)
    M_p = torque.process_torque_nm(T_true, n, F, mat, exp.tool, friction)
    M = M_p + spindle.idle_torque_nm(n, exp.twin.idle_torque_table)
    N = 20000
    res = engine.run(engine.ReplayInputs([M] * N, [n] * N, [F] * N), exp, 0.001)
    out = res.outputs
    T_hat = out["temperature_hat_replay_c"]
    assert abs(out["torque_error_nm"][-1]) <= 1e-9 * max(1.0, M)
    assert np.ptp(T_hat[-200:]) <= 1e-9 * T_true
    assert T_hat[-1] == pytest.approx(T_true, abs=1e-6)
    assert torque.process_torque_nm(T_hat[-1], n, F, mat, exp.tool, friction) == pytest.approx(
        M_p, rel=1e-9, abs=1e-9)


# --- replay in blocks ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def closed_loop(tmp_path_factory) -> Path:
    """A short simulated closed-loop weld (paper exp. 12), ingested."""
    from fswlog import simulate

    d = tmp_path_factory.mktemp("cl")
    res = simulate.simulate(12, duration_s=3.0)
    csv_path, toml = simulate.write_raw(res, d, stem="w")
    r = cli("ingest", csv_path, "-o", d / "w.mcap", "--meta", toml)
    assert r.exit_code == 0, r.output
    return d / "w.mcap"


@settings(max_examples=12, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(block_rows=st.integers(37, 4000))
def test_streaming_replay_in_any_blocks_equals_one_pass(work, closed_loop, block_rows):
    """The streaming replay cuts the log into blocks of *block_rows* rows and carries
    the engine state: its outputs equal the in-memory replay's, bit for bit."""
    with quiet():
        mem_log, _rep = replay.replay_log(dataset.read_mcap(closed_loop))
        out = work / f"s{block_rows}.mcap"
        replay.stream_replay(str(closed_loop), str(out), block_rows=block_rows)
        got = dataset.read_mcap(out)
    assert sorted(got.replay) == sorted(MAIN_REPLAY_OUTPUTS)  # fswlog replay's default
    for k, v in got.replay.items():
        assert same_bits(v, mem_log.replay[k]), k
    out.unlink()


# --- CSV → ingest → export gives the same bits -------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
     0.1, 1e-310])
SIGNALS = [s.name for s in LOG_SIGNALS[1:] if s.name != "controller_active"]


@st.composite
def canonical_tables(draw):
    n = draw(st.integers(1, 25))
    t0 = draw(st.sampled_from([0.0, -3.5, 1.7e9, 1.7e12]) | st.floats(-1e6, 1e6))
    steps = draw(st.lists(st.floats(1e-6, 5.0), min_size=n - 1, max_size=n - 1))
    t = [t0]
    for s in steps:
        t.append(t[-1] + max(s, 4 * math.ulp(t[-1])))
    names = draw(st.lists(st.sampled_from(SIGNALS), unique=True, min_size=0, max_size=5))
    for required in ("axial_force_n", "spindle_speed_rpm", "spindle_torque_nm"):
        if required not in names:
            names.insert(0, required)
    cols: dict[str, list] = {"time_s": t}
    for name in names:
        vals = draw(st.lists(anyfloat | st.none(), min_size=n, max_size=n))
        cols[name] = vals  # None = an empty cell
    if draw(st.booleans()):
        cols["controller_active"] = draw(st.lists(st.sampled_from([0.0, 1.0, None]),
                                                  min_size=n, max_size=n))
    if draw(st.booleans()):
        cols["coolant_l_min"] = draw(st.lists(finite, min_size=n, max_size=n))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    return cols, newline


def _cell(v) -> str:
    return "" if v is None else repr(float(v))


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE_HEALTH)
@given(data=canonical_tables(), fmt=st.sampled_from(["csv", "parquet"]))
# time_s in Unix milliseconds labelled s: the nanosecond log times overflowed (a
# RuntimeWarning and garbage MCAP log times)
@example(data=({"time_s": [1.7e12, 1.7e12 + 1.0], "axial_force_n": [8000.0, 8000.0],
                "spindle_speed_rpm": [1000.0, 1000.0], "spindle_torque_nm": [20.0, 20.0]},
               "\n"), fmt="csv")
# CR-only line ends (a classic-Mac spreadsheet export) were read as one line
@example(data=({"time_s": [0.0, 0.5], "axial_force_n": [8000.0, 8000.0],
                "spindle_speed_rpm": [1000.0, 1000.0], "spindle_torque_nm": [20.0, None]},
               "\r"), fmt="csv")
def test_export_after_ingest_gives_back_the_same_bits(work, data, fmt):
    cols, newline = data
    names = list(cols)
    n = len(cols["time_s"])
    text = newline.join([",".join(names)] + [",".join(_cell(cols[k][i]) for k in names)
                                             for i in range(n)]) + newline
    d = work / "rt"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    src = d / "w.csv"
    src.write_text(text, newline="")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)  # random data is often implausible
        warnings.simplefilter("error", RuntimeWarning)
        r = cli("ingest", src, "-o", d / "w.mcap")
        assert r.exit_code == 0, r.output
        assert "RuntimeWarning" not in r.stderr, r.stderr
        out = d / f"e.{fmt}"
        r = cli("export", d / "w.mcap", "-o", out, "--no-hold")
        assert r.exit_code == 0, r.output
    if fmt == "csv":
        with quiet():
            back = read_table(out, required=())
        got = {k: back.columns.get(k, back.extra.get(k)) for k in names}
        present = {k: back.present.get(k) for k in names}
    else:
        import pyarrow.parquet as pq

        tbl = pq.read_table(out)
        cols_out = {k: tbl.column(k) for k in names if k in tbl.column_names}
        got = {k: np.asarray(c.to_numpy(zero_copy_only=False), dtype=np.float64)
               if (c := cols_out.get(k)) is not None else None for k in names}
        present = {k: ~np.asarray(c.is_null().to_numpy(zero_copy_only=False))
                   if (c := cols_out.get(k)) is not None else None for k in names}
    for k in names:
        if got[k] is None:  # a column of empty cells only: no sample to keep
            assert all(v is None for v in cols[k]), k
            continue
        raw = np.array([np.nan if v is None else v for v in cols[k]], dtype=np.float64)
        want = np.where(np.isfinite(raw), raw, np.nan)  # not finite: NaN, by design
        if k in MAGNITUDE_SIGNALS:
            want = np.abs(want)
        assert same_bits(got[k], want), k
        if present[k] is not None and k != "coolant_l_min":
            assert np.array_equal(present[k], [v is not None for v in cols[k]]), k
