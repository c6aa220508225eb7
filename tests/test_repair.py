"""fswlog.repair: a valid file from a truncated or damaged one, and what was lost."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from fswlog import dataset, mcap
from fswlog.errors import McapError, OutputExistsError
from fswlog.outputs import atomic_output
from fswlog.repair import repair
from tests.conformance.builders import record_offsets
from tests.helpers import rerun_check


def make_log(n=40000):
    rng = np.random.default_rng(5)
    log = dataset.WeldLog(time_s=np.arange(n) * 0.001)
    log.signals["spindle_torque_nm"] = rng.normal(110, 1, n)
    log.signals["spindle_speed_rpm"] = rng.normal(1000, 1, n)
    log.signals["axial_force_n"] = rng.normal(8300, 9, n)
    keep = np.arange(0, n, 100)
    log.sparse["temperature_c"] = (log.time_s[keep], rng.normal(450, 2, len(keep)))
    log.metadata["provenance"] = {"source_file": "x.csv"}
    return log


@pytest.fixture
def good(tmp_path):
    p = tmp_path / "good.mcap"
    with atomic_output(p) as f:
        dataset.write_mcap(make_log(), f)
    return p


def read_quiet(p):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dataset.read_mcap(p)


def test_truncated_mid_chunk(tmp_path, good):
    raw = good.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: int(len(raw) * 0.6)])
    res = repair(str(cut), str(tmp_path / "fixed.mcap"))
    assert res.truncated_at is not None and not res.intact
    assert res.kept_chunks > 0 and res.last_log_time_ns is not None
    text = "\n".join(res.lines())
    assert "ends early at byte" in text and "is lost" in text
    assert rerun_check(tmp_path / "fixed.mcap").returncode == 0
    salvaged = read_quiet(cut)
    fixed = dataset.read_mcap(tmp_path / "fixed.mcap")  # valid now: no warning needed
    assert fixed.truncated_at is None
    assert 0 < fixed.n_rows < 40000
    assert np.array_equal(fixed.time_s, salvaged.time_s)
    assert np.array_equal(fixed.signals["spindle_torque_nm"],
                          salvaged.signals["spindle_torque_nm"])
    # interleaved layout: the thermocouple survives up to the cut too
    assert 0 < len(fixed.sparse["temperature_c"][0]) < 400


def test_intact_file_is_copied_whole(tmp_path, good):
    res = repair(str(good), str(tmp_path / "copy.mcap"))
    assert res.intact and res.truncated_at is None and not res.dropped
    a, b = dataset.read_mcap(good), dataset.read_mcap(tmp_path / "copy.mcap")
    assert np.array_equal(a.time_s, b.time_s)
    assert a.metadata["provenance"] == b.metadata["provenance"]


def test_crc_failure_drops_the_chunk(tmp_path, good):
    from mcap.reader import make_reader

    raw = bytearray(good.read_bytes())
    with open(good, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[1]
    start = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size
    raw[start + ci.compressed_size // 2] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    with pytest.raises(McapError, match="corrupt"):
        mcap.read(bad)
    res = repair(str(bad), str(tmp_path / "fixed.mcap"))
    assert len(res.dropped) == 1 and f"byte {ci.chunk_start_offset}" in res.dropped[0]
    fixed = dataset.read_mcap(tmp_path / "fixed.mcap")
    assert fixed.n_rows < 40000
    assert rerun_check(tmp_path / "fixed.mcap").returncode == 0


def test_other_tools_file(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "foreign.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="st", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/status", message_encoding="json", schema_id=sid)
        for i in range(50):
            w.add_message(cid, log_time=i, data=json.dumps({"i": i}).encode(), publish_time=i)
        w.finish()
    raw = p.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(raw[: len(raw) - 40])
    res = repair(str(tmp_path / "cut.mcap"), str(tmp_path / "fixed.mcap"))
    assert res.kept_messages == 50
    c = mcap.read(tmp_path / "fixed.mcap")
    assert c.unknown == {"/status": 50}


@pytest.mark.parametrize("content, message", [
    (b"", "is empty"), (b"hello, this is not an MCAP file", "is not an MCAP file"),
    (None, "nothing to recover")])
def test_unrecoverable(tmp_path, good, content, message):
    p = tmp_path / "x.mcap"
    p.write_bytes(good.read_bytes()[:30] if content is None else content)
    with pytest.raises(McapError, match=message):
        repair(str(p), str(tmp_path / "out.mcap"))
    assert not (tmp_path / "out.mcap").exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["good.mcap", "x.mcap"]


def test_existing_output_is_kept(tmp_path, good):
    out = tmp_path / "o.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(OutputExistsError):
        repair(str(good), str(out))
    assert out.read_bytes() == b"keep me"


def _metadata_flip(raw: bytes, old: bytes, new: bytes) -> bytes:
    i = raw.index(old)
    return raw[:i] + new + raw[i + len(old):]


def test_data_section_crc_mismatch_is_a_named_loss(tmp_path):
    """Issue #15 item 8: one byte of metadata changed (no chunk CRC covers it): the data
    section CRC fails, repair does not call the file intact and does not keep the
    unverifiable metadata."""
    from fswlog.mcap.validate import validate
    from fswlog.mcap.writer import Writer

    p = tmp_path / "m.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        sid = w.add_schema("s", b"", "jsonschema")
        cid = w.add_channel("/x", sid, message_encoding="json")
        w.write_messages(cid, [1, 2], [b"{}", b"{}"])
        w.add_metadata("parameters", {"twin.K_i": "1000.0"})
        w.finish()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(_metadata_flip(p.read_bytes(), b"1000.0", b"9000.0"))
    with pytest.raises(McapError, match="data section CRC mismatch"):
        mcap.read(bad)
    res = repair(str(bad), str(tmp_path / "fixed.mcap"))
    assert not res.intact
    text = "\n".join(res.lines())
    assert "data section CRC fails" in text and "metadata 'parameters'" in text
    validate(tmp_path / "fixed.mcap")
    assert mcap.read(tmp_path / "fixed.mcap").metadata == {}


def test_corrupt_summary_is_named(tmp_path, good):
    from tests.mcap.samples import footer

    raw = bytearray(good.read_bytes())
    raw[footer(bytes(raw))[0] + 30] ^= 0x01
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    res = repair(str(bad), str(tmp_path / "fixed.mcap"))
    assert not res.intact and any("summary CRC mismatch" in n for n in res.notes)
    assert dataset.read_mcap(tmp_path / "fixed.mcap").n_rows == 40000


def test_flipped_length_resumes_at_the_next_indexed_chunk(tmp_path, good):
    """Issue #15 item 3: repair names the corruption (not a truncation) and keeps the
    chunks after it, found through the CRC-valid summary."""
    from mcap.reader import make_reader

    raw = bytearray(good.read_bytes())
    with open(good, "rb") as f:
        cis = make_reader(f).get_summary().chunk_indexes
    raw[cis[2].chunk_start_offset + 6] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    res = repair(str(bad), str(tmp_path / "fixed.mcap"))
    assert res.truncated_at is None and not res.intact
    assert any(f"record at byte {cis[2].chunk_start_offset}" in d and "corrupt" in d
               for d in res.dropped)
    assert res.kept_chunks == len(cis) - 1


def test_valid_file_without_data_is_copied(tmp_path):
    """Issue #15 item 10: a valid file without channels is not "nothing to recover"."""
    from tests.conformance.builders import no_data

    p = tmp_path / "nd.mcap"
    p.write_bytes(no_data())
    res = repair(str(p), str(tmp_path / "out.mcap"))
    assert res.intact


