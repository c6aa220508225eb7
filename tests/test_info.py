"""Tests of fswlog.info: what `fswlog info` says about an MCAP file."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from fswlog import dataset
from fswlog.info import describe, file_info, format_text
from fswlog.outputs import atomic_output
from tests.mcap.samples import write_sample


def weld_with_gap(path):
    t = np.arange(1000) * 0.001
    t[600:] += 0.05  # one gap of 51 ms after t = 0.599 s
    log = dataset.WeldLog(time_s=t)
    log.signals["spindle_torque_nm"] = np.full(1000, 110.0)
    log.metadata["provenance"] = {"source_file": "w.csv"}
    with atomic_output(path) as f:
        dataset.write_mcap(log, f)


def test_describe_a_weld_log(tmp_path):
    p = tmp_path / "w.mcap"
    weld_with_gap(p)
    d = describe(p)
    assert d["file"] == str(p) and d["size_bytes"] == p.stat().st_size
    assert d["truncated_at_byte"] is None
    (weld,) = d["channels"]
    assert (weld["topic"], weld["schema"], weld["role"]) == ("/weld", "fswlog.WeldSample", "base")
    assert weld["samples"] == 1000 and weld["gaps"] == 1
    assert weld["largest_gap_s"] == pytest.approx(0.051, abs=1e-12)
    assert weld["largest_gap_at_s"] == 0.599
    assert weld["fields"] == ["time_s", "spindle_torque_nm"]
    assert d["metadata"]["provenance"] == {"source_file": "w.csv"}
    json.dumps(d)  # JSON-able
    text = format_text(d)
    assert text.splitlines()[0] == f"{p}: {d['size_bytes']} bytes, {d['chunks']} chunks"
    assert "/weld [fswlog.WeldSample] 1000 samples" in text and "1 gaps" in text


def test_describe_lists_text_channels_and_attachments(tmp_path):
    buf = io.BytesIO()
    write_sample(buf)
    p = tmp_path / "s.mcap"
    p.write_bytes(buf.getvalue())
    d = describe(p)
    assert [c["topic"] for c in d["channels"]] == ["/weld", "/replay", "/extra", "/text"]
    assert d["attachments"] == [{"name": "notes.txt", "media_type": "text/plain",
                                 "size_bytes": len("Schweißnaht 7\n".encode())}]
    assert "attachments:\n  notes.txt (text/plain" in format_text(d)



def test_inspect_is_a_typed_record(tmp_path):
    p = tmp_path / "w.mcap"
    weld_with_gap(p)
    fi = file_info(p)
    (weld,) = fi.channels
    assert weld.timing is not None and weld.timing.samples == 1000 and weld.timing.gaps == 1
    assert weld.fields == ("time_s", "spindle_torque_nm") and weld.role == "base"
    assert fi.as_dict() == describe(p)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_timing_gathered_block_by_block_equals_the_whole_column(seed):
    from fswlog.info import Timing, _Clock

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.choice([0.001, 0.001, 0.002, 0.0015, 0.05], size=5001 + seed))
    t[2000:2003] = t[1999]  # repeated times: zero steps
    clock = _Clock(True)
    clock.MERGE = 300  # merge the step counts often
    for a, b in zip(range(0, len(t), 777), range(777, len(t) + 777, 777), strict=True):
        clock.add(t[a:b], np.arange(a, min(b, len(t)), dtype=np.uint64))
    assert clock.ok and clock.timing() == Timing.of(t)
    late = _Clock(True)
    late.add(t[10:20], np.arange(10, 20, dtype=np.uint64))
    late.add(t[:10], np.arange(10, dtype=np.uint64))  # out of log-time order
    assert not late.ok
