"""The MCAP channel schemas: protobuf messages built from the canonical signal table.

Rerun's MCAP loader decodes protobuf into struct columns (plottable fields), so every
channel fswlog writes uses ``message_encoding = "protobuf"``. The schemas are proto2 with
``optional double`` fields: a signal that a log does not have is absent (not 0.0), and
every signal that is present is serialised in every message, so all messages of a
channel have the same byte layout and can be encoded and decoded as numpy records.

The messages are generated from :mod:`fswlog.signals`, so the field numbers cannot
drift from the data model; ``schemas/fswlog.proto`` is the same definition as text,
regenerated with ``python -m fswlog.schema`` and checked by the tests.
"""

from __future__ import annotations

from functools import cache, lru_cache
from pathlib import Path

from .signals import LOG_SIGNALS, REPLAY_SIGNALS

PACKAGE = "fswlog"
FILE_NAME = "fswlog.proto"
WELD = "fswlog.WeldSample"
REPLAY = "fswlog.ReplaySample"
EXTRA = "fswlog.ExtraSample"
EXTRA_TEXT = "fswlog.ExtraTextSample"

_MESSAGES: dict[str, tuple[str, list[tuple[str, int, str, str]]]] = {
    # name: (comment, [(field, number, label, type)])
    "WeldSample": (
        "One sample of a weld log: every canonical signal the log has (absent otherwise).",
        [(s.name, s.field_number, "optional", "double") for s in LOG_SIGNALS],
    ),
    "ReplaySample": (
        "One step of a replay of the twin (spec §4) and, if run, the L1 controller (§5).",
        [(s.name, s.field_number, "optional", "double") for s in REPLAY_SIGNALS],
    ),
    "ExtraSample": (
        "Source columns that map to no canonical signal; names in the channel metadata "
        "'columns'.",
        [("time_s", 1, "optional", "double"), ("values", 2, "repeated", "double")],
    ),
    "ExtraTextSample": (
        "Non-numeric source columns that map to no canonical signal.",
        [("time_s", 1, "optional", "double"), ("values", 2, "repeated", "string")],
    ),
}


def proto_text() -> str:
    """The schemas as ``.proto`` source (what ``schemas/fswlog.proto`` holds)."""
    from .signals import LOG_BY_NAME, REPLAY_BY_NAME

    lines = [
        "// Generated from fswlog/signals.py by `python -m fswlog.schema`; do not edit.",
        "// Units are the suffixes of the field names (see docs/nomenclature.md).",
        'syntax = "proto2";',
        "",
        f"package {PACKAGE};",
        "",
    ]
    for name, (comment, flds) in _MESSAGES.items():
        lines.append(f"// {comment}")
        lines.append(f"message {name} {{")
        table = LOG_BY_NAME if name == "WeldSample" else REPLAY_BY_NAME
        for fname, num, label, ftype in flds:
            opts = " [packed = true]" if label == "repeated" and ftype == "double" else ""
            unit = table[fname].unit if fname in table and name in ("WeldSample",
                                                                      "ReplaySample") else ""
            tail = f"  // [{unit}]" if unit else ""
            lines.append(f"  {label} {ftype} {fname} = {num}{opts};{tail}")
        lines.append("}")
        lines.append("")
    return "\n".join(lines)


@lru_cache(maxsize=1)
def file_descriptor_set() -> bytes:
    """Serialized ``google.protobuf.FileDescriptorSet`` holding all fswlog messages
    (the MCAP schema data for ``encoding = "protobuf"``)."""
    from google.protobuf import descriptor_pb2

    fdp = descriptor_pb2.FileDescriptorProto(name=FILE_NAME, package=PACKAGE, syntax="proto2")
    F = descriptor_pb2.FieldDescriptorProto
    types = {"double": F.TYPE_DOUBLE, "string": F.TYPE_STRING}
    labels = {"optional": F.LABEL_OPTIONAL, "repeated": F.LABEL_REPEATED}
    for name, (_comment, flds) in _MESSAGES.items():
        msg = fdp.message_type.add(name=name)
        for fname, num, label, ftype in flds:
            fld = msg.field.add(name=fname, number=num, label=labels[label], type=types[ftype])
            if label == "repeated" and ftype == "double":
                fld.options.packed = True
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(fdp)
    return fds.SerializeToString(deterministic=True)


@cache
def message_class(full_name: str):
    """The protobuf message class for one schema (slow path: decoding odd layouts)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set())
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(full_name))


def field_numbers(full_name: str) -> dict[str, int]:
    """Field name → number of one schema."""
    short = full_name.split(".", 1)[1]
    return {f: n for f, n, _l, _t in _MESSAGES[short][1]}


def shipped_proto_path() -> Path:
    """Where the ``.proto`` text lives in the repository / installed package."""
    try:
        from importlib.resources import files

        return Path(str(files("fswlog.schemas") / FILE_NAME))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - source checkout
        return Path(__file__).resolve().parent.parent / "schemas" / FILE_NAME


if __name__ == "__main__":  # regenerate schemas/fswlog.proto
    out = Path(__file__).resolve().parent.parent / "schemas" / FILE_NAME
    out.write_text(proto_text(), encoding="utf-8")
    print(f"wrote {out}")
