"""fswlog.cluster: the per-file work on a real Dask cluster gives the serial run's bytes.

A ``LocalCluster`` with worker processes, and ``dask scheduler`` / ``dask worker``
processes started here on 127.0.0.1 (free ports, bounded waits, always stopped). No
timing is asserted.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fswlog import campaign
from fswlog.cluster import DaskWorkers, WorkerLost, run_in
from fswlog.errors import ParameterError
from fswlog.parallel import map_files
from tests.helpers import cli

distributed = pytest.importorskip("distributed")

DASK = Path(sys.executable).parent / "dask"
WAIT_S = 90.0


@pytest.fixture(scope="module")
def welds(tmp_path_factory) -> Path:
    """Two short simulated welds as raw logs: exp. 1 (open loop) and exp. 11 (closed)."""
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("welds")
    write_raw(simulate(1, duration_s=8.0), d, stem="exp01")
    write_raw(simulate(11, duration_s=8.0), d, stem="exp11")
    return d


@pytest.fixture(scope="module")
def serial(welds, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("serial") / "out"
    res = campaign.run(str(welds), str(out), view=False, jobs=1)
    assert res.ok, res.errors
    return out


def _same_outputs(a: Path, b: Path) -> None:
    """Every file of *a* and *b* byte for byte (the output folder's own path, written in
    the report's ``path`` fields, replaced)."""
    assert sorted(os.listdir(a)) == sorted(os.listdir(b))
    for name in sorted(os.listdir(a)):
        da = (a / name).read_bytes().replace(str(a).encode() + b"/", b"OUT/")
        db = (b / name).read_bytes().replace(str(b).encode() + b"/", b"OUT/")
        assert da == db, name


def test_campaign_on_a_local_cluster_gives_the_serial_bytes(local_cluster, welds, serial,
                                                            tmp_path):
    out = tmp_path / "out"
    said: list[str] = []
    res = campaign.run(str(welds), str(out), view=False,
                       scheduler=local_cluster.scheduler_address, progress=said.append)
    assert res.ok, res.errors
    _same_outputs(serial, out)
    # the same progress lines as a serial run: counts in order, names as they finish
    prog = [s for s in said if s.startswith("[")]
    assert [s.split("]")[0] for s in prog] == ["[1/2", "[2/2"]
    assert sorted(s.split("] ")[1] for s in prog) == ["ingested + replayed exp01.csv.gz",
                                                      "ingested + replayed exp11.csv.gz"]


def test_a_relative_path_is_the_clients(local_cluster, welds, tmp_path, monkeypatch):
    monkeypatch.chdir(welds)
    with DaskWorkers(local_cluster.scheduler_address) as w:
        sizes = map_files(os.path.getsize, ["exp01.csv.gz", "exp11.toml"], w)
    assert sizes == [(welds / "exp01.csv.gz").stat().st_size,
                     (welds / "exp11.toml").stat().st_size]


def test_run_in_a_folder_the_worker_lacks_runs_in_place(tmp_path):
    assert run_in(str(tmp_path / "missing"), os.path.isabs, "x") is False


def _die_once(marker: str, x: int) -> int:
    """Kill this worker process the first time (as a crash mid-file would)."""
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return x * 10


def _always_die(x: int) -> int:
    os._exit(1)


def test_a_worker_that_dies_mid_item_is_replaced_and_the_item_run_again(local_cluster,
                                                                        tmp_path):
    from functools import partial

    with DaskWorkers(local_cluster.scheduler_address) as w:
        out = map_files(partial(_die_once, str(tmp_path / "marker")), [1, 2, 3], w)
    assert out == [10, 20, 30]


def test_an_item_that_kills_every_worker_is_reported(tmp_path):
    with distributed.LocalCluster(processes=True, n_workers=1, threads_per_worker=1,
                                  dashboard_address=":0", host="127.0.0.1") as c, \
            DaskWorkers(c.scheduler_address) as w, \
            pytest.raises(WorkerLost, match="died on every attempt"):
        map_files(_always_die, [7], w)


def test_a_cluster_without_workers_reports_the_items_instead_of_waiting_forever():
    # what a nanny that cannot restart its dead worker leaves: items no worker will run
    with distributed.LocalCluster(processes=True, n_workers=0, dashboard_address=":0",
                                  host="127.0.0.1") as c, \
            DaskWorkers(c.scheduler_address, no_worker_timeout_s=2) as w, \
            pytest.raises(WorkerLost, match="no Dask worker left for 2 s") as err:
        map_files(abs, [-1, -2], w)
    assert "(and 1 more item(s))" in str(err.value) and "-1" in str(err.value)


def test_no_scheduler_there_is_one_parameter_error():
    with pytest.raises(ParameterError, match="cannot reach the Dask scheduler"):
        DaskWorkers(f"tcp://127.0.0.1:{_free_port()}", timeout_s=2)


# --- dask scheduler / dask worker processes -------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


@pytest.fixture
def dask_processes(tmp_path):
    """A scheduler and a worker with two single-threaded processes, started in a folder
    of their own (they need nothing from the client's working directory)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    home = tmp_path / "workers"
    home.mkdir()
    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--dashboard-address", ":0", "--no-show"],
            cwd=home, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        procs.append(subprocess.Popen(
            [str(DASK), "worker", address, "--nworkers", "2", "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard", "--local-directory", str(home)],
            cwd=home, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + WAIT_S
        while True:
            assert all(p.poll() is None for p in procs), "a dask process exited"
            try:
                with DaskWorkers(address, timeout_s=5) as w:
                    if w.n_workers() >= 2:
                        break
            except ParameterError:
                pass
            assert time.monotonic() < deadline, "the dask workers did not come up"
            time.sleep(0.5)
        yield address
    finally:
        _stop(procs[::-1])


def test_campaign_on_dask_worker_processes_gives_the_serial_rmspe_json(dask_processes, welds,
                                                                      serial, tmp_path):
    out = tmp_path / "out"
    r = cli("campaign", welds, "-o", out, "--no-view", "--scheduler", dask_processes)
    assert r.exit_code == 0, r.output
    assert "[2/2] ingested + replayed" in r.stderr
    digest = (out / "rmspe.json").read_bytes().replace(str(out).encode() + b"/", b"OUT/")
    want = (serial / "rmspe.json").read_bytes().replace(str(serial).encode() + b"/", b"OUT/")
    assert digest == want
    _same_outputs(serial, out)


def test_replay_and_report_on_a_local_cluster_give_the_serial_results(local_cluster, serial,
                                                                      tmp_path):
    from fswlog import report
    from fswlog.replay import ReplayOutcome, replay_files

    mcaps = [str(serial / "exp01.mcap"), str(serial / "exp11.mcap")]
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = replay_files(mcaps, str(tmp_path / "a"), jobs=1)
    with DaskWorkers(local_cluster.scheduler_address) as w:
        b = replay_files(mcaps, str(tmp_path / "b"), jobs=w)
        rep = report.rmspe([str(tmp_path / "b")], jobs=w)
    assert all(isinstance(x, ReplayOutcome) for x in a + b)
    for name in ("exp01.replay.mcap", "exp11.replay.mcap"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    want = report.rmspe([str(tmp_path / "b")], jobs=1)
    assert report.format_rows(rep, "json") == report.format_rows(want, "json")
