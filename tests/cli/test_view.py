"""`fswlog view` from the command line: --save, the output modes, errors and exit codes."""

from __future__ import annotations

import errno
import os
import shutil

import pytest
from rerun.chunk import RrdReader

from fswlog import view as lib
from tests.helpers import DATA, MAP_WAYS, cli, one_error_line, write_mapped_weld

CANONICAL = DATA / "raw" / "canonical.csv"

pytestmark = pytest.mark.filterwarnings("ignore:.*the force plateau")


run = cli  # tests/helpers.py


def entities(path) -> set[str]:
    return {ch.entity_path for ch in RrdReader(str(path)).stream().to_chunks()}


def test_save_writes_a_recording_with_its_blueprint(tmp_path):
    out = tmp_path / "c.rrd"
    r = run("view", CANONICAL, "--save", out, "--set", "controller.T_set_c=500",
            "--compare", "twin.K_i=800,1200")
    assert r.exit_code == 0, r.output
    assert "/canonical: 20 rows" in r.stdout and "closed_loop" in r.stdout
    assert f"wrote {out}" in r.stdout
    ents = entities(out)
    assert {"/canonical/temperature/measured", "/canonical/temperature/twin",
            "/canonical/speed/replay_set", "/canonical/temperature/twin_K_i_800",
            "/canonical/temperature/twin_K_i_1200", "/canonical/info",
            "/canonical/events"} <= ents
    assert RrdReader(str(out)).blueprints()


def test_controller_fallback_is_one_warning_line(tmp_path):
    out = tmp_path / "c.rrd"
    r = run("view", CANONICAL, "--save", out)
    assert r.exit_code == 0, r.output
    warn = [x for x in r.stderr.splitlines() if "controller not replayed" in x]
    assert len(warn) == 1 and warn[0].startswith("warning: ")
    assert "replayed on the fly (off)" in r.stdout


def test_an_output_mode_is_required(tmp_path):
    r = run("view", CANONICAL)
    assert r.exit_code == 2
    assert "choose where the recording goes: --save OUT.rrd" in r.stderr
    r = run("view", CANONICAL, "--save", tmp_path / "x.rrd", "--spawn")
    assert r.exit_code == 2 and "--save and --spawn exclude each other" in r.stderr
    r = run("view", CANONICAL, "--save", tmp_path / "x.rrd", "--web")
    assert r.exit_code == 2 and "--web needs --serve" in r.stderr
    assert not (tmp_path / "x.rrd").exists()


def test_bad_file_is_one_error_line(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 30)
    out = tmp_path / "o.rrd"
    line = one_error_line(run("view", bad, "--save", out))
    assert str(bad) in line
    assert not out.exists()
    line = one_error_line(run("view", tmp_path / "missing.mcap", "--save", out))
    assert "missing.mcap" in line
    assert list(tmp_path.iterdir()) == [bad]


def test_parameter_errors_and_existing_output(tmp_path):
    out = tmp_path / "o.rrd"
    line = one_error_line(run("view", CANONICAL, "--save", out, "--compare", "twin.K_x=1"))
    assert "--compare 'twin.K_x=1': unknown key 'K_x'" in line
    line = one_error_line(run("view", CANONICAL, "--save", out, "--set", "twin.nope=1"))
    assert "unknown key 'nope'" in line
    out.write_bytes(b"keep")
    line = one_error_line(run("view", CANONICAL, "--save", out))
    assert "exists; use --force" in line
    assert out.read_bytes() == b"keep"
    r = run("view", CANONICAL, "--save", out, "--force")
    assert r.exit_code == 0, r.output
    assert "/canonical/torque/measured" in entities(out)


def test_spawn_and_serve_call_the_library(monkeypatch, tmp_path):
    calls = {}

    def fake_spawn(paths, **kw):
        calls["spawn"] = (list(paths), kw)
        return []

    class FakeRec:
        def disconnect(self):
            calls["disconnected"] = True

    def fake_serve(paths, **kw):
        calls["serve"] = (list(paths), kw)
        return FakeRec(), "rerun+http://127.0.0.1:9999/proxy", []

    def interrupt(_s):
        raise KeyboardInterrupt

    monkeypatch.setattr(lib, "spawn", fake_spawn)
    monkeypatch.setattr(lib, "serve", fake_serve)
    monkeypatch.setattr("time.sleep", interrupt)
    r = run("view", CANONICAL, "--spawn", "--set", "twin.K_i=900", "--mode", "off")
    assert r.exit_code == 0, r.output
    paths, kw = calls["spawn"]
    assert paths == [str(CANONICAL)]
    assert kw["overrides"] == ("twin.K_i=900",) and kw["mode"] == "off"
    r = run("view", CANONICAL, "--serve", "--port", "9999")
    assert r.exit_code == 0, r.output
    assert "connect a viewer with: rerun rerun+http://127.0.0.1:9999/proxy" in r.stdout
    assert calls["serve"][1]["grpc_port"] == 9999 and calls["disconnected"]


