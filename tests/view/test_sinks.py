"""fswlog.view.sinks: the .rrd file (headless, atomic, verified by rerun), the gRPC server."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
import rerun as rr
from rerun.chunk import RrdReader

from fswlog import view
from fswlog.errors import FswlogError, OutputExistsError
from tests.view.helpers import FORCE_PLATEAU_WARNING, scalars

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def test_save_is_headless(files, tmp_path, monkeypatch):
    def refuse(*_a, **_k):
        raise AssertionError("a viewer or server was started")

    for name in ("spawn", "connect_grpc", "serve_grpc"):
        monkeypatch.setattr(rr.RecordingStream, name, refuse)
    monkeypatch.setattr(rr, "serve_web_viewer", refuse)
    out = tmp_path / "h.rrd"
    view.save([files["replay"]], out)
    assert RrdReader(str(out)).recordings()
    assert [p.name for p in tmp_path.iterdir()] == ["h.rrd"]  # no temporary left

def test_output_exists_needs_force(files, tmp_path):
    out = tmp_path / "o.rrd"
    out.write_bytes(b"x")
    with pytest.raises(OutputExistsError, match="exists; use --force"):
        view.save([files["replay"]], out)
    view.save([files["replay"]], out, force=True)
    assert "/exp01/torque/measured" in scalars(out)

def test_serve_over_grpc(files):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rec, uri, prepared = view.serve([files["replay"]], grpc_port=port)
    try:
        assert uri.startswith("rerun+http://") and f":{port}/" in uri
        assert prepared[0].root == "exp01"
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass  # something listens
    finally:
        rec.disconnect()

def test_rerun_verifies_the_file_and_its_footer(saved):
    exe = Path(sys.executable).parent / "rerun"
    res = subprocess.run([str(exe), "rrd", "verify", "--check-footers", "true",
                          str(saved["rrd"])], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr

def test_serve_refuses_a_port_in_use(files):
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(FswlogError, match=f"cannot serve on port {port}"):
            view.serve([files["replay"]], grpc_port=port)


def test_save_on_two_workers_writes_what_a_serial_save_writes(files, tmp_path):
    paths = [files["replay"], files["mcap"]]
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    pa = view.save(paths, a, jobs=1)
    pb = view.save(paths, b, jobs=2)
    assert [p.root for p in pa] == [p.root for p in pb] == ["exp01", "exp01_2"]
    sa, sb = scalars(a), scalars(b)
    assert sorted(sa) == sorted(sb)
    for ent in sa:
        for k in ("weld_time", "sample", "values"):
            assert sa[ent][k].tobytes() == sb[ent][k].tobytes(), (ent, k)
    assert len(RrdReader(str(b)).blueprints()) == 1


def test_an_rrd_stream_without_welds_writes_nothing_and_an_error_leaves_nothing(files,
                                                                               tmp_path):
    with view.RrdStream(tmp_path / "none.rrd"):
        pass
    p = view.prepare_file(files["replay"])
    with pytest.raises(RuntimeError, match="stop"), view.RrdStream(tmp_path / "x.rrd") as rrd:
        assert rrd.add(p).root == p.root
        raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
