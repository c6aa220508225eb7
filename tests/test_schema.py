"""Tests of fswlog.schema: the protobuf schemas generated from fswlog.signals."""

from __future__ import annotations

import hashlib
import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from google.protobuf import descriptor_pb2

from fswlog import schema
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS

REPO = Path(__file__).resolve().parent.parent
COMMITTED = REPO / "schemas" / "fswlog.proto"

F = descriptor_pb2.FieldDescriptorProto
SIGNAL_MESSAGES = {schema.WELD: LOG_SIGNALS, schema.REPLAY: REPLAY_SIGNALS}


def fds() -> descriptor_pb2.FileDescriptorSet:
    return descriptor_pb2.FileDescriptorSet.FromString(schema.file_descriptor_set())


# --- the .proto text ----------------------------------------------------------------------


def test_proto_text_equals_committed_file():
    assert COMMITTED.read_text(encoding="utf-8") == schema.proto_text()


def test_shipped_proto_equals_proto_text():
    assert schema.shipped_proto_path().read_text(encoding="utf-8") == schema.proto_text()


def test_proto_text_header():
    lines = schema.proto_text().splitlines()
    assert lines[2] == 'syntax = "proto2";'
    assert lines[4] == "package fswlog;"
    assert [m for m in re.findall(r"^message (\w+) \{$", schema.proto_text(), re.M)] == [
        "WeldSample", "ReplaySample", "ExtraSample", "ExtraTextSample"]


def _proto_fields(message: str) -> list[tuple[str, str, str, int, str]]:
    body = re.search(rf"^message {message} \{{\n(.*?)^\}}", schema.proto_text(),
                     re.M | re.S).group(1)
    out = []
    for line in body.splitlines():
        m = re.fullmatch(r"  (optional|repeated) (double|string) (\w+) = (\d+)"
                         r"( \[packed = true\])?;(?:  // \[(.*)\])?", line)
        assert m, line
        out.append((m.group(1), m.group(2), m.group(3), int(m.group(4)), m.group(6) or ""))
    return out


@pytest.mark.parametrize("message, signals", [("WeldSample", LOG_SIGNALS),
                                              ("ReplaySample", REPLAY_SIGNALS)])
def test_proto_text_fields_follow_signals(message, signals):
    assert _proto_fields(message) == [
        ("optional", "double", s.name, s.field_number, s.unit) for s in signals]


def test_proto_text_extra_messages():
    assert _proto_fields("ExtraSample") == [("optional", "double", "time_s", 1, ""),
                                            ("repeated", "double", "values", 2, "")]
    assert "repeated double values = 2 [packed = true];" in schema.proto_text()
    assert _proto_fields("ExtraTextSample") == [("optional", "double", "time_s", 1, ""),
                                                ("repeated", "string", "values", 2, "")]


# --- the FileDescriptorSet ----------------------------------------------------------------


def test_descriptor_set_parses():
    s = fds()
    assert len(s.file) == 1
    f = s.file[0]
    assert (f.name, f.package, f.syntax) == ("fswlog.proto", "fswlog", "proto2")
    assert [m.name for m in f.message_type] == [
        "WeldSample", "ReplaySample", "ExtraSample", "ExtraTextSample"]
    assert not f.dependency


@pytest.mark.parametrize("full_name", list(SIGNAL_MESSAGES))
def test_descriptor_fields_follow_signals(full_name):
    short = full_name.split(".")[1]
    msg = next(m for m in fds().file[0].message_type if m.name == short)
    signals = SIGNAL_MESSAGES[full_name]
    assert [(fld.name, fld.number) for fld in msg.field] == [
        (s.name, s.field_number) for s in signals]
    assert all(fld.label == F.LABEL_OPTIONAL and fld.type == F.TYPE_DOUBLE for fld in msg.field)


def test_descriptor_extra_messages():
    msgs = {m.name: m for m in fds().file[0].message_type}
    values = msgs["ExtraSample"].field[1]
    assert (values.name, values.number, values.label, values.type) == (
        "values", 2, F.LABEL_REPEATED, F.TYPE_DOUBLE)
    assert values.options.packed is True
    text_values = msgs["ExtraTextSample"].field[1]
    assert (text_values.name, text_values.number, text_values.label, text_values.type) == (
        "values", 2, F.LABEL_REPEATED, F.TYPE_STRING)
    for m in msgs.values():
        assert (m.field[0].name, m.field[0].number, m.field[0].type) == (
            "time_s", 1, F.TYPE_DOUBLE)


@pytest.mark.parametrize("full_name", list(SIGNAL_MESSAGES))
def test_message_class_field_numbers(full_name):
    cls = schema.message_class(full_name)
    d = cls.DESCRIPTOR
    assert d.full_name == full_name
    signals = SIGNAL_MESSAGES[full_name]
    assert {f.name: f.number for f in d.fields} == {s.name: s.field_number for s in signals}
    assert schema.field_numbers(full_name) == {s.name: s.field_number for s in signals}


def test_field_numbers_are_unique_and_positive():
    for signals in (LOG_SIGNALS, REPLAY_SIGNALS):
        numbers = [s.field_number for s in signals]
        assert len(set(numbers)) == len(numbers)
        assert min(numbers) == 1
        assert [s.name for s in signals][0] == "time_s"


def test_message_class_is_cached():
    assert schema.message_class(schema.WELD) is schema.message_class(schema.WELD)


def test_weld_sample_wire_format():
    """An optional double is tag (number << 3 | 1) and 8 little-endian bytes; absent
    fields are not serialised (a signal a log lacks is absent, not 0.0)."""
    cls = schema.message_class(schema.WELD)
    msg = cls(time_s=0.5, axial_force_n=-0.0)
    data = msg.SerializeToString(deterministic=True)
    assert data == bytes([1 << 3 | 1]) + struct.pack("<d", 0.5) + bytes(
        [5 << 3 | 1]) + struct.pack("<d", -0.0)
    back = cls.FromString(data)
    assert back.HasField("axial_force_n") and not back.HasField("spindle_torque_nm")
    assert str(back.axial_force_n) == "-0.0"


def test_extra_sample_packed_wire_format():
    cls = schema.message_class(schema.EXTRA)
    data = cls(time_s=1.0, values=[1.0, 2.0]).SerializeToString(deterministic=True)
    assert data == (b"\x09" + struct.pack("<d", 1.0) + b"\x12\x10"
                    + struct.pack("<2d", 1.0, 2.0))


def test_extra_text_sample():
    cls = schema.message_class(schema.EXTRA_TEXT)
    back = cls.FromString(cls(time_s=2.0, values=["ok", "°C"]).SerializeToString())
    assert list(back.values) == ["ok", "°C"] and back.time_s == 2.0


def test_unknown_message_name():
    with pytest.raises(KeyError):
        schema.message_class("fswlog.NoSuchSample")


# --- determinism --------------------------------------------------------------------------


def test_descriptor_bytes_deterministic_across_processes():
    here = hashlib.sha256(schema.file_descriptor_set()).hexdigest()
    code = ("import hashlib; from fswlog import schema; "
            "print(hashlib.sha256(schema.file_descriptor_set()).hexdigest()); "
            "print(hashlib.sha256(schema.proto_text().encode()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout.split()
    assert out == [here, hashlib.sha256(schema.proto_text().encode()).hexdigest()]


def test_descriptor_bytes_are_canonical():
    """Re-serialising the parsed set gives the same bytes (no unknown fields, canonical
    order), so the MCAP schema record is stable."""
    raw = schema.file_descriptor_set()
    assert fds().SerializeToString(deterministic=True) == raw
    assert schema.proto_text() == schema.proto_text()
