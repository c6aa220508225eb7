"""All cores: a process pool gives the same results, in the same order, as a serial run."""

from __future__ import annotations

import pytest

from fswlog import report, simulate
from fswlog.parallel import map_files, map_ordered, resolve_jobs


def _square(x: int) -> int:
    return x * x


def test_map_ordered_keeps_input_order():
    done = []
    out = map_ordered(_square, list(range(7)), jobs=2, on_done=lambda i, r: done.append(i))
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
