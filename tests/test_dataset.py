"""fswlog.dataset: WeldLog, zero-order hold, the MCAP layout, the sidecar file, fswlog.read."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import dataset
from fswlog.signals import LOG_SIGNALS
from tests.helpers import write_canonical_csv


def test_zero_order_hold_counts():
    base = np.arange(10) * 0.1
    t = np.array([0.2, 0.5])
    v = np.array([1.0, 2.0])
    out, held = dataset.zero_order_hold(base, t, v)
    assert np.isnan(out[:2]).all()
    assert out[2:5].tolist() == [1.0, 1.0, 1.0]
    assert out[5:].tolist() == [2.0] * 5
    assert held == 10 - 2 - 2  # rows with a held value (not the two native, not the two empty)


def test_read_returns_dataframe_and_metadata(tmp_path):
    import fswlog

    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src, n=50)
    df, meta = fswlog.read(src)
    assert list(df.columns) == [s.name for s in LOG_SIGNALS]
    assert np.array_equal(df["spindle_torque_nm"].to_numpy(), cols["spindle_torque_nm"])
    assert meta["parameters"]["twin"]["K_i"] == 1000.0
    assert meta["provenance"]["source_file"] == "weld.csv"


def test_read_mcap_without_weld_channel(tmp_path):
    from fswlog import mcap, schema
    from fswlog.errors import McapError

    p = tmp_path / "other.mcap"
    with open(p, "wb") as f:
        w = mcap.Writer(f)
        sid = w.add_schema(schema.REPLAY, schema.file_descriptor_set())
        cid = w.add_channel("/something", sid)
        w.write_columns(cid, np.arange(3, dtype=np.uint64), [("time_s", 1, np.zeros(3))])
        w.finish()
    with pytest.raises(McapError, match="has no /weld channel"):
        dataset.read_mcap(p)


@pytest.mark.parametrize("name", ["exp01.csv", "exp01.CSV.gz", "exp01.txt.gz", "exp01.pq",
                                  "exp01.parquet", "exp01.mat", "exp01.mf4"])
def test_sidecar_toml_strips_every_raw_ending(tmp_path, name):
    (tmp_path / "exp01.toml").write_text("")
    assert dataset.sidecar_toml(str(tmp_path / name)) == str(tmp_path / "exp01.toml")


def test_sidecar_toml_keeps_unknown_endings_and_may_find_none(tmp_path):
    (tmp_path / "exp01.toml").write_text("")
    assert dataset.sidecar_toml(str(tmp_path / "exp01.dat")) is None  # looks for exp01.dat.toml
    assert dataset.sidecar_toml(str(tmp_path / "exp02.csv")) is None


def test_provenance_record_keeps_its_key_order():
    prov = dataset.Provenance(source_file="w.csv", source_size_bytes=12, source_sha256="ab",
                              source_format="csv", notes=("one", "two"),
                              source_units={"time_s": "s", "axial_force_n": "kN"},
                              mapping_file="w.map.toml", experiment_file="w.toml")
    rec = prov.to_metadata()
    assert list(rec) == ["source_file", "source_size_bytes", "source_sha256", "source_format",
                         "fswlog_version", "notes", "source_units", "mapping_file",
                         "experiment_file"]
    assert rec["source_size_bytes"] == "12" and rec["notes"] == "one\ntwo"
    assert rec["source_units"] == '{"axial_force_n": "kN", "time_s": "s"}'
    bare = dataset.Provenance(source_file="w.csv", source_size_bytes=1, source_sha256="ab",
                              source_format="csv").to_metadata()
    assert list(bare) == ["source_file", "source_size_bytes", "source_sha256", "source_format",
                          "fswlog_version"]


# --- issue #12: automatic mapping files, files of other sensors ---------------------------------

def test_load_picks_up_the_mapping_next_to_the_log(tmp_path):
    src = tmp_path / "w.csv"
    src.write_text("Zeit,M,n,F\n0.0,20,1000,8300\n0.01,21,1000,8300\n", encoding="utf-8")
    (tmp_path / "fswlog.map.toml").write_text(
        '[columns]\ntime_s = "Zeit"\nspindle_torque_nm = "M"\nspindle_speed_rpm = "n"\n'
        'axial_force_n = "F"\n', encoding="utf-8")
    log = dataset.load(src)
    assert log.metadata["provenance"]["mapping_file"] == "fswlog.map.toml"
    assert log.signals["spindle_torque_nm"].tolist() == [20.0, 21.0]
    # <stem>.map.toml wins over the folder's; an explicit mapping over both
    (tmp_path / "w.map.toml").write_text(
        '[columns]\ntime_s = "Zeit"\nspindle_torque_nm = "n"\nspindle_speed_rpm = "M"\n'
        'axial_force_n = "F"\n', encoding="utf-8")
    assert dataset.load(src).signals["spindle_torque_nm"].tolist() == [1000.0, 1000.0]
    log = dataset.load(src, mapping=tmp_path / "fswlog.map.toml")
    assert log.signals["spindle_torque_nm"].tolist() == [20.0, 21.0]


def test_read_raw_merges_added_files_at_native_times(tmp_path):
    main = tmp_path / "w.csv"
    write_canonical_csv(main, n=50, all_signals=False)
    tc = tmp_path / "tc.csv"
    tc.write_text("time_s,temperature_c\n0.005,400\n0.025,401\n", encoding="utf-8")
    raw, added = dataset.read_raw(main, add=[tc], offsets_s={"tc.csv": 0.001})
    log = dataset.from_raw(raw, added=added)
    t, v = log.sparse["temperature_c"]
    assert t.tolist() == [0.005 + 0.001, 0.025 + 0.001] and v.tolist() == [400.0, 401.0]
    # a signal in two files is refused
    tc.write_text("time_s,axial_force_n\n0.005,400\n", encoding="utf-8")
    raw, added = dataset.read_raw(main, add=[tc])
    with pytest.raises(Exception, match=r"axial_force_n is in both"):
        dataset.from_raw(raw, added=added)


def test_strict_scan_keeps_the_first_reason_and_stops():
    from fswlog.dataset import StrictScan

    s = StrictScan()
    assert s.in_order("/weld", np.array([1, 2, 3], dtype=np.uint64))
    assert s.increasing("/weld", np.array([0.0, 0.001]))
    assert s.odd is None and not s.stopped
    assert not s.increasing("/weld", np.array([0.001, 0.002]))  # repeats the last time
    assert s.stopped and s.odd == "time_s of /weld is not finite and strictly increasing"
    assert not s.in_order("/weld", np.array([2], dtype=np.uint64))  # before the last one
    assert s.odd.startswith("time_s")  # the first reason is kept
