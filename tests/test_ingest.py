"""fswlog.ingest: a raw log into MCAP, deterministic, with its parameters and provenance."""

from __future__ import annotations

import hashlib

import numpy as np

from fswlog import dataset, params
from fswlog.ingest import ingest
from tests.helpers import DATA, rerun_check, write_canonical_csv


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
