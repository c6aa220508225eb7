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


def _recording(path) -> tuple[dict, list[str]]:
    """(entity, static) → {column: repr of its values in stream order (NaN equal to NaN)}
    of the recording store, and the blueprint's view names (its ids are random)."""
    from rerun.chunk import RrdReader

    r = RrdReader(str(path))
    assert len(r.recordings()) == 1 and len(r.blueprints()) == 1
    data: dict = {}
    for ch in r.stream().to_chunks():
        b = ch.to_record_batch()
        cols = data.setdefault((ch.entity_path, ch.is_static), {})
        for n in b.schema.names:
            if ":" in n or n in ("weld_time", "sample"):
                cols.setdefault(n, []).extend(b.column(n).to_pylist())
    data = {k: {n: repr(v) for n, v in cols.items()} for k, cols in data.items()}
    names = []
    for ch in r.stream(store=r.blueprints()[0]).to_chunks():
        b = ch.to_record_batch()
        if "ViewBlueprint:display_name" in b.schema.names:
            names += b.column("ViewBlueprint:display_name").to_pylist()
    return data, sorted(str(n) for n in names)


@pytest.mark.filterwarnings("ignore::fswlog.errors.FswlogWarning")  # short welds' phases
@pytest.mark.parametrize("jobs", [1, 2])
def test_the_campaign_recording_holds_what_view_save_writes(welds, tmp_path, jobs):
    from fswlog import view

    out = tmp_path / "out"
    res = campaign.run(str(welds), str(out), jobs=jobs)
    assert res.ok and str(out / "campaign.rrd") in res.outputs
    view.save(res.replayed, tmp_path / "view.rrd")
    got, want = _recording(out / "campaign.rrd"), _recording(tmp_path / "view.rrd")
    assert sorted(got[0]) == sorted(want[0])
    for key, cols in want[0].items():  # the same data; only the start time differs
        if key[0] == "/__properties":
            cols = {n: v for n, v in cols.items() if n != "RecordingInfo:start_time"}
        assert {n: got[0][key][n] for n in cols} == cols, key
    assert got[1] == want[1]
    assert not [p for p in os.listdir(out) if p.startswith(".")]  # no temporary left


@pytest.mark.filterwarnings("ignore::fswlog.errors.FswlogWarning")  # short welds' phases
def test_report_rows_from_the_workers_log_equal_a_report_run(welds, tmp_path):
    """With the recording, each weld's report row is computed on its worker from the log
    loaded for the recording; without it, from the report's own (lean) read; both give
    the bytes of a separate ``report rmspe`` run over the replay files."""
    from fswlog import report

    a, b = tmp_path / "a", tmp_path / "b"
    res = campaign.run(str(welds), str(a), jobs=1)
    assert res.ok and campaign.run(str(welds), str(b), view=False, jobs=2).ok
    rep = report.rmspe(res.replayed)
    for fmt, name in zip(("json", "markdown", "csv"), campaign.REPORT_FILES, strict=True):
        text = report.format_rows(rep, fmt)
        want = (text if text.endswith("\n") else text + "\n").encode()
        assert (a / name).read_bytes() == want, name
        assert (b / name).read_bytes().replace(str(b).encode(), str(a).encode()) == want
