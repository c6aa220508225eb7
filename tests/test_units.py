"""fswlog.units: header parsing and conversion to canonical units."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fswlog.errors import InputError
from fswlog.signals import LOG_SIGNALS
from fswlog.units import (
    CANONICAL_UNITS,
    conversion,
    convert,
    known_units,
    normalize_unit,
    parse_header,
)


@pytest.mark.parametrize(
    ("header", "expected"),
    [
        ("Kraft [kN]", ("Kraft", "kN")),
        ("force (kN)", ("force", "kN")),
        ("Drehzahl [1/min]", ("Drehzahl", "1/min")),
        ("Drehzahl Soll [1/min]", ("Drehzahl Soll", "1/min")),
        ("T [°C]", ("T", "°C")),
        ("  \ufeffZeit [s]  ", ("Zeit", "s")),
        ("Kraft[kN]", ("Kraft", "kN")),
        ("Kraft (Ist) [kN]", ("Kraft (Ist)", "kN")),
        ("Moment [ N·m ]", ("Moment", "N·m")),
        ("time_s", ("time_s", None)),
        ("axial_force_n [kN]", ("axial_force_n", "kN")),
        ("[kN]", ("[kN]", None)),  # no name: not a unit annotation
        ("flag []", ("flag", "")),
    ],
)
def test_parse_header(header, expected):
    assert parse_header(header) == expected


def test_canonical_units_are_the_signal_units():
    for s in LOG_SIGNALS:
        assert CANONICAL_UNITS[s.quantity] == s.unit
        assert s.unit in known_units(s.quantity) or s.unit == "N·m"


@pytest.mark.parametrize(
    ("quantity", "unit", "raw", "expected"),
    [
        ("force", "N", 8300.0, 8300.0),
        ("force", "kN", 8.3, 8300.0),
        ("force", "KN", 8.3, 8300.0),
        ("force", "daN", 830.0, 8300.0),
        ("force", "lbf", 1.0, 4.4482216152605),
        ("torque", "N·m", 25.5, 25.5),
        ("torque", "Nm", 25.5, 25.5),
        ("torque", "N*m", 25.5, 25.5),
        ("torque", "N m", 25.5, 25.5),
        ("torque", "N.m", 25.5, 25.5),
        ("torque", "kN·m", 0.0255, 25.5),
        ("torque", "kNm", 0.0255, 25.5),
        ("torque", "Ncm", 2550.0, 25.5),
        ("torque", "N cm", 150.0, 1.5),
        ("rotational_speed", "1/min", 1000.0, 1000.0),
        ("rotational_speed", "rpm", 1000.0, 1000.0),
        ("rotational_speed", "RPM", 1000.0, 1000.0),
        ("rotational_speed", "U/min", 1000.0, 1000.0),
        ("rotational_speed", "min^-1", 1000.0, 1000.0),
        ("rotational_speed", "min-1", 1000.0, 1000.0),
        ("rotational_speed", "1/s", 10.0, 600.0),
        ("rotational_speed", "Hz", 10.0, 600.0),
        ("rotational_speed", "rad/s", 2 * math.pi, 2 * math.pi * (30.0 / math.pi)),
        ("temperature", "°C", 450.0, 450.0),
        ("temperature", "degC", 450.0, 450.0),
        ("temperature", "C", 450.0, 450.0),
        ("temperature", "K", 273.15, 0.0),
        ("temperature", "K", 723.15, 723.15 - 273.15),
        ("temperature", "°F", 212.0, 100.0),
        ("temperature", "degF", 32.0, 0.0),
        ("time", "s", 1.25, 1.25),
        ("time", "ms", 12.0, 0.012),
        ("time", "us", 1500.0, 0.0015),
        ("time", "µs", 1500.0, 0.0015),
        ("time", "μs", 1500.0, 0.0015),  # Greek mu
        ("time", "min", 1.5, 90.0),
        ("time", "h", 0.5, 1800.0),
        ("linear_speed", "mm/min", 100.0, 100.0),
        ("linear_speed", "mm/s", 2.0, 120.0),
        ("linear_speed", "m/min", 0.25, 250.0),
        ("linear_speed", "in/min", 10.0, 254.0),
        ("linear_speed", "ipm", 10.0, 254.0),
        ("length", "mm", 6.0, 6.0),
        ("length", "m", 0.006, 6.0),
        ("length", "µm", 6000.0, 6.0),
        ("length", "um", 6000.0, 6.0),
        ("length", "in", 1.0, 25.4),
        ("flag", "1", 1.0, 1.0),
        ("flag", "-", 1.0, 1.0),
        ("flag", "", 0.0, 0.0),
    ],
)
def test_conversion_values_exact(quantity, unit, raw, expected):
    out, conv = convert(np.array([raw]), quantity, unit)
    assert out[0] == expected
    assert conv.canonical == CANONICAL_UNITS[quantity]


def test_exact_decimal_factors_divide():
    # 9 ms / 1000 is the double nearest 0.009; 9 * 0.001 is not.
    assert 9 * 0.001 != 0.009
    assert conversion("time", "ms").apply(np.array([9.0]))[0] == 0.009
    assert conversion("torque", "Ncm").apply(np.array([35.0]))[0] == 0.35
    ms = np.arange(100000, dtype=float)
    assert np.array_equal(conversion("time", "ms").apply(ms),
                          np.array([float(f"{k}e-3") for k in range(100000)]))


def test_no_unit_means_canonical():
    for q, canonical in CANONICAL_UNITS.items():
        conv = conversion(q, None)
        assert conv.is_identity and conv.unit == canonical


@given(arrays(np.float64, st.integers(0, 50)))
@example(np.array([-0.0, np.nan, np.inf, -np.inf, 5e-324, 1.7976931348623157e308]))
def test_identity_conversion_keeps_bits(x):
    for q, u in [("force", "N"), ("torque", "Nm"), ("rotational_speed", "rpm"),
                 ("temperature", "°C"), ("time", "s"), ("flag", "1")]:
        y = conversion(q, u).apply(x)
        assert y is x


@pytest.mark.parametrize(
    ("quantity", "unit", "text"),
    [
        ("force", "kN", "kN -> N (x1000)"),
        ("time", "ms", "ms -> s (/1000)"),
        ("temperature", "K", "K -> °C (-273.15)"),
        ("temperature", "°F", "°F -> °C ((x - 32) x 5 / 9)"),
        ("force", "N", "N -> N (unchanged)"),
    ],
)
def test_describe(quantity, unit, text):
    assert conversion(quantity, unit).describe() == text


def test_normalize_unit():
    assert normalize_unit(" N * m ") == "N·m"
    assert normalize_unit("kN m") == "kN·m"
    assert normalize_unit("μs") == "µs"


@pytest.mark.parametrize(
    ("quantity", "unit", "match"),
    [
        ("force", "kN/m", r"unknown force unit 'kN/m' \(known: N, kN, daN, lbf\)"),
        ("rotational_speed", "Upm", r"unknown rotational speed unit 'Upm'"),
        ("temperature", "Rankine", r"unknown temperature unit 'Rankine'"),
        ("force", "-", r"unknown force unit '-'"),
    ],
)
def test_unknown_unit_names_the_column(quantity, unit, match):
    with pytest.raises(InputError, match=match) as info:
        conversion(quantity, unit, column=f"X [{unit}]", path="log.csv")
    assert str(info.value).startswith(f"log.csv: column 'X [{unit}]': ")
