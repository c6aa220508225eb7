"""sample_logs/ is what `fswlog simulate --paper all -o sample_logs --force` writes: the
shipped files regenerate byte for byte, and every file says it is simulated."""

from __future__ import annotations

import gzip
from pathlib import Path

import pytest
from click.testing import CliRunner

from fswlog import params
from fswlog.cli import main

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"


@pytest.mark.parametrize("number", [10, 11])
def test_regenerates_byte_for_byte(tmp_path, number):
    r = CliRunner().invoke(main, ["simulate", "--paper", str(number), "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    for ext in (".csv.gz", ".toml"):
        name = f"exp{number:02d}_simulated{ext}"
        assert (tmp_path / name).read_bytes() == (SAMPLES / name).read_bytes(), name


def test_all_fourteen_are_there_and_marked_simulated():
    for n in range(1, 15):
        stem = SAMPLES / f"exp{n:02d}_simulated"
        exp = params.load(f"{stem}.toml")
        assert exp.experiment.simulated is True
        with gzip.open(f"{stem}.csv.gz", "rt") as f:
            assert "SIMULATED" in f.readline()
    assert "SIMULATED" in (SAMPLES / "README.md").read_text().splitlines()[0]