def test_long_log_says_what_was_left_out_and_how_to_get_it(monkeypatch, tmp_path):
    from fswlog.view import detail

    monkeypatch.setattr(detail, "SHORT_ROWS", 5)  # canonical.csv (20 rows) counts as long
    monkeypatch.setattr(detail, "ENVELOPE_BINS", 2)
    out = tmp_path / "c.rrd"
    r = run("view", CANONICAL, "--save", out, "-j", "1")
    assert r.exit_code == 0, r.output
    left = [x for x in r.stderr.splitlines() if x.startswith("/canonical: ")]
    assert any("min/max envelope" in x and "torque/acceleration" in x for x in left)
    assert any("--signals" in x and "--window" in x and "--all" in x for x in left)
    r = run("view", CANONICAL, "--save", out, "-j", "1", "--force",
            "--signals", "acceleration_torque_nm", "--window", "0:0.05")
    assert r.exit_code == 0, r.output
    assert "torque/acceleration" not in r.stderr and "0–0.05 s" in r.stderr
    r = run("view", CANONICAL, "--save", out, "-j", "1", "--force", "--all")
    assert r.exit_code == 0, r.output
    assert "envelope" not in r.stderr
    line = one_error_line(run("view", CANONICAL, "--save", tmp_path / "x.rrd",
                              "--signals", "nope"))
    assert "--signals 'nope': not a signal" in line
    line = one_error_line(run("view", CANONICAL, "--save", tmp_path / "x.rrd",
                              "--window", "9"))
    assert "--window '9'" in line and not (tmp_path / "x.rrd").exists()


@pytest.mark.parametrize("way", MAP_WAYS)
def test_view_reads_a_raw_log_with_its_mapping(tmp_path, way):
    src, args = write_mapped_weld(tmp_path / "in", way)
    out = tmp_path / "w.rrd"
    r = run("view", src, "--save", out, "--mode", "off", *args)
    assert r.exit_code == 0, r.output
    assert f"wrote {out}" in r.stdout
    assert {"/weld/temperature/measured", "/weld/temperature/twin"} <= entities(out)


def test_view_without_the_mapping_is_one_error_line(tmp_path):
    src, _args = write_mapped_weld(tmp_path / "in", "option")
    line = one_error_line(run("view", src, "--save", tmp_path / "w.rrd"))
    assert "missing required signals" in line
    assert not (tmp_path / "w.rrd").exists()


def test_view_passes_the_map_to_spawn_and_serve(monkeypatch, tmp_path):
    src, args = write_mapped_weld(tmp_path / "in", "option")
    seen = {}
    monkeypatch.setattr(lib, "spawn", lambda paths, **kw: seen.setdefault("kw", kw) and [])
    r = run("view", src, "--spawn", *args)
    assert r.exit_code == 0, r.output
    assert seen["kw"]["mapping"] == args[1]


def _no_replay(monkeypatch):
    def refuse(*_a, **_k):
        raise AssertionError("a file was replayed before the output was checked")

    monkeypatch.setattr("fswlog.view.sinks.prepare_file", refuse)


def test_save_into_a_read_only_folder_is_one_error_line_before_any_replay(tmp_path,
                                                                            monkeypatch):
    """As root ``chmod`` does not stop writes: then ``os.open`` refuses with the error the
    system gives a normal user (EACCES) for that folder."""
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    real_open = os.open

    def refusing_open(path, flags, *args, **kwargs):
        if os.path.dirname(os.fspath(path)) == str(folder) and flags & os.O_CREAT:
            raise PermissionError(errno.EACCES, "Permission denied")
        return real_open(path, flags, *args, **kwargs)

    if os.geteuid() == 0:
        monkeypatch.setattr(os, "open", refusing_open)
    _no_replay(monkeypatch)
    try:
        r = run("view", CANONICAL, "--save", folder / "v.rrd")
    finally:
        folder.chmod(0o755)
    assert r.exit_code == 1, r.output
    assert one_error_line(r) == (f"error: {folder / 'v.rrd'}: cannot write in {folder}: "
                                 "Permission denied")
    assert list(folder.iterdir()) == []


def test_save_with_too_little_free_space_is_one_error_line_before_any_replay(tmp_path,
                                                                               monkeypatch):
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr("fswlog.outputs.shutil.disk_usage",
                        lambda _p: usage._replace(free=100))
    _no_replay(monkeypatch)
    r = run("view", CANONICAL, "--save", tmp_path / "v.rrd")
    assert r.exit_code == 1, r.output
    size = CANONICAL.stat().st_size
    assert one_error_line(r) == (f"error: {tmp_path / 'v.rrd'}: 100 bytes free in {tmp_path}, "
                                 f"less than the {size} bytes of the inputs: free some space")
    assert list(tmp_path.iterdir()) == []