def test_no_chunk_surviving_names_the_reason(tmp_path):
    """Issue #15 item 10: the real reason, not "no complete record after the header"."""
    from tests.conformance.builders import Options, official, record_offsets

    raw = bytearray(official(Options(attachments=False, metadata=False)))
    chunks = [o for o, op, _n in record_offsets(bytes(raw)) if op == 0x06]
    for off in chunks:
        raw[off + 9 + 60] ^= 0x01
    p = tmp_path / "c.mcap"
    p.write_bytes(bytes(raw))
    with pytest.raises(McapError, match=r"nothing to recover: chunk at byte 36: .*corrupt"):
        repair(str(p), str(tmp_path / "out.mcap"))
    assert not (tmp_path / "out.mcap").exists()


def test_output_through_a_link_to_the_input_is_refused(tmp_path, good):
    """Issue #15 item 5: not even --force writes over the input through a link."""
    from fswlog.errors import InputError

    (tmp_path / "sym.mcap").symlink_to(good)
    (tmp_path / "hard.mcap").hardlink_to(good)
    before = good.read_bytes()
    for link in ("sym.mcap", "hard.mcap"):
        with pytest.raises(InputError, match="would overwrite the input"):
            repair(str(good), str(tmp_path / link), force=True)
    assert good.read_bytes() == before


def test_loss_is_reported_per_channel(tmp_path, good):
    """Issue #15 item 11: the loss names each channel's last kept time."""
    raw = good.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: int(len(raw) * 0.6)])
    res = repair(str(cut), str(tmp_path / "fixed.mcap"))
    text = "\n".join(res.lines())
    assert "s on /weld," in text and "s on /weld/temperature_c is lost" in text


def test_a_channel_whose_messages_are_all_lost_is_left_out(tmp_path, good):
    """Cut after the first /weld chunk, before any thermocouple chunk: the repaired file
    reads like the salvaged one, without an all-NaN temperature_c column."""
    raw = good.read_bytes()
    off, _op, n = next(r for r in record_offsets(raw) if r[1] == mcap.Opcode.CHUNK)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[:off + 9 + n + 5])
    salvaged = read_quiet(cut)
    assert "temperature_c" not in salvaged.sparse and salvaged.n_rows > 0
    res = repair(str(cut), str(tmp_path / "fixed.mcap"))
    assert "channel 2 ('/weld/temperature_c'): none of its messages is kept: the channel " \
           "is left out" in res.dropped
    fixed = dataset.read_mcap(tmp_path / "fixed.mcap")
    assert "temperature_c" not in fixed.sparse and "temperature_c" not in fixed.signals
    assert np.array_equal(fixed.time_s, salvaged.time_s)
