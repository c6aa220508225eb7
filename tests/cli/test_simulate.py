"""`fswlog simulate`: option checks and the files written."""

from __future__ import annotations

import pytest

from tests.helpers import cli, cli_ok, one_error_line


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


def test_a_duration_beyond_the_schedule_is_refused_with_the_longest_one(tmp_path):
    line = one_error_line(cli("simulate", "--paper", "3", "--duration", "3600", "-o", tmp_path))
    assert "duration_s 3600 s is longer than this experiment's schedule" in line
    assert "give at most" in line
    assert list(tmp_path.iterdir()) == []


def test_set_keeps_the_output_names(tmp_path):
    r = cli_ok("simulate", "--paper", "3", "--duration", "1", "-o", tmp_path,
               "--set", "twin.K_i=800")
    names = ["exp03_simulated.csv.gz", "exp03_simulated.toml"]
    assert r.stdout.splitlines() == [f"wrote {tmp_path / n}" for n in names]


def test_a_custom_id_ending_in_simulated_is_not_doubled(tmp_path):
    from fswlog import simulate as sim

    exp = sim.paper_experiment(3)  # id paper-exp-03-simulated
    res = sim.simulate(exp, duration_s=1.0)
    assert sim.default_stem(res) == "paper-exp-03-simulated"
