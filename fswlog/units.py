"""Units written in raw log headers, and their conversion to the canonical units.

A raw header names a column and, optionally, its unit in brackets or parentheses at the
end: ``Kraft [kN]``, ``force (kN)``, ``Drehzahl [1/min]``, ``T [°C]``. :func:`parse_header`
splits it; :func:`conversion` looks the unit up for a physical quantity (the
``quantity`` of a :class:`~fswlog.signals.Signal`) and returns the :class:`Conversion` to
the canonical unit of that quantity. Values are converted once, at the reader.

A conversion is ``y = (x + offset) * scale / divisor``; each step is skipped when it is
the identity, so a no-op conversion returns the very same float64 bits. Factors that are
exact decimal fractions (ms, N·cm, µm) divide by an exact integer instead of multiplying
by its inexact reciprocal, so ``12 ms`` becomes exactly the double nearest to 0.012 s.

Unit spellings are matched exactly first, then case-insensitively within the quantity
(``RPM``, ``KN``); the micro sign (U+00B5) and the Greek mu (U+03BC) are the same letter,
and ``·``, ``⋅``, ``*``, ``.``, ``-`` and a space between ``N`` and ``m`` all mean a product.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .signals import LOG_SIGNALS

#: Canonical unit of each physical quantity (the ``unit`` of its signals).
CANONICAL_UNITS: dict[str, str] = {}
for _s in LOG_SIGNALS:
    CANONICAL_UNITS.setdefault(_s.quantity, _s.unit)
del _s

#: Spellings accepted per quantity: unit -> (scale, divisor, offset), so that
#: canonical = (raw + offset) * scale / divisor.
_UNITS: dict[str, dict[str, tuple[float, float, float]]] = {
    "force": {
        "N": (1.0, 1.0, 0.0),
        "kN": (1000.0, 1.0, 0.0),
        "daN": (10.0, 1.0, 0.0),
        # 1 lbf = 0.45359237 kg x 9.80665 m/s² = 4.4482216152605 N exactly.
        "lbf": (4.4482216152605, 1.0, 0.0),
    },
    "torque": {
        "N·m": (1.0, 1.0, 0.0),
        "Nm": (1.0, 1.0, 0.0),
        "kN·m": (1000.0, 1.0, 0.0),
        "kNm": (1000.0, 1.0, 0.0),
        "N·cm": (1.0, 100.0, 0.0),
        "Ncm": (1.0, 100.0, 0.0),
    },
    "rotational_speed": {
        "1/min": (1.0, 1.0, 0.0),
        "rpm": (1.0, 1.0, 0.0),
        "U/min": (1.0, 1.0, 0.0),
        "r/min": (1.0, 1.0, 0.0),
        "rev/min": (1.0, 1.0, 0.0),
        "min^-1": (1.0, 1.0, 0.0),
        "min-1": (1.0, 1.0, 0.0),
        "min⁻¹": (1.0, 1.0, 0.0),
        "1/s": (60.0, 1.0, 0.0),
        "Hz": (60.0, 1.0, 0.0),
        "rad/s": (30.0 / math.pi, 1.0, 0.0),
    },
    "temperature": {
        "°C": (1.0, 1.0, 0.0),
        "℃": (1.0, 1.0, 0.0),
        "degC": (1.0, 1.0, 0.0),
        "deg C": (1.0, 1.0, 0.0),
        "C": (1.0, 1.0, 0.0),
        "K": (1.0, 1.0, -273.15),
        "°F": (5.0, 9.0, -32.0),
        "℉": (5.0, 9.0, -32.0),
        "degF": (5.0, 9.0, -32.0),
        "deg F": (5.0, 9.0, -32.0),
        "F": (5.0, 9.0, -32.0),
    },
    "time": {
        "s": (1.0, 1.0, 0.0),
        "sec": (1.0, 1.0, 0.0),
        "ms": (1.0, 1000.0, 0.0),
        "us": (1.0, 1e6, 0.0),
        "µs": (1.0, 1e6, 0.0),
        "min": (60.0, 1.0, 0.0),
        "h": (3600.0, 1.0, 0.0),
    },
    "linear_speed": {
        "mm/min": (1.0, 1.0, 0.0),
        "mm/s": (60.0, 1.0, 0.0),
        "m/min": (1000.0, 1.0, 0.0),
        "in/min": (25.4, 1.0, 0.0),
        "ipm": (25.4, 1.0, 0.0),
    },
    "length": {
        "mm": (1.0, 1.0, 0.0),
        "m": (1000.0, 1.0, 0.0),
        "µm": (1.0, 1000.0, 0.0),
        "um": (1.0, 1000.0, 0.0),
        "in": (25.4, 1.0, 0.0),
    },
    "flag": {
        "1": (1.0, 1.0, 0.0),
        "-": (1.0, 1.0, 0.0),
        "": (1.0, 1.0, 0.0),
    },
}

_FOLDED: dict[str, dict[str, str]] = {
    q: {u.casefold(): u for u in table} for q, table in _UNITS.items()
}

_HEADER_RE = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<br>[^\[\]]*)\]|\((?P<pa>[^()]*)\))$")
_PRODUCT_RE = re.compile(r"^(k?N)\s*[·⋅∙*.\- ]\s*(c?m)$")


@dataclass(frozen=True)
class Conversion:
    """How the values of one column become values in the canonical unit.

    ``canonical = (raw + offset) * scale / divisor``; identity steps are skipped.

    Attributes
    ----------
    unit
        The unit as written in the source.
    canonical
        The canonical unit of the quantity.
    scale, divisor, offset
        The affine map; ``offset`` is added before scaling (temperature only).
    """

    unit: str
    canonical: str
    scale: float = 1.0
    divisor: float = 1.0
    offset: float = 0.0

    @property
    def is_identity(self) -> bool:
        """True if values pass through unchanged (bit for bit)."""
        return self.scale == 1.0 and self.divisor == 1.0 and self.offset == 0.0

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Convert *values* (float64) to the canonical unit; returns *values* itself if the
        conversion is the identity."""
        y = values
        with np.errstate(over="ignore"):  # 1e308 kN is inf N, no warning
            if self.offset != 0.0:
                y = y + self.offset
            if self.scale != 1.0:
                y = y * self.scale
            if self.divisor != 1.0:
                y = y / self.divisor
        return y

    def describe(self) -> str:
        """``"kN -> N (x1000)"``, ``"ms -> s (/1000)"``, ``"K -> °C (-273.15)"``."""
        steps = [self.offset != 0.0, self.scale != 1.0, self.divisor != 1.0]
        sign = "+" if self.offset > 0 else "-"
        if not any(steps):
            return f"{self.unit} -> {self.canonical} (unchanged)"
        if sum(steps) == 1:
            expr = (f"{sign}{_num(abs(self.offset))}" if steps[0]
                    else f"x{_num(self.scale)}" if steps[1] else f"/{_num(self.divisor)}")
        else:
            expr = f"(x {sign} {_num(abs(self.offset))})" if steps[0] else "x"
            if steps[1]:
                expr += f" x {_num(self.scale)}"
            if steps[2]:
                expr += f" / {_num(self.divisor)}"
        return f"{self.unit} -> {self.canonical} ({expr})"


