"""``fswlog sweep``."""

from __future__ import annotations

import json

from tests.helpers import cli, cli_ok, one_error_line, short_welds


def test_sweep_json(tmp_path):
    paths = short_welds(tmp_path, (1,))
    r = cli_ok("sweep", *paths, "--grid", "twin.K_i=800,1000", "--format", "json", "-j", "1")
    doc = json.loads(r.stdout)
    assert [row["overrides"] for row in doc["rows"]] == [{"twin.K_i": 800}, {"twin.K_i": 1000}]
    assert doc["best"]["overrides"]["twin.K_i"] in (800, 1000)


def test_sweep_plot_heat_map(tmp_path):
    paths = short_welds(tmp_path, (1,))
    cli_ok("sweep", *paths, "--grid", "twin.K_i=800,1000", "--grid", "twin.K_p=0.1,0.15",
           "-j", "1", "--plot", tmp_path / "fig")
    assert (tmp_path / "fig" / "sweep.png").stat().st_size > 0


def test_sweep_bad_key_is_one_line(tmp_path):
    r = cli("sweep", str(tmp_path / "x.csv"), "--grid", "twin.nope=1")
    assert r.exit_code == 1
    assert "unknown key" in one_error_line(r)
