"""All cores: a process pool gives the same results, in the same order, as a serial run;
the pool is started once and reused, warmed before it forks."""

from __future__ import annotations

import os

import pytest

from fswlog import report, simulate
from fswlog.mcap import pipeline
from fswlog.parallel import (
    LocalWorkers,
    SerialWorkers,
    map_files,
    open_workers,
    resolve_jobs,
)


def _square(x: int) -> int:
    return x * x


def test_map_files_on_two_processes_keeps_input_order():
    done = []
    out = map_files(_square, list(range(7)), 2, on_result=lambda x, r: done.append(x))
    assert out == [x * x for x in range(7)]
    assert sorted(done) == list(range(7))


@pytest.mark.parametrize("jobs", [1, 2])
def test_map_files_keeps_input_order_and_reports_each_item(jobs):
    seen, results = [], []
    out = map_files(_square, list(range(5)), jobs,
                    lambda done, total, name: seen.append((done, total, name)),
                    name=lambda x, r: f"{x}->{r}", on_result=lambda x, r: results.append((x, r)))
    assert out == [x * x for x in range(5)]
    assert [(d, t) for d, t, _ in seen] == [(i, 5) for i in range(1, 6)]
    assert sorted(n for _, _, n in seen) == sorted(f"{x}->{x * x}" for x in range(5))
    assert sorted(results) == [(x, x * x) for x in range(5)]
    if jobs == 1:  # serial: input order
        assert [n for _, _, n in seen] == [f"{x}->{x * x}" for x in range(5)]


def test_map_files_names_items_by_their_path():
    seen = []
    map_files(len, ["a/b.mcap", "c.csv"], 1, lambda d, t, n: seen.append(n))
    assert seen == ["a/b.mcap", "c.csv"]


def test_resolve_jobs():
    assert resolve_jobs(1, 10) == 1
    assert resolve_jobs(8, 3) == 3
    assert resolve_jobs(0, 100) >= 1


@pytest.fixture(scope="module")
def two_welds(tmp_path_factory):
    d = tmp_path_factory.mktemp("welds")
    for n in (1, 11):
        simulate.write_raw(simulate.simulate(n, duration_s=25.0), d)
    return d


def test_parallel_report_equals_serial(two_welds):
    serial = report.rmspe([two_welds], jobs=1)
    parallel = report.rmspe([two_welds], jobs=2)
    assert serial.ok and parallel.ok and len(serial.files) == 2
    for fmt in ("json", "csv"):
        assert report.format_rows(serial, fmt) == report.format_rows(parallel, fmt)


def test_replay_of_many_files_in_parallel_equals_serial(tmp_path, two_welds):
    from fswlog.ingest import ingest
    from fswlog.replay import ReplayOutcome, replay_files

    mcaps = []
    for csv in sorted(two_welds.glob("*.csv.gz")):
        out = tmp_path / (csv.name[:-7] + ".mcap")
        ingest(str(csv), str(out))
        mcaps.append(str(out))
    (tmp_path / "serial").mkdir()
    (tmp_path / "parallel").mkdir()
    a = replay_files(mcaps, str(tmp_path / "serial"), jobs=1)
    b = replay_files(mcaps, str(tmp_path / "parallel"), jobs=2)
    assert all(isinstance(x, ReplayOutcome) for x in a + b)
    assert [x.report.mode for x in a] == ["off", "closed_loop"]
    for name in ("exp01_simulated.replay.mcap", "exp11_simulated.replay.mcap"):
        assert (tmp_path / "serial" / name).read_bytes() == \
            (tmp_path / "parallel" / name).read_bytes()


def _pid(_x: object) -> int:
    return os.getpid()


def test_local_workers_start_once_and_are_reused_across_calls():
    with LocalWorkers(2) as w:
        first = set(map_files(_pid, list(range(6)), w))
        second = set(map_files(_pid, list(range(6)), w))
    assert os.getpid() not in first | second
    # the same (at most two) processes in both calls, no second start; which of them takes
    # part in a call depends on the machine's load
    assert len(first | second) <= 2


def test_a_single_item_runs_here_without_a_pool():
    with LocalWorkers(2) as w:
        assert map_files(_pid, ["a"], w) == [os.getpid()]
        assert w._pool is None


_WARMED: list[int] = []


def _warm() -> None:
    _WARMED.append(os.getpid())


def _warmed_here(_x: object) -> list[int]:
    return list(_WARMED)


def test_warm_runs_once_in_the_parent_and_the_forked_workers_inherit_it():
    _WARMED.clear()
    with LocalWorkers(2, warm=_warm) as w:
        seen = map_files(_warmed_here, [1, 2, 3], w)
    assert _WARMED == [os.getpid()]
    assert all(s == [os.getpid()] for s in seen)


def _mcap_threads(_x: object) -> int:
    return pipeline.threads()


def test_worker_processes_run_the_mcap_layer_without_threads():
    pipeline.set_threads(3)  # what a forked worker would inherit without its initializer
    try:
        with LocalWorkers(2) as w:
            seen = map_files(_mcap_threads, [1, 2, 3], w)
    finally:
        pipeline.set_threads(None)
    assert seen == [1, 1, 1]


def _slow_first(x: int) -> int:
    import time

    if x == 0:
        time.sleep(0.5)
    return x


def test_on_result_is_called_in_input_order_as_results_stream_in():
    got: list[int] = []
    with LocalWorkers(2) as w:
        out = map_files(_slow_first, list(range(6)), w, on_result=lambda x, r: got.append(r))
    assert out == got == list(range(6))


def test_open_workers_picks_the_backend():
    with open_workers(1) as w:
        assert isinstance(w, SerialWorkers)
    with open_workers(2) as w:
        assert isinstance(w, LocalWorkers) and w.n == 2
    with open_workers(0) as w:
        assert isinstance(w, (SerialWorkers, LocalWorkers))
