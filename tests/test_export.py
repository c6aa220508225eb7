"""fswlog.export: every channel on the base clock to CSV or Parquet, bit-exact round trips."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import dataset
from fswlog.export import export
from fswlog.ingest import ingest
from fswlog.signals import LOG_SIGNALS
from tests.helpers import write_canonical_csv


def test_csv_mcap_export_round_trip_is_bit_exact(tmp_path):
    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src)
    ingest(str(src), str(tmp_path / "w.mcap"))
    export(dataset.read_mcap(tmp_path / "w.mcap"), tmp_path / "out.csv")
    from fswlog.io import read_table

    back = read_table(str(tmp_path / "out.csv"))
    assert list(back.columns) == [s.name for s in LOG_SIGNALS]  # data-model order
    for name, v in cols.items():
        assert back.columns[name].view(np.uint64).tolist() == v.view(np.uint64).tolist(), name


def test_parquet_export_round_trip(tmp_path):
    import pyarrow.parquet as pq

    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src, all_signals=False)
    ingest(str(src), str(tmp_path / "w.mcap"))
    export(dataset.read_mcap(tmp_path / "w.mcap"), tmp_path / "out.parquet")
    t = pq.read_table(tmp_path / "out.parquet")
    for name, v in cols.items():
        assert np.array_equal(t.column(name).to_numpy(), v)


def test_unknown_export_format(tmp_path):
    from fswlog.errors import InputError
    from fswlog.export import export_format

    assert export_format("a.CSV") == "csv" and export_format("a.pq") == "parquet"
    with pytest.raises(InputError, match=r"unknown export format '\.xlsx'; use \.csv or "
                                         r"\.parquet"):
        export_format(str(tmp_path / "a.xlsx"))


def _replayed(tmp_path):
    """The canonical CSV ingested with an experiment file and replayed: flags in /weld
    and /replay, parameters in the metadata."""
    from fswlog.replay import replay_log

    src = tmp_path / "weld.csv"
    write_canonical_csv(src)
    (tmp_path / "weld.toml").write_text('[experiment]\nid = "exp-x"\nalloy = "EN AW-6082-T6"\n'
                                        "welding_speed_mm_min = 200.0\n")
    ingest(str(src), str(tmp_path / "w.mcap"))
    log, _rr = replay_log(dataset.read_mcap(tmp_path / "w.mcap"), mode="off")
    return log


def test_parquet_carries_units_parameters_and_provenance(tmp_path):
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from fswlog.export import METADATA_KEYS
    from fswlog.signals import LOG_BY_NAME, REPLAY_BY_NAME

    log = _replayed(tmp_path)
    export(log, tmp_path / "out.parquet")
    schema = pq.read_schema(tmp_path / "out.parquet")
    for f in schema:
        sig = LOG_BY_NAME.get(f.name) or REPLAY_BY_NAME[f.name]
        assert f.metadata[b"unit"].decode() == sig.unit, f.name
    meta = {k.decode(): json.loads(v) for k, v in schema.metadata.items()
            if k.decode().startswith("fswlog.")}
    assert sorted(meta) == sorted(METADATA_KEYS)
    assert meta["fswlog.units"]["temperature_c"] == "°C"
    assert meta["fswlog.units"]["controller_active"] == "1"
    assert meta["fswlog.parameters"]["experiment"]["id"] == "exp-x"
    assert meta["fswlog.parameters"]["experiment"]["welding_speed_mm_min"] == 200.0
    # the provenance is what fswlog.read returns besides the parameters
    _df, read_meta = dataset.read(tmp_path / "w.mcap")
    assert meta["fswlog.provenance"] == {k: v for k, v in read_meta.items()
                                         if k != "parameters"}
    assert meta["fswlog.provenance"]["provenance"]["source_format"] == "csv"
    # flags are 8-bit integers, the other signals doubles
    assert schema.field("controller_active").type == pa.int8()
    assert schema.field("input_held").type == pa.int8()
    assert schema.field("temperature_c").type == pa.float64()


def test_flags_are_integers_in_csv_and_parquet_and_read_gives_the_same_dtypes(tmp_path):
    import pandas as pd

    log = _replayed(tmp_path)
    export(log, tmp_path / "out.csv")
    export(log, tmp_path / "out.parquet")
    from fswlog.dataset import FLAG_SIGNALS, to_dataframe

    text = (tmp_path / "out.csv").read_text().splitlines()
    header = text[0].split(",")
    flags = [i for i, h in enumerate(header) if h in FLAG_SIGNALS]
    assert {header[i] for i in flags} >= {"controller_active", "input_held", "step_skipped",
                                          "soft_sensor_ill_conditioned"}
    cells = {line.split(",")[i] for line in text[1:] for i in flags}
    assert cells <= {"0", "1", ""} and "1" in cells
    df = to_dataframe(log)
    pq_df = pd.read_parquet(tmp_path / "out.parquet", dtype_backend="numpy_nullable")
    for name in df.columns:
        want = "Int8" if name in FLAG_SIGNALS else "float64"
        assert str(df[name].dtype) == want, name
        assert str(pq_df[name].dtype) == ("Float64" if want == "float64" else want), name
    assert df["controller_active"].tolist() == pq_df["controller_active"].tolist()


def test_a_flag_with_other_values_stays_float(tmp_path):
    import pyarrow.parquet as pq

    from fswlog.dataset import WeldLog

    t = np.arange(4) * 0.01
    log = WeldLog(time_s=t, signals={"controller_active": np.array([0.0, 0.5, 1.0, np.nan])})
    export(log, tmp_path / "odd.parquet")
    col = pq.read_table(tmp_path / "odd.parquet").column("controller_active")
    assert str(col.type) == "double" and col.to_pylist()[1] == 0.5


def test_exported_parquet_ingests_back_with_its_units(tmp_path):
    log = _replayed(tmp_path)
    export(log, tmp_path / "out.parquet")
    from fswlog.io import read_table

    back = read_table(str(tmp_path / "out.parquet"))
    for name in ("temperature_c", "controller_active", "spindle_torque_nm"):
        assert np.array_equal(back.columns[name], log.signal(name)[0], equal_nan=True), name


def test_csv_unix_seconds_read_back_as_seconds_not_as_a_date_time_clock(tmp_path):
    """An integral first time of 10–19 digits (Unix seconds) written as ``1700000000``
    was read back as an epoch date-time clock (time_s from 0)."""
    from fswlog.dataset import WeldLog
    from fswlog.io import read_table

    t = np.array([1.7e9, 1.7e9 + 0.5, 1.7e9 + 1.0])
    export(WeldLog(time_s=t, signals={"spindle_torque_nm": np.ones(3)}), tmp_path / "u.csv")
    back = read_table(str(tmp_path / "u.csv"), required=())
    assert back.columns["time_s"].view(np.uint64).tolist() == t.view(np.uint64).tolist()
    small = np.array([0.0, 0.5, 1.0])
    export(WeldLog(time_s=small, signals={"spindle_torque_nm": np.ones(3)}),
           tmp_path / "s.csv")
    assert (tmp_path / "s.csv").read_text().splitlines()[1] == "0,1"  # unchanged


# --- an MCAP file exported block by block --------------------------------------------


def _mcaps(tmp_path):
    """MCAP files of several layouts: replayed (flags in /weld and /replay), a 10 Hz
    thermocouple with gaps (multi-rate), unmapped number and text columns, Unix-second
    times, a flag with other values."""
    from fswlog.dataset import WeldLog, write_mcap
    from fswlog.replay import write_replay

    out = {}
    log = _replayed(tmp_path)
    from fswlog.replay import replay_log

    log2, rr = replay_log(dataset.read_mcap(tmp_path / "w.mcap"), mode="off")
    write_replay(log2, rr, str(tmp_path / "w.replay.mcap"))
    out["replayed"] = tmp_path / "w.replay.mcap"
    n = 3000
    t = np.round(np.arange(n) * 0.001, 3)
    tc_t = t[::100][np.r_[0:5, 9:30]]
    multi = WeldLog(time_s=t, signals={"spindle_torque_nm": np.linspace(50, 60, n),
                                       "controller_active": (t > 1.5).astype(float)},
                    sparse={"temperature_c": (tc_t, 400 + tc_t),
                            "axial_force_n": (t[5::250], np.arange(t[5::250].size) * 1.0)},
                    extra={"Zeit": t * 2, "Kanal 7": np.sin(t)},
                    extra_text={"Kommentar": [f"row {i}, \"q\"" for i in range(n)]},
                    replay={"temperature_hat_replay_c": np.full(n, 400.0),
                            "input_held": (t > 2.5).astype(float)},
                    experiment=log.experiment)
    with open(tmp_path / "multi.mcap", "wb") as f:
        write_mcap(multi, f)
    out["multi"] = tmp_path / "multi.mcap"
    unix = WeldLog(time_s=1.7e9 + np.arange(40) * 0.5,
                   signals={"spindle_torque_nm": np.ones(40),
                            "controller_active": np.r_[np.zeros(20), np.full(20, 2.0)]})
    with open(tmp_path / "unix.mcap", "wb") as f:
        write_mcap(unix, f)
    out["unix"] = tmp_path / "unix.mcap"
    return out


@pytest.mark.parametrize("hold", [True, False])
@pytest.mark.parametrize("batch", [7, 131072])
def test_streamed_export_is_the_whole_files_export(tmp_path, monkeypatch, hold, batch):
    import pyarrow.parquet as pq

    from fswlog import export as export_mod

    monkeypatch.setattr(export_mod, "BATCH_ROWS", batch)
    for name, path in _mcaps(tmp_path).items():
        log = dataset.load(path)
        for ext in ("csv", "parquet"):
            whole, lean = tmp_path / f"{name}_w.{ext}", tmp_path / f"{name}_s.{ext}"
            held = export(log, whole, hold=hold)
            done = export_mod.export_mcap(path, lean, hold=hold)
            assert done == (log.n_rows, held), name
            if ext == "csv":
                assert lean.read_bytes() == whole.read_bytes(), name
            else:
                a, b = pq.read_table(lean), pq.read_table(whole)
                assert a.schema.equals(b.schema, check_metadata=True), name
                for col in a.column_names:  # NaN-aware, chunking aside
                    x = a.column(col).to_numpy(zero_copy_only=False)
                    y = b.column(col).to_numpy(zero_copy_only=False)
                    assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (name, col)
                    assert a.column(col).is_null().equals(b.column(col).is_null()), col


def test_streamed_export_leaves_odd_files_to_the_whole_path(tmp_path):
    from fswlog import export as export_mod

    path = _mcaps(tmp_path)["replayed"]
    raw = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    # cut inside the record after the first chunk: one complete chunk is left to salvage
    from fswlog.mcap.records import MAGIC, iter_buffer_records

    ends = [start + length for op, start, length in iter_buffer_records(raw[len(MAGIC):])
            if op == 0x06]
    assert ends, "the fixture has no chunk"
    cut.write_bytes(raw[: len(MAGIC) + ends[0] + 5])
    assert export_mod.export_mcap(cut, tmp_path / "o.csv") is None
    assert not (tmp_path / "o.csv").exists()
    from fswlog.errors import FswlogWarning

    with pytest.warns(FswlogWarning, match="truncated"):  # read whole: what is left
        n, _held = export_mod.export_path(cut, tmp_path / "o.csv")
    assert n > 0 and (tmp_path / "o.csv").exists()
