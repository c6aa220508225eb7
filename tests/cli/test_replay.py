"""`fswlog replay`: the text report of a verification and of a fallback to the in-memory
replay (the bit-exact verification of the Table-2 welds is in test_closed_loop_verify)."""

from __future__ import annotations

import json

import numpy as np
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


# --- --outputs, and the written layout through independent readers ----------------------


def _replay_channel(path):
    from fswlog import mcap

    c = mcap.read(path)
    return next(ch for ch in c.channels.values() if ch.topic == "/replay")


def test_outputs_main_by_default_all_and_names(tmp_path, weld):
    from fswlog.signals import MAIN_REPLAY_OUTPUTS, REPLAY_SIGNALS

    cli_ok("replay", weld, "-o", tmp_path / "main.mcap")
    cli_ok("replay", weld, "-o", tmp_path / "all.mcap", "--outputs", "all")
    cli_ok("replay", weld, "-o", tmp_path / "two.mcap", "--outputs",
           "l1_sigma_hat_rpm,temperature_hat_replay_c")
    main, every, two = (dataset.read_mcap(tmp_path / f"{n}.mcap") for n in ("main", "all",
                                                                             "two"))
    assert sorted(main.replay) == sorted(MAIN_REPLAY_OUTPUTS)
    assert sorted(every.replay) == sorted(s.name for s in REPLAY_SIGNALS[1:])
    assert sorted(two.replay) == ["l1_sigma_hat_rpm", "temperature_hat_replay_c"]
    for k, v in main.replay.items():  # the same values, whatever else is stored
        assert v.tobytes() == every.replay[k].tobytes(), k
    assert two.replay["l1_sigma_hat_rpm"].tobytes() == every.replay["l1_sigma_hat_rpm"].tobytes()
    assert _replay_channel(tmp_path / "main.mcap").metadata["outputs"] == "main"
    assert _replay_channel(tmp_path / "all.mcap").metadata["outputs"] == "all"
    size = {n: (tmp_path / f"{n}.mcap").stat().st_size for n in ("main", "all")}
    assert size["main"] < size["all"]


def test_an_unknown_output_is_one_line_and_writes_nothing(tmp_path, weld):
    r = cli("replay", weld, "-o", tmp_path / "o.mcap", "--outputs", "main,nothing_c")
    line = one_error_line(r)
    assert r.exit_code == 1 and "unknown replay output(s) main, nothing_c" in line
    assert not (tmp_path / "o.mcap").exists()


def test_the_replay_output_is_read_by_rerun_and_the_mcap_library(tmp_path, weld):
    """The default layout (no message indexes, the main outputs): `rerun mcap check`
    passes, `rerun mcap convert` and Rerun's McapReader decode every stored field of
    every message, and the mcap library reads every message with CRCs checked."""
    import subprocess
    import sys
    from pathlib import Path

    from mcap.reader import make_reader
    from rerun.chunk import McapReader, RrdReader

    from tests.helpers import rerun_check

    out, rrd = tmp_path / "r.mcap", tmp_path / "r.rrd"
    cli_ok("replay", weld, "-o", out)
    log = dataset.read_mcap(out)
    chk = rerun_check(out)
    assert chk.returncode == 0, chk.stdout + chk.stderr
    exe = Path(sys.executable).parent / "rerun"
    res = subprocess.run([str(exe), "mcap", "convert", str(out), "-o", str(rrd),
                          "--application-id", "fswlog_mcap"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    msgs = []
    for ch in RrdReader(str(rrd)).stream().to_chunks():
        b = ch.to_record_batch()
        if ch.entity_path == "/replay" and "fswlog.ReplaySample:message" in b.schema.names:
            msgs.extend(x[0] for x in b.column("fswlog.ReplaySample:message").to_pylist())
    assert len(msgs) == log.n_rows
    for k, v in log.replay.items():
        got = np.array([np.nan if m[k] is None else m[k] for m in msgs])
        assert np.array_equal(got, v, equal_nan=True), k
    rows = {}
    for ch in McapReader(out).stream().to_chunks():
        rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
    assert rows["/replay"] >= log.n_rows and rows["/weld"] >= log.n_rows
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        counts: dict[str, int] = {}
        for _s, ch, _m in reader.iter_messages():
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
        stats = reader.get_summary().statistics
    assert counts["/replay"] == counts["/weld"] == log.n_rows
    assert sum(counts.values()) == stats.message_count


@pytest.mark.parametrize("kind", ["rmspe", "control", "steps"])
def test_reports_of_the_default_outputs_equal_those_of_all_outputs(tmp_path, weld, kind):
    """Every field a report reads is in the default output set: the report of a
    main-outputs file uses its stored replay and equals the report of an --outputs all
    file (loop gain, flags and controller state included)."""
    cli_ok("replay", weld, "-o", tmp_path / "main.mcap")
    cli_ok("replay", weld, "-o", tmp_path / "all.mcap", "--outputs", "all")
    docs = {}
    for name in ("main", "all"):
        r = cli("report", kind, tmp_path / f"{name}.mcap", "--format", "json")
        assert r.exit_code in (0, 1), r.output
        doc = json.loads(r.stdout)
        docs[name] = json.dumps(doc, sort_keys=True).replace(f"{name}.mcap", "X.mcap")
    assert docs["main"] == docs["all"]
    if kind == "rmspe":
        assert '"source": "stored"' in docs["main"]
        assert '"observer_loop_gain_max": ' in docs["main"]
        assert '"observer_loop_gain_max": null' not in docs["main"]
