"""fswlog.campaign: the pipeline over a folder (ingest → replay → report), its planned
outputs, its progress lines and its errors before any work."""

from __future__ import annotations

import json
import os

import pytest

from fswlog import campaign
from fswlog.errors import InputError, OutputExistsError


@pytest.fixture(scope="module")
def welds(tmp_path_factory):
    """Two short simulated welds as raw logs: exp. 1 (open loop) and exp. 11 (closed)."""
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("welds")
    write_raw(simulate(1, duration_s=8.0), d, stem="exp01")
    write_raw(simulate(11, duration_s=8.0), d, stem="exp11")
    return d


def test_outputs_of_a_raw_log_and_of_an_mcap():
    assert campaign.outputs_of("in/a.CSV.gz", "out") == ["out/a.mcap", "out/a.replay.mcap"]
    assert campaign.outputs_of("in/b.mcap", "out") == ["out/b.replay.mcap"]


def test_run_writes_every_output_and_reports(welds, tmp_path):
    out = tmp_path / "out"
    said: list[str] = []
    res = campaign.run(str(welds), str(out), view=False, jobs=1, progress=said.append)
    assert res.ok, res.errors
    assert sorted(os.listdir(out)) == ["exp01.mcap", "exp01.replay.mcap", "exp11.mcap",
                                       "exp11.replay.mcap", "rmspe.csv", "rmspe.json",
                                       "rmspe.md"]
    assert said[:2] == ["[1/2] ingested + replayed exp01.csv.gz",
                        "[2/2] ingested + replayed exp11.csv.gz"]
    assert res.report is not None and len(res.report.files) == 2
    doc = json.loads(campaign.summary_json(res))
    assert doc["replayed"] == res.replayed and doc["errors"] == []
    # a second run refuses before any work, naming one of the earlier outputs
    with pytest.raises(OutputExistsError, match="and 6 more of an earlier run"):
        campaign.run(str(welds), str(out), view=False)


def test_not_a_folder_and_an_empty_folder(tmp_path):
    with pytest.raises(InputError, match="is not a folder of weld logs"):
        campaign.run(str(tmp_path / "missing"), str(tmp_path / "out"))
    with pytest.raises(InputError, match="holds no weld logs"):
        campaign.run(str(tmp_path), str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_a_failing_weld_is_one_error_and_the_others_go_on(welds, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for name in ("exp01.csv.gz", "exp01.toml"):
        (src / name).write_bytes((welds / name).read_bytes())
    (src / "bad.csv").write_text("time_s,nothing\n0,1\n")
    said: list[str] = []
    res = campaign.run(str(src), str(tmp_path / "out"), view=False, jobs=1,
                       progress=said.append)
    assert not res.ok and len(res.errors) == 1 and "bad.csv" in res.errors[0]
    assert res.replayed == [str(tmp_path / "out" / "exp01.replay.mcap")]
    assert "[1/2] failed: bad.csv" in said


def _files(out) -> dict[str, bytes]:
    return {p.name: p.read_bytes().replace(str(out).encode() + b"/", b"OUT/")
            for p in sorted(out.iterdir())}


def test_two_local_workers_write_the_serial_bytes(welds, tmp_path):
    from fswlog.parallel import LocalWorkers

    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert campaign.run(str(welds), str(a), view=False, jobs=1).ok
    assert campaign.run(str(welds), str(b), view=False, jobs=2).ok
    with LocalWorkers(2) as workers:  # a pool the caller started, used by every stage
        assert campaign.run(str(welds), str(c), view=False, jobs=workers).ok
        assert workers._pool is not None
    assert _files(a) == _files(b) == _files(c)
