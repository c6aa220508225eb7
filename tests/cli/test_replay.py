"""`fswlog replay`: the text report of a verification and of a fallback to the in-memory
replay (the bit-exact verification of the Table-2 welds is in test_closed_loop_verify)."""

from __future__ import annotations

import json

import pytest

from fswlog import dataset, simulate
from fswlog.ingest import ingest
from tests.helpers import (
    MAP_WAYS,
    cli,
    cli_ok,
    one_error_line,
    write_mapped_weld,
    write_multi_rate_torque_mcap,
)


@pytest.fixture(scope="module")
def weld(tmp_path_factory):
    d = tmp_path_factory.mktemp("cl")
    res = simulate.simulate(11, duration_s=6.0)
    csv, toml = simulate.write_raw(res, d, stem="w")
    ingest(str(csv), str(d / "w.mcap"), meta=str(toml))
    return d / "w.mcap"


def test_verify_text_report(weld):
    out = cli_ok("replay", weld, "--verify").stdout
    assert "twin + controller (closed loop)" in out
    assert "verify spindle_speed_set_rpm: largest deviation 0, OK" in out
    assert "verify temperature_hat_c: largest deviation 0, OK" in out


def test_failed_verify_text_report(weld):
    r = cli("replay", weld, "--verify", "--set", "twin.K_i=900")
    assert r.exit_code == 3
    assert "verify temperature_hat_c: largest deviation" in r.stdout
    assert "DIFFERS from step" in r.stdout
    assert r.stderr.startswith("error: ") and "temperature_hat_c differs" in r.stderr


def test_multi_rate_input_is_replayed_in_memory(tmp_path):
    p = write_multi_rate_torque_mcap(tmp_path / "m.mcap")
    info = json.loads(cli_ok("replay", p, "-o", tmp_path / "o.mcap", "--format",
                             "json").stdout)
    assert not info["streamed"] and info["steps"] == 300
    assert info["zero_order_hold_rows"] == {"spindle_torque_nm": 200}
    assert info["verify"] is None


@pytest.mark.parametrize("way", MAP_WAYS)
def test_replay_reads_a_raw_log_with_its_mapping(tmp_path, way):
    src, args = write_mapped_weld(tmp_path / "in", way)
    r = cli_ok("replay", src, "-o", tmp_path / "r.mcap", *args)
    assert "replayed" in r.stdout and "1200 steps" in r.stdout
    log = dataset.read_mcap(tmp_path / "r.mcap")
    assert "temperature_hat_replay_c" in log.replay and "temperature_c" in log.sparse


def test_replay_without_the_mapping_says_to_map_the_columns(tmp_path):
    src, _args = write_mapped_weld(tmp_path / "in", "option")
    line = one_error_line(cli("replay", src, "-o", tmp_path / "r.mcap"))
    assert "missing required signals" in line and "map them" in line
    assert not (tmp_path / "r.mcap").exists()


def test_replay_of_several_raw_logs_takes_one_mapping(tmp_path):
    a, args = write_mapped_weld(tmp_path / "in", "option", stem="a")
    b, _ = write_mapped_weld(tmp_path / "in", "option", stem="b")
    cli_ok("replay", a, b, "-o", tmp_path / "out", "-j", "1", *args)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.replay.mcap",
                                                                     "b.replay.mcap"]
