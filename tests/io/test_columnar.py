"""fswlog.io.columnar: Parquet, MATLAB .mat and MF4 readers."""

from __future__ import annotations

import gc
import sys
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.io

from fswlog.errors import FswlogWarning, InputError
from fswlog.io import read_table
from fswlog.io.mapping import Mapping

RAW = Path(__file__).resolve().parent.parent / "data" / "raw"
MF4_MAP = Mapping(columns={"spindle_torque_nm": "Drehmoment", "spindle_speed_rpm": "Drehzahl",
                           "axial_force_n": "Kraft", "temperature_c": "Temperatur"})


@pytest.fixture(autouse=True)
def _no_unexpected_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)
        warnings.simplefilter("error", RuntimeWarning)
        yield


def twin_table(n: int = 10, **override) -> pa.Table:
    cols = {
        "time_s": np.arange(n) * 0.01,
        "spindle_torque_nm": np.full(n, 20.0),
        "spindle_speed_rpm": np.full(n, 1000.0),
        "axial_force_n": np.full(n, 8300.0),
    }
    cols.update(override)
    return pa.table(cols)


# --- Parquet ----------------------------------------------------------------------------------


def test_parquet_fixture():
    t = read_table(RAW / "canonical.parquet")
    assert t.source_format == "parquet" and t.n_rows == 20
    src = pq.read_table(RAW / "canonical.parquet")
    assert t.columns["time_s"].tolist() == src.column("time_s").to_pylist()
    assert t.columns["spindle_torque_nm"].tolist() == [20.0 + 0.25 * k for k in range(20)]
    assert t.columns["spindle_speed_set_rpm"].tolist() == [1000.0] * 20  # from int64
    assert t.columns["controller_active"].tolist() == [0.0] * 10 + [1.0] * 10  # from bool
    temp, pres = t.columns["temperature_c"], t.present["temperature_c"]
    assert not pres[3] and pres[5] and np.isnan(temp[3]) and np.isnan(temp[5])  # null, NaN
    assert temp[4] == 404.0 and pres.sum() == 19
    assert t.extra["phase"].dtype == object and t.extra["phase"][[0, 5]].tolist() == [
        "plunge", "weld"]
    assert t.units["axial_force_n"] == "N"
    assert t.notes == ["spindle_torque_nm: negative sign convention folded to magnitude "
                       "(20 of 20 values negative)"]


def test_parquet_units_from_field_metadata_and_header(tmp_path):
    n = 5
    schema = pa.schema([pa.field("t", pa.float64()), pa.field("M [Nm]", pa.float64()),
                        pa.field("n", pa.float64(), metadata={"unit": "1/s"}),
                        pa.field("Kraft", pa.float64(), metadata={"unit": "kN"}),
                        pa.field("note", pa.string())])
    table = pa.table([np.arange(n) * 0.1, np.full(n, 20.0), np.full(n, 16.5), np.full(n, 8.3),
                      ["a", None, "c", "d", "e"]], schema=schema)
    p = tmp_path / "log.parquet"
    pq.write_table(table, p)
    m = Mapping(columns={"time_s": "t", "spindle_torque_nm": "M", "spindle_speed_rpm": "n",
                         "axial_force_n": "Kraft"})
    t = read_table(p, mapping=m)
    assert t.columns["spindle_speed_rpm"].tolist() == [990.0] * n
    assert t.columns["axial_force_n"].tolist() == [8300.0] * n
    assert t.units == {"time_s": "s", "spindle_torque_nm": "Nm", "spindle_speed_rpm": "1/s",
                       "axial_force_n": "kN"}
    assert t.extra["note"].tolist() == ["a", "", "c", "d", "e"]


def test_parquet_string_column_parsed_and_bad_text(tmp_path):
    p = tmp_path / "s.parquet"
    pq.write_table(twin_table(3, axial_force_n=["8300", " 8301 ", None]), p)
    t = read_table(p)
    assert t.columns["axial_force_n"][:2].tolist() == [8300.0, 8301.0]
    assert t.present["axial_force_n"].tolist() == [True, True, False]
    pq.write_table(twin_table(3, axial_force_n=["8300", "8301", "abc"]), p)
    with pytest.raises(InputError, match=r"s\.parquet: row index 2, column 'axial_force_n': "
                                         r"text 'abc' in a number column"):
        read_table(p)


