"""WeldLog, the MCAP layout, zero-order hold, ingest → MCAP → export round trips."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from tests.helpers import DATA, rerun_check

from fswlog import dataset, params
from fswlog.export import export
from fswlog.ingest import ingest
from fswlog.signals import LOG_SIGNALS


def write_canonical_csv(path, n=500, seed=0, *, all_signals=True):
    rng = np.random.default_rng(seed)
    cols = {
        "time_s": np.arange(n) * 0.001,
        "spindle_torque_nm": rng.normal(110, 2, n),
        "spindle_speed_rpm": rng.normal(1000, 3, n),
        "axial_force_n": rng.normal(8300, 20, n),
    }
    if all_signals:
        cols.update({
            "spindle_speed_set_rpm": np.full(n, 1000.0),
            "axial_force_set_n": np.full(n, 8300.0),
            "temperature_c": rng.normal(450, 5, n),
            "temperature_hat_c": rng.normal(450, 5, n),
            "temperature_set_c": np.full(n, 530.0),
            "controller_active": (np.arange(n) > n // 2).astype(float),
            "welding_speed_mm_min": np.full(n, 200.0),
            "tool_position_mm": np.arange(n) * 0.01,
        })
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(c[i])) for c in cols.values()) + "\n")
    return cols


def test_csv_mcap_export_round_trip_is_bit_exact(tmp_path):
    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src)
    ingest(str(src), str(tmp_path / "w.mcap"))
    export(dataset.read_mcap(tmp_path / "w.mcap"), tmp_path / "out.csv")
    from fswlog.io.tabular import read_table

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


def test_ingest_is_deterministic_and_input_untouched(tmp_path):
    src = tmp_path / "weld.csv"
    write_canonical_csv(src)
    before = hashlib.sha256(src.read_bytes()).hexdigest()
    ingest(str(src), str(tmp_path / "a.mcap"))
    ingest(str(src), str(tmp_path / "b.mcap"))
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    assert hashlib.sha256(src.read_bytes()).hexdigest() == before


def test_ingested_file_passes_rerun_check(tmp_path):
    src = tmp_path / "weld.csv"
    write_canonical_csv(src)
    ingest(str(src), str(tmp_path / "w.mcap"), attach_source=True)
    r = rerun_check(tmp_path / "w.mcap")
    assert r.returncode == 0, r.stdout + r.stderr


def test_foreign_layout_through_mapping(tmp_path):
    """Semicolons, decimal commas, German headers with units, force in kN, negative
    torque and a 10 Hz thermocouple with dropouts (fixture tests/data/raw/foreign_de.csv)."""
    out = tmp_path / "f.mcap"
    ingest(str(DATA / "raw" / "foreign_de.csv"), str(out),
           mapping=str(DATA / "raw" / "foreign_de.map.toml"))
    log = dataset.read_mcap(out)
    assert log.n_rows == 200
    assert np.all(log.signals["spindle_torque_nm"] > 0)  # folded to magnitudes
    assert log.signals["axial_force_n"][0] == 8300.0  # 8,3 kN
    t, v = log.sparse["temperature_c"]
    assert len(t) == 20  # native 10 Hz samples only, dropouts not invented
    zoh, held = log.signal("temperature_c")
    assert held == 200 - 20
    # zero-order hold: every base row carries the latest native sample
    idx = np.searchsorted(t, log.time_s, side="right") - 1
    assert np.array_equal(zoh[idx >= 0], v[idx[idx >= 0]])
    prov = log.metadata["provenance"]
    assert prov["source_file"] == "foreign_de.csv"
    assert prov["mapping_file"] == "foreign_de.map.toml"
    assert len(prov["source_sha256"]) == 64
    assert "kN -> N" in prov["notes"]
    assert "Kommentar" in log.extra_text
    assert rerun_check(out).returncode == 0


def test_experiment_travels_with_the_data(tmp_path):
    src = tmp_path / "weld.csv"
    write_canonical_csv(src, all_signals=False)
    (tmp_path / "weld.toml").write_text(
        '[experiment]\nid = "7"\nalloy = "EN AW-5083-H111"\n[twin]\nK_i = 800\n')
    res = ingest(str(src), str(tmp_path / "w.mcap"))  # sidecar TOML found by stem
    assert res.experiment_file.endswith("weld.toml")
    log = dataset.read_mcap(tmp_path / "w.mcap")
    assert log.experiment.experiment.id == "7"
    assert log.experiment.twin.K_i == 800.0
    assert log.experiment.material == params.Material(**params.ALLOY_TABLE["EN AW-5083-H111"])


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
