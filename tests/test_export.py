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