def test_parquet_wrong_type(tmp_path):
    # a timestamp column is a clock (issue #12), but not a value of another signal
    p = tmp_path / "ts.parquet"
    stamps = pa.array(np.arange(10).astype("datetime64[ms]"))
    tab = twin_table(10)
    name = tab.column_names[1]
    pq.write_table(tab.set_column(1, name, stamps), p)
    with pytest.raises(InputError, match=rf"column '{name}': column has type timestamp\[ms\]; "
                                         r"a number column is expected"):
        read_table(p)


def test_parquet_bad_clock_names_row_index(tmp_path):
    p = tmp_path / "dup.parquet"
    pq.write_table(twin_table(5, time_s=[0.0, 0.01, 0.02, 0.02, 0.03]), p)
    with pytest.raises(InputError, match=r"row index 3, column 'time_s': duplicate time: "
                                         r"t = 0\.02 s here after t = 0\.02 s on row index 2"):
        read_table(p)


def test_parquet_missing_signal_and_corrupt(tmp_path):
    p = tmp_path / "m.parquet"
    pq.write_table(twin_table(3).drop_columns(["axial_force_n"]), p)
    with pytest.raises(InputError, match=r"missing required signal axial_force_n; columns "
                                         r"found: 'time_s', 'spindle_torque_nm'"):
        read_table(p)
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"PAR1" + b"\x00garbage" * 10)
    with pytest.raises(InputError, match=r"bad\.parquet: not a readable Parquet file"):
        read_table(bad)


# --- MATLAB -------------------------------------------------------------------------------------


def test_mat_fixture():
    t = read_table(RAW / "canonical.mat")
    assert t.source_format == "mat" and t.n_rows == 20
    assert t.columns["time_s"].tolist() == (np.arange(20) * 0.01).tolist()
    assert t.columns["spindle_torque_nm"].tolist() == [20.0 + 0.5 * k for k in range(20)]
    assert t.columns["axial_force_n"][0] == 7800.0
    assert all(p.all() for p in t.present.values())
    assert t.extra["phase"].tolist() == ["weld"] * 20
    assert "mat: variable 'fs_hz' (scalar) is not a column: not read" in t.notes


def test_mat_struct_layouts(tmp_path):
    n = 4
    log = {"t": np.arange(n) * 0.5, "M": np.full(n, 20.0), "n": np.full(n, 900.0),
           "F": np.full(n, 8.3), "mode": np.arange(n) % 2 == 0}
    p = tmp_path / "one.mat"
    scipy.io.savemat(p, {"log": log})
    m = Mapping(columns={"time_s": "t", "spindle_torque_nm": "M", "spindle_speed_rpm": "n",
                         "axial_force_n": "F"}, units={"axial_force_n": "kN"})
    t = read_table(p, mapping=m)  # one struct alone: bare field names
    assert t.columns["axial_force_n"].tolist() == [8300.0] * n
    assert t.extra["mode"].tolist() == [1.0, 0.0, 1.0, 0.0]
    p2 = tmp_path / "two.mat"
    scipy.io.savemat(p2, {"log": log, "meta": {"operator": "x"}})
    m2 = Mapping(columns={k: f"log.{v}" for k, v in m.columns.items()}, units=m.units)
    t2 = read_table(p2, mapping=m2)
    assert t2.columns["time_s"].tolist() == [0.0, 0.5, 1.0, 1.5]
    assert "mat: variable 'meta.operator' (text) is not a column: not read" in t2.notes


def test_mat_length_mismatch(tmp_path):
    p = tmp_path / "len.mat"
    scipy.io.savemat(p, {"time_s": np.arange(5.0), "spindle_torque_nm": np.ones(4),
                         "spindle_speed_rpm": np.ones(5), "axial_force_n": np.ones(5) * 8e3})
    with pytest.raises(InputError, match=r"variable 'spindle_torque_nm': variable has 4 values "
                                         r"but time_s has 5"):
        read_table(p)


def test_mat_corrupt_and_v73(tmp_path):
    p = tmp_path / "junk.mat"
    p.write_bytes(b"hello world" * 20)
    with pytest.raises(InputError, match=r"junk\.mat: not a readable MATLAB file"):
        read_table(p)
    v73 = tmp_path / "v73.mat"
    v73.write_bytes(b"MATLAB 7.3 MAT-file".ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM"
                    + b"\x00" * 512)
    with pytest.raises(InputError, match=r"MATLAB v7\.3 \(HDF5\) files are not supported"):
        read_table(v73)


