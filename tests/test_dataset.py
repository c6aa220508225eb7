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
