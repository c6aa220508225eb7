"""Conformance-style set: MCAP files covering every record type and option combination
(:mod:`tests.conformance.builders`), damaged systematically — one byte flipped in the
opcode, the length and the body of every record, the file cut at every record boundary
and inside every record — and checked against the strict validator.

For every damaged copy the validator rejects:

- ``info`` reports the damage with its byte offset (an error, or the truncation warning
  for a cut) — for files whose data section carries a CRC, where every byte is covered;
- ``repair`` never calls it intact, names a loss, and its output passes the validator;
- what survives is exactly the complete, CRC-valid data: for a cut, every message of
  the chunks (and loose messages) that end before the cut; for a flip, a subset of the
  original messages.
"""

from __future__ import annotations

import io
import struct
import warnings

import pytest
from mcap.reader import make_reader

from fswlog.errors import FswlogWarning, McapError
from fswlog.info import file_info
from fswlog.mcap import Opcode, chunk_data, iter_buffer_records
from fswlog.mcap.validate import validate
from fswlog.repair import repair
from tests.conformance import builders

FILES = {o.name: (lambda o=o: builders.official(o), o.data_crc) for o in builders.OPTIONS}
FILES["fswlog"] = (builders.fswlog_file, True)
FILES["nodata"] = (builders.no_data, True)


def messages(raw: bytes) -> set[tuple[str, int, bytes]]:
    r = make_reader(io.BytesIO(raw))
    return {(c.topic, m.log_time, m.data) for _s, c, m in r.iter_messages(log_time_order=False)}


def message_ends(raw: bytes) -> dict[tuple[str, int, bytes], int]:
    """Each message of *raw* → the end of the record that holds it (its chunk, or
    itself outside chunks)."""
    topics = {c.id: c.topic for c in make_reader(io.BytesIO(raw)).get_summary().channels
              .values()} if make_reader(io.BytesIO(raw)).get_summary() else {}
    if not topics:
        topics = {c.id: c.topic for _s, c, _m in
                  make_reader(io.BytesIO(raw)).iter_messages(log_time_order=False)}
    ends: dict[tuple[str, int, bytes], int] = {}

    def add(rec: bytes, end: int) -> None:
        cid, _seq, lt, _pt = struct.unpack_from("<HIQQ", rec, 0)
        ends[(topics[cid], lt, bytes(rec[22:]))] = end

    for off, op, n in builders.record_offsets(raw):
        end = off + 9 + n
        if op == Opcode.CHUNK:
            _h, data = chunk_data(raw[off + 9:end], "", len(raw))
            for iop, start, length in iter_buffer_records(data):
                if iop == Opcode.MESSAGE:
                    add(data[start:start + length], end)
        elif op == Opcode.MESSAGE:
            add(raw[off + 9:end], end)
    return ends


def mutations(raw: bytes):
    """``(label, damaged bytes, cut or None)``: bounded and systematic."""
    recs = builders.record_offsets(raw)
    for off, op, n in recs:
        for label, i in (("opcode", off), ("length", off + 1), ("length-high", off + 6),
                         ("body", off + 9 + n // 2)):
            if label == "body" and n == 0:
                continue
            b = bytearray(raw)
            b[i] ^= 0x01 if label != "length-high" else 0x40
            yield f"flip {label} of 0x{op:02x} at {off}", bytes(b), None
        yield f"cut inside 0x{op:02x} at {off}", raw[: off + 9 + n // 2], off
        yield f"cut before 0x{op:02x} at {off}", raw[:off], off
    yield "cut closing magic", raw[:-3], len(raw) - 3
    b = bytearray(raw)
    b[-1] ^= 0x01
    yield "flip closing magic", bytes(b), None
    yield "trailing bytes", raw + b"\x00" * 5, None


@pytest.mark.parametrize("name", sorted(FILES))
def test_conformance_file(tmp_path, name):
    make, covered = FILES[name]
    raw = make()
    good = tmp_path / "good.mcap"
    good.write_bytes(raw)
    validate(good)
    res = repair(str(good), str(tmp_path / "copy.mcap"))
    assert res.intact and not res.dropped and not res.notes
    validate(tmp_path / "copy.mcap")
    assert messages((tmp_path / "copy.mcap").read_bytes()) == messages(raw)
    original = messages(raw)
    ends = message_ends(raw)
    assert set(ends) == original
    checked = 0
    for i, (label, bad, cut) in enumerate(mutations(raw)):
        p = tmp_path / f"m{i}.mcap"
        p.write_bytes(bad)
        try:
            validate(p)
            continue  # the damage is invisible to the spec (e.g. a header string)
        except McapError as err:
            assert "byte" in (err.where or ""), (label, err)
        checked += 1
        if covered:
            with warnings.catch_warnings(record=True) as ws:
                warnings.simplefilter("always")
                try:
                    file_info(p)
                    reported = [w for w in ws if issubclass(w.category, FswlogWarning)
                                and "byte" in str(w.message)]
                    assert reported, f"{label}: info calls a damaged file intact"
                except McapError as err:
                    assert "byte" in str(err), (label, str(err))
        out = tmp_path / f"r{i}.mcap"
        try:
            r = repair(str(p), str(out))
        except McapError as err:
            assert "nothing to recover" in str(err) or "not an MCAP file" in str(err), label
            assert not out.exists()
            continue
        assert not r.intact, f"{label}: repair calls a damaged file intact"
        assert r.dropped or r.notes or r.truncated_at is not None, label
        validate(out)
        kept = messages(out.read_bytes())
        assert kept <= original, f"{label}: repair kept damaged data"
        if cut is not None and bad == raw[:len(bad)]:
            assert kept == {m for m, end in ends.items() if end <= len(bad)}, \
                f"{label}: the survivors are not exactly the complete data"
        out.unlink()
        p.unlink()
    assert checked > 10
