"""fswlog.io.timestamps: date-time clocks as integer nanoseconds, seconds since the start."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from fswlog.errors import InputError
from fswlog.io.timestamps import (
    datenum_clock,
    epoch_unit,
    is_time_format,
    iso_text,
    looks_like_datenum,
    looks_like_datetime,
    parse_text_clock,
    timestamp_clock,
)

START = np.datetime64("2024-03-12T08:15:03.250", "ns").astype(np.int64)


def _where(i: int) -> str:
    return f"line {i + 2}"


def _clean_seconds(ks: np.ndarray) -> np.ndarray:
    """What a clean log's text ``k/1000`` parses to."""
    return np.array([f"{k / 1000:.3f}" for k in ks]).astype(np.float64)


def test_millisecond_stamps_give_the_clean_logs_doubles():
    ks = np.arange(0, 200_000, 7, dtype=np.int64)
    stamps = [str(np.datetime64(int(START + k * 10**6), "ns"))[:23] for k in ks]
    clock = parse_text_clock(pa.array(stamps), path="x.csv", fmt=None, locate=_where)
    got = clock.seconds_since(clock.start_ns)
    assert np.array_equal(got.view(np.int64), _clean_seconds(ks).view(np.int64))
    # k * 0.001 is not always that double: the clock must not compute it so
    assert not np.array_equal(ks * 0.001, _clean_seconds(ks))


@pytest.mark.parametrize(("cells", "fmt", "name"), [
    (["2024-03-12T08:15:03.250", "2024-03-12T08:15:03.251"], None, "iso8601"),
    (["2024-03-12 08:15:03,250", "2024-03-12 08:15:03,251"], None, "iso8601"),
    (["12.03.2024 08:15:03.250", "12.03.2024 08:15:03.251"], None, "%d.%m.%Y %H:%M:%S"),
    (["1710231303250", "1710231303251"], None, "epoch_ms"),
    (["1710231303250000", "1710231303251000"], None, "epoch_us"),
    (["1710231303250000000", "1710231303251000000"], None, "epoch_ns"),
    (["1710231303.250", "1710231303.251"], "epoch_s", "epoch_s"),
    (["12/03/2024 08:15:03.250000", "12/03/2024 08:15:03.251000"], "%d/%m/%Y %H:%M:%S.%f",
     "%d/%m/%Y %H:%M:%S.%f"),
])
def test_forms(cells, fmt, name):
    clock = parse_text_clock(pa.array(cells), path="x.csv", fmt=fmt, locate=_where)
    assert clock.format == name
    assert clock.start_ns == START
    assert clock.seconds_since(clock.start_ns).tolist() == [0.0, 0.001]
    assert clock.start_iso() == "2024-03-12T08:15:03.25"


def test_bad_cell_names_its_line():
    with pytest.raises(InputError, match=r"x\.csv: line 3: time '12:00' is not a date-time"):
        parse_text_clock(pa.array(["2024-03-12T08:15:03", "12:00"]), path="x.csv", fmt=None,
                         locate=_where)


def test_empty_cells_are_not_present():
    clock = parse_text_clock(pa.array(["2024-03-12T08:15:03", None]), path="x.csv",
                             fmt=None, locate=_where)
    assert clock.present.tolist() == [True, False]
    assert np.isnan(clock.seconds_since(clock.start_ns)[1])


def test_datenum_rounds_to_milliseconds():
    ks = np.arange(0, 5000, dtype=np.int64)
    days = 719529.0 + (START + ks * 10**6) / 1e9 / 86400.0
    assert looks_like_datenum(days)
    clock = datenum_clock(days)
    got = clock.seconds_since(clock.start_ns)
    assert np.array_equal(got, _clean_seconds(ks))
    assert not looks_like_datenum(ks / 1000.0)


def test_arrow_timestamps():
    arr = pa.array(np.array([START, START + 10**6], dtype="datetime64[ns]").astype(
        "datetime64[us]"))
    clock = timestamp_clock(arr)
    assert clock.format == "timestamp[us]" and clock.start_ns == START


def test_helpers():
    assert epoch_unit(1710231303) == "epoch_s" and epoch_unit(1710231303250) == "epoch_ms"
    assert is_time_format("iso8601") and is_time_format("%H:%M") and not is_time_format("kN")
    assert looks_like_datetime("2024-03-12 08:15:03,250") and looks_like_datetime("1710231303")
    assert not looks_like_datetime("0.001") and not looks_like_datetime("2024-03-12;1")
    assert iso_text(int(START)) == "2024-03-12T08:15:03.25"