def _num(x: float) -> str:
    return str(int(x)) if x == int(x) and abs(x) < 1e15 else repr(x)


def parse_header(header: str) -> tuple[str, str | None]:
    """Split a raw header into its name and the unit written at its end.

    ``"Kraft [kN]"`` -> ``("Kraft", "kN")``; ``"force (kN)"`` -> ``("force", "kN")``;
    ``"time_s"`` -> ``("time_s", None)``. Surrounding whitespace and a UTF-8 byte-order
    mark are stripped first; the unit is stripped of whitespace.
    """
    text = header.replace("\ufeff", "").strip()
    m = _HEADER_RE.match(text)
    if m is None or not m.group("name"):
        return text, None
    unit = m.group("br") if m.group("br") is not None else m.group("pa")
    return m.group("name"), unit.strip()


def normalize_unit(unit: str) -> str:
    """Unify the spellings of one unit: micro sign, products of N and m, spaces."""
    u = unit.strip().replace("μ", "µ")
    u = re.sub(r"\s+", " ", u)
    m = _PRODUCT_RE.match(u)
    if m:
        u = f"{m.group(1)}·{m.group(2)}"
    return u


def known_units(quantity: str) -> tuple[str, ...]:
    """The unit spellings accepted for *quantity* (in table order)."""
    return tuple(_UNITS.get(quantity, {}))


def conversion(
    quantity: str,
    unit: str | None,
    *,
    column: str | None = None,
    path: str | os.PathLike[str] | None = None,
    where: str | None = None,
) -> Conversion:
    """The conversion of *unit* to the canonical unit of *quantity*.

    Parameters
    ----------
    quantity
        A :attr:`~fswlog.signals.Signal.quantity` (``"force"``, ``"torque"``, ...).
    unit
        The unit as written; ``None`` (or an empty string for anything but a flag) means
        no unit was written, which is taken as the canonical unit.
    column, path, where
        Named in the error if the unit is unknown.

    Raises
    ------
    InputError
        If the unit is not known for the quantity.
    """
    canonical = CANONICAL_UNITS[quantity]
    if unit is None or (unit.strip() == "" and quantity != "flag"):
        return Conversion(canonical, canonical)
    table = _UNITS[quantity]
    u = normalize_unit(unit)
    key = u if u in table else _FOLDED[quantity].get(u.casefold())
    if key is None:
        known = ", ".join(repr(k) if k in ("", "-") else k for k in table)
        if where is None and column is not None:
            where = f"column {column!r}"
        raise InputError(
            f"unknown {quantity.replace('_', ' ')} unit {unit!r} (known: {known})",
            path=path,
            where=where,
        )
    scale, divisor, offset = table[key]
    return Conversion(unit.strip(), canonical, scale, divisor, offset)


def convert(
    values: np.ndarray,
    quantity: str,
    unit: str | None,
    *,
    column: str | None = None,
    path: str | os.PathLike[str] | None = None,
) -> tuple[np.ndarray, Conversion]:
    """Convert float64 *values* in *unit* to the canonical unit of *quantity*.

    Returns the converted values (the input array itself for a no-op conversion) and the
    :class:`Conversion` applied.
    """
    conv = conversion(quantity, unit, column=column, path=path)
    return conv.apply(np.asarray(values, dtype=np.float64)), conv


__all__ = [
    "CANONICAL_UNITS",
    "Conversion",
    "parse_header",
    "normalize_unit",
    "known_units",
    "conversion",
    "convert",
]
