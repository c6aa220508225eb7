"""`fswlog simulate`: option checks and the files written."""

from __future__ import annotations

import pytest

from tests.helpers import cli, cli_ok


def test_one_of_paper_or_experiment(tmp_path):
    for args in ((), ("--paper", "1", "--experiment", tmp_path / "e.toml")):
        r = cli("simulate", *args, "-o", tmp_path)
        assert r.exit_code == 2 and "give exactly one of --paper N or --experiment" in r.output


@pytest.mark.parametrize("spec", ["0", "15", "13-16"])
def test_paper_numbers_are_checked(tmp_path, spec):
    r = cli("simulate", "--paper", spec, "-o", tmp_path)
    assert r.exit_code == 2 and "the paper has experiments 1–14" in r.output


def test_short_weld_with_mcap(tmp_path):
    r = cli_ok("simulate", "--paper", "1", "--duration", "1", "-o", tmp_path, "--mcap")
    names = ["exp01_simulated.csv.gz", "exp01_simulated.toml", "exp01_simulated.mcap"]
    assert r.stdout.splitlines() == [f"wrote {tmp_path / n}" for n in names]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