# --- MF4 ----------------------------------------------------------------------------------------


def test_mf4_fixture_with_channel_units_and_slow_group():
    t = read_table(RAW / "foreign.mf4", mapping=MF4_MAP)
    assert t.source_format == "mf4" and t.n_rows == 200
    k = np.arange(200)
    assert t.columns["time_s"].tolist() == (k * 0.01).tolist()
    assert t.columns["spindle_torque_nm"].tolist() == (25.0 + 0.01 * (k % 37)).tolist()
    assert t.columns["axial_force_n"].tolist() == ((8.3 + 0.001 * (k % 7)) * 1000).tolist()
    assert t.columns["axial_force_n"][0] == 8300.0
    pres = t.present["temperature_c"]
    assert np.array_equal(np.flatnonzero(pres), np.arange(0, 200, 10))
    assert t.columns["temperature_c"][pres].tolist() == (450.0 + 0.5 * np.arange(20)).tolist()
    assert np.isnan(t.columns["temperature_c"][~pres]).all()
    assert t.units == {"time_s": "s", "spindle_torque_nm": "Nm", "spindle_speed_rpm": "1/min",
                       "axial_force_n": "kN", "temperature_c": "°C"}
    assert "axial_force_n: kN -> N (x1000)" in t.notes
    assert "mf4: base clock from group 0 (200 samples)" in t.notes


def test_mf4_missing_signal_lists_channels():
    with pytest.raises(InputError, match=r"missing required signals spindle_torque_nm, "
                                         r"spindle_speed_rpm, axial_force_n; columns found: "
                                         r"'time', 'Drehmoment', 'Drehzahl', 'Kraft', "
                                         r"'Temperatur'"):
        read_table(RAW / "foreign.mf4")


def test_mf4_without_asammdf(monkeypatch):
    monkeypatch.setitem(sys.modules, "asammdf", None)  # import raises ImportError
    with pytest.raises(InputError, match=r"reading MF4 needs the optional dependency asammdf: "
                                         r"pip install 'fswlog\[mf4\]'"):
        read_table(RAW / "foreign.mf4", mapping=MF4_MAP)


def test_mf4_not_mdf(tmp_path):
    p = tmp_path / "junk.mf4"
    p.write_bytes(b"hello world" * 10)
    with pytest.raises(InputError, match=r"junk\.mf4: not an MF4/MDF file: no MDF "
                                         r"identification block"):
        read_table(p)


# asammdf's half-built MDF4 object fails in __del__ when it is collected: its noise, not ours
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_mf4_corrupt(tmp_path):
    p = tmp_path / "bad.mf4"
    p.write_bytes(b"MDF     4.10    " + b"\x00" * 100)
    with pytest.raises(InputError, match=r"bad\.mf4: not a readable MF4/MDF file") as info:
        read_table(p)
    del info
    gc.collect()


def test_mf4_slow_group_off_the_base_clock(tmp_path):
    from asammdf import MDF, Signal

    t = np.arange(50) * 0.01
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.full(50, 20.0), t, name="spindle_torque_nm", unit="Nm"),
                Signal(np.full(50, 1000.0), t, name="spindle_speed_rpm", unit="rpm"),
                Signal(np.full(50, 8300.0), t, name="axial_force_n", unit="N")])
    mdf.append([Signal(np.array([400.0, 410.0]), np.array([0.1, 2.0]), name="temperature_c",
                       unit="°C")])
    p = tmp_path / "off.mf4"
    mdf.save(p, overwrite=True)
    mdf.close()
    with pytest.raises(InputError, match=r"sample 1, channel 'temperature_c': sample at "
                                         r"t = 2\.0 s \(group 1\) is not on the base clock"):
        read_table(p)


def test_parquet_with_duplicate_column_names_is_one_error_naming_the_column(tmp_path):
    p = tmp_path / "dup.parquet"
    cols = ["time_s", "spindle_torque_nm", "axial_force_n", "spindle_speed_rpm", "axial_force_n"]
    pq.write_table(pa.table([pa.array([0.0, 0.01])] * len(cols), names=cols), p)
    with pytest.raises(InputError) as info:
        read_table(p)
    assert str(info.value) == f"{p}: duplicate column header 'axial_force_n' (columns 3 and 5)"
