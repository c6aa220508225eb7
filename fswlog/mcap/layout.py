"""The byte layout of one channel's messages as a numpy record dtype.

Every message fswlog writes on a channel has the same bytes apart from the values: the
MCAP Message record header (opcode, length, channel, sequence, log and publish time),
then each field's key, a length for a packed field, and the doubles. So a run of
messages is one numpy array of this dtype, encoded and decoded in one step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .wire import WireType, encode_varint, field_key

#: Bytes of a Message record before its payload: opcode, record length, channel id,
#: sequence, log time, publish time.
MESSAGE_HEADER_SIZE = 1 + 8 + 2 + 4 + 8 + 8


def record_dtype(payload_layout: list[tuple[str, int, str]]) -> np.dtype:
    """Packed record dtype: MCAP message header + protobuf payload.

    *payload_layout* is a list of (name, key length, kind) with kind ``"f8"`` (one
    double, wire type 1) or ``"p<N>"`` (a packed repeated double of N values).
    """
    spec: list[tuple[str, str] | tuple[str, str, tuple[int]]] = [
        ("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("lt", "<u8"),
        ("pt", "<u8"),
    ]
    for i, (_name, taglen, kind) in enumerate(payload_layout):
        spec.append((f"tag{i}", f"V{taglen}"))
        if kind == "f8":
            spec.append((f"v{i}", "<f8"))
        else:
            n = int(kind[1:])
            spec.append((f"n{i}", f"V{len(encode_varint(8 * n))}"))
            if n:
                spec.append((f"v{i}", "<f8", (n,)))
    return np.dtype(spec)


@dataclass
class Layout:
    """Byte layout of one channel's messages: field names, numbers and kinds (``"f8"``
    or ``"p<N>"``), with the record dtype, the field keys and the packed lengths."""

    names: list[str]
    numbers: list[int]
    kinds: list[str]
    dtype: np.dtype = field(init=False)
    tags: list[bytes] = field(init=False)
    lens: list[bytes] = field(init=False)

    def __post_init__(self) -> None:
        self.tags = [field_key(n, WireType.I64 if k == "f8" else WireType.LEN)
                     for n, k in zip(self.numbers, self.kinds, strict=True)]
        self.lens = [b"" if k == "f8" else encode_varint(8 * int(k[1:])) for k in self.kinds]
        layout = [(nm, len(t), k)
                  for nm, t, k in zip(self.names, self.tags, self.kinds, strict=True)]
        self.dtype = record_dtype(layout)
