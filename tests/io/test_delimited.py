"""fswlog.io.delimited: the CSV reader's stages (bytes, text, header, dialect, parse) and
its errors, through read_table."""

from __future__ import annotations

import csv
import gzip
import hashlib
import importlib.util
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fswlog.errors import FswlogWarning, InputError
from fswlog.io import RawTable, read_table
from fswlog.io.delimited import sniff_decimal, sniff_delimiter
from fswlog.io.mapping import Mapping, load_mapping, mapping_from_dict
from tests.helpers import DATA, strict_warnings
from tests.helpers import TWIN_HEADER as TWIN
from tests.helpers import read_raises as raises
from tests.helpers import twin_rows as rows
from tests.helpers import write_log as write

RAW = DATA / "raw"
_strict = pytest.fixture(autouse=True)(strict_warnings)


def reference(path: Path, delimiter: str = ",", decimal: str = ".", skip: int = 0):
    """The fixture parsed independently: header and columns of cell strings."""
    with open(path, encoding="utf-8", newline="") as f:
        lines = [ln for ln in csv.reader(f, delimiter=delimiter)][skip:]
    header, body = lines[0], lines[1:]
    return header, {h: [r[i] for r in body] for i, h in enumerate(header)}


def num(cell: str, decimal: str = ".") -> float:
    return float(cell.replace(",", ".")) if decimal == "," else float(cell)


def bits(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.int64)


def test_canonical_csv_fixture():
    path = RAW / "canonical.csv"
    t = read_table(path)
    assert isinstance(t, RawTable)
    assert t.path == str(path) and t.source_format == "csv" and t.n_rows == 20
    header, ref = reference(path, skip=2)
    canon = [h for h in header if h not in ("operator_note", "coolant_l_min")]
    assert list(t.columns) == canon and list(t.present) == canon
    for name in canon:
        cells = ref[name]
        present = np.array([c != "" for c in cells])
        expected = np.array([num(c) if c else np.nan for c in cells])
        expected[~np.isfinite(expected)] = np.nan
        assert np.array_equal(t.present[name], present), name
        assert np.array_equal(bits(t.columns[name]), bits(expected)), name
        assert t.columns[name].dtype == np.float64 and t.present[name].dtype == bool
    # literal nan (row 4) and inf (row 8) are present but not finite; odd rows are empty
    temp, pres = t.columns["temperature_c"], t.present["temperature_c"]
    assert pres[4] and pres[8] and np.isnan(temp[4]) and np.isnan(temp[8])
    assert not pres[1] and np.isnan(temp[1])
    assert t.units == {"time_s": "s", "spindle_torque_nm": "N·m", "spindle_speed_rpm": "1/min",
                       "spindle_speed_set_rpm": "1/min", "axial_force_n": "N",
                       "temperature_c": "°C", "controller_active": "1"}
    assert t.notes == ["comment: # fswlog canonical CSV fixture", "comment: # 100 Hz, 20 rows"]
    assert t.extra["operator_note"].dtype == object
    assert t.extra["operator_note"][:2].tolist() == ["start", ""]
    assert t.extra["operator_note"][10] == "step n_set"
    coolant = t.extra["coolant_l_min"]
    assert coolant.dtype == np.float64 and np.isnan(coolant[3])
    assert coolant[0] == float(ref["coolant_l_min"][0])


def test_gzip_fixture_equals_plain():
    a = read_table(RAW / "canonical.csv")
    b = read_table(RAW / "canonical.csv.gz")
    assert b.notes[0] == "gzip-compressed: decompressed" and b.notes[1:] == a.notes
    for name in a.columns:
        assert np.array_equal(bits(a.columns[name]), bits(b.columns[name]))
        assert np.array_equal(a.present[name], b.present[name])


def check_foreign(t: RawTable):
    path = RAW / "foreign_de.csv"
    _, ref = reference(path, delimiter=";", skip=2)
    assert t.n_rows == 200 and t.source_format == "csv"
    de = [num(c, ",") for c in ref["Zeit [s]"]]
    assert t.columns["time_s"].tolist() == de
    assert t.columns["time_s"][-1] == 1.99
    torque = [abs(num(c, ",")) for c in ref["Drehmoment [Nm]"]]
    assert t.columns["spindle_torque_nm"].tolist() == torque
    assert t.columns["spindle_torque_nm"][0] == 25.0 and t.columns["spindle_torque_nm"][36] == 25.36
    force = [num(c, ",") * 1000 for c in ref["Kraft [kN]"]]
    assert t.columns["axial_force_n"].tolist() == force
    assert t.columns["axial_force_n"][:7].tolist() == [8300.0, 8301.0, 8302.0, 8303.0, 8304.0,
                                                      8305.0, 8306.0]
    assert t.columns["spindle_speed_rpm"][104:106].tolist() == [1000.0, 990.0]
    assert t.columns["spindle_speed_set_rpm"][99:101].tolist() == [1000.0, 990.0]
    temp, pres = t.columns["temperature_c"], t.present["temperature_c"]
    assert pres.sum() == 20 and np.array_equal(np.flatnonzero(pres), np.arange(0, 200, 10))
    assert temp[0] == 450.0 and temp[10] == 450.5 and temp[190] == 459.5
    assert np.isnan(temp[~pres]).all()
    assert t.columns["controller_active"].tolist() == [0.0] * 100 + [1.0] * 100
    for name in t.columns:
        if name != "temperature_c":
            assert t.present[name].all(), name
    assert t.units == {"time_s": "s", "spindle_torque_nm": "Nm", "spindle_speed_rpm": "1/min",
                       "spindle_speed_set_rpm": "1/min", "axial_force_n": "kN",
                       "temperature_c": "°C", "controller_active": "-"}
    assert t.extra["Vorschub [mm/min]"].dtype == np.float64
    assert (t.extra["Vorschub [mm/min]"] == 100.0).all()
    kommentar = t.extra["Kommentar"]
    assert kommentar.dtype == object and kommentar[0] == "Start"
    assert kommentar[100] == "Drehzahlsprung" and kommentar[1] == ""
    assert t.notes[:2] == ["comment: # Export: Schweißroboter KUKA KR 500-2 MT",
                           "comment: # Versuch 11; EN AW-6082-T6"]
    assert "delimiter ';', decimal ','" in t.notes
    assert "axial_force_n: kN -> N (x1000)" in t.notes
    assert ("spindle_torque_nm: negative sign convention folded to magnitude "
            "(200 of 200 values negative)") in t.notes


def test_foreign_de_through_map_file():
    check_foreign(read_table(RAW / "foreign_de.csv", mapping=RAW / "foreign_de.map.toml"))


def test_foreign_de_dialect_detected_without_csv_section():
    m = load_mapping(RAW / "foreign_de.map.toml")
    bare = Mapping(columns=m.columns)
    check_foreign(read_table(RAW / "foreign_de.csv", mapping=bare))
    check_foreign(read_table(RAW / "foreign_de.csv", mapping=bare, delimiter=";", decimal=","))


def test_inputs_are_never_modified(tmp_path):
    files = [RAW / n for n in ("canonical.csv", "canonical.csv.gz", "foreign_de.csv",
                               "foreign_de.map.toml")]
    before = [(hashlib.sha256(p.read_bytes()).hexdigest(), os.stat(p).st_mtime_ns) for p in files]
    read_table(files[0])
    read_table(files[1])
    read_table(files[2], mapping=files[3])
    after = [(hashlib.sha256(p.read_bytes()).hexdigest(), os.stat(p).st_mtime_ns) for p in files]
    assert before == after


def test_text_fixtures_match_their_generator(tmp_path):
    spec = importlib.util.spec_from_file_location("make_fixtures", RAW / "make_fixtures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.write_text_fixtures(tmp_path)
    for name in ("canonical.csv", "canonical.csv.gz", "foreign_de.csv", "foreign_de.map.toml"):
        assert (tmp_path / name).read_bytes() == (RAW / name).read_bytes(), name


finite = st.floats(allow_nan=False, allow_infinity=False)


anyfloat = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def tables(draw):
    n = draw(st.integers(1, 30))
    times = sorted(draw(st.sets(finite, min_size=n, max_size=n)))  # 0.0 == -0.0: one of them
    mags = [draw(st.floats(min_value=0.0, allow_nan=False, allow_infinity=False))
            for _ in range(3 * n)]
    temps = [draw(anyfloat) for _ in range(n)]
    return times, mags, temps


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(tables())
@example(([0.0, 0.1, 0.30000000000000004, 1e300], [5e-324, 2.2250738585072014e-308,
          1.7976931348623157e308, 0.1] * 3, [-0.0, 5e-324, -1e-320, float("nan")]))
@example(([0.0, 1.0], [0.0] * 4 + [9.247154453861564e305, 1.7884459804084542e308],
          [0.0, 0.0]))  # the median of the forces once overflowed with a RuntimeWarning
def test_repr_round_trip_is_bit_identical(tmp_path, data):
    times, mags, temps = data
    n = len(times)
    lines = [TWIN + ",temperature_c"]
    for k in range(n):
        lines.append(",".join([repr(times[k]), repr(mags[k]), repr(mags[n + k]),
                               repr(mags[2 * n + k]), repr(temps[k])]))
    path = write(tmp_path, "\n".join(lines) + "\n", "rt.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)  # random forces look like kN
        warnings.simplefilter("error", RuntimeWarning)
        t = read_table(path)
    assert np.array_equal(bits(t.columns["time_s"]), bits(times))
    assert np.array_equal(bits(t.columns["spindle_torque_nm"]), bits(mags[:n]))
    assert np.array_equal(bits(t.columns["spindle_speed_rpm"]), bits(mags[n:2 * n]))
    assert np.array_equal(bits(t.columns["axial_force_n"]), bits(mags[2 * n:]))
    temps_a = np.array(temps)
    fin = np.isfinite(temps_a)
    assert np.array_equal(bits(t.columns["temperature_c"][fin]), bits(temps_a[fin]))
    assert np.isnan(t.columns["temperature_c"][~fin]).all()
    assert t.present["temperature_c"].all()


def test_integers_parse_like_python_float(tmp_path):
    big = ["1000", "12345678901234567890", "9007199254740993", "-0", "+7", "1e22", "1E-5"]
    body = "".join(f"{k},{c},1000,8300\n" for k, c in enumerate(big))
    t = read_table(write(tmp_path, TWIN + "\n" + body), required=())
    assert np.array_equal(bits(t.columns["spindle_torque_nm"]),
                          bits([abs(float(c)) for c in big]))


@pytest.mark.parametrize("delim", [",", ";", "\t", "|"])
def test_delimiter_detected(tmp_path, delim):
    text = (TWIN + "\n" + rows()).replace(",", delim)
    t = read_table(write(tmp_path, text))
    assert t.columns["spindle_torque_nm"].tolist() == [20.0, 21.0, 22.0, 23.0, 24.0]
    assert (f"delimiter {delim!r}, decimal '.'" in t.notes) == (delim != ",")


def test_tab_delimiter_aliases(tmp_path):
    p = write(tmp_path, (TWIN + "\n" + rows()).replace(",", "\t"))
    for alias in ("\t", "tab", "TAB", "\\t"):
        assert read_table(p, delimiter=alias).n_rows == 5


def test_sniffers():
    assert sniff_delimiter("a;b;c", ["1,5;2;3"]) == ";"
    assert sniff_delimiter("a,b", ["1;2"]) == ","
    assert sniff_delimiter("single", ["1"]) == ","
    assert sniff_decimal(";", ["1,5;2"]) == ","
    assert sniff_decimal(";", ["1,5;2.5"]) == "."
    assert sniff_decimal(",", ["1,5"]) == "."
    assert sniff_decimal("\t", ["0\t1000"]) == "."


def test_bom_whitespace_quotes_crlf_blank_lines(tmp_path):
    text = ("\ufeff# c1\r\n\r\n \"time_s\" , spindle_torque_nm ,spindle_speed_rpm,axial_force_n\r\n"
            "0, 20 ,1000,8300\r\n\r\n0.01,\"21\",1000,8300\r\n")
    t = read_table(write(tmp_path, text))
    assert t.columns["spindle_torque_nm"].tolist() == [20.0, 21.0]
    assert t.notes == ["comment: # c1"]


def test_trailing_delimiter_column_ignored(tmp_path):
    text = TWIN + ",\n" + "".join(r.rstrip("\n") + ",\n" for r in rows(3).splitlines(True))
    t = read_table(write(tmp_path, text))
    assert t.n_rows == 3 and t.extra == {}
    assert "column 5 has no header and no values: ignored" in t.notes


def test_empty_gzip(tmp_path):
    raises(write(tmp_path, gzip.compress(b""), "log.csv.gz"), r"is empty \(gzip holding 0 bytes\)")


def test_corrupt_gzip(tmp_path):
    raises(write(tmp_path, gzip.compress(b"time_s\n0\n" * 100)[:30], "log.csv.gz"),
           r"corrupt gzip data")
    raises(write(tmp_path, TWIN + "\n" + rows(), "plain.csv.gz"), r"is named \.gz but is not gzip")


def test_nul_bytes(tmp_path):
    raises(write(tmp_path, (TWIN + "\n" + rows(3)).encode() + b"1,\x00\x00,3,4\n"),
           r"log\.csv: line 5: binary data, not a text CSV: NUL byte at byte offset")


def test_invalid_utf8_is_read_as_cp1252_with_a_note(tmp_path):
    # issue #12: a German Windows tool's export (cp1252) is read, not refused
    text = (TWIN + ",T [°C]\n" + "0.0,20,1000,8300,25.5\n").encode("cp1252")
    t = read_table(write(tmp_path, text))
    assert t.extra["T [°C]"][0] == 25.5
    assert any("read as cp1252" in n and "line 1" in n for n in t.notes)


def test_neither_utf8_nor_cp1252(tmp_path):
    text = "time_s,T [°C]\n0,1\n".encode("latin-1") + b"\x81\n"
    raises(write(tmp_path, text),
           r"line 3: neither UTF-8 nor cp1252 text \(binary data\?\): invalid byte 0x81 at "
           r"byte offset 18")


def test_forced_encoding(tmp_path):
    text = (TWIN + ",T [°C]\n" + "0.0,20,1000,8300,25.5\n").encode("latin-1")
    t = read_table(write(tmp_path, text), encoding="latin-1")
    assert "T [°C]" in t.extra
    assert "text encoding latin-1" in t.notes
    raises(write(tmp_path, text), r"unknown text encoding 'nope'", encoding="nope")
    raises(write(tmp_path, text), r"line 1: not utf-8 text: invalid byte 0xb0",
           encoding="utf-8")


def test_utf16(tmp_path):
    # Excel's "Unicode text": UTF-16 LE with a byte-order mark and TABs
    text = (TWIN + "\n" + rows()).replace(",", "\t")
    t = read_table(write(tmp_path, text.encode("utf-16")))
    clean = read_table(write(tmp_path, TWIN + "\n" + rows(), "clean.csv"))
    for name, col in clean.columns.items():
        assert np.array_equal(t.columns[name], col)
    assert "text encoding utf-16 (byte-order mark)" in t.notes


def test_broken_utf16(tmp_path):
    raises(write(tmp_path, (TWIN + "\n").encode("utf-16") + b"\x00\xd8\n\x00"),
           r"log\.csv: broken UTF-16 text: ")


def test_huge_single_line(tmp_path):
    raises(write(tmp_path, b"1," * (1 << 20)),
           r"line 1: line is longer than 1 MiB without a line break: not a CSV log")


def test_huge_data_line(tmp_path):
    raises(write(tmp_path, (TWIN + "\n").encode() + b"7" * (17 << 20) + b"\n"),
           r"line 2: line is longer than 1 MiB")


def test_text_in_number_column(tmp_path):
    text = "# comment\n" + TWIN + "\n" + rows(2) + "0.02,20,1000,abc\n"
    raises(write(tmp_path, text), r"log\.csv: line 5, column 'axial_force_n': text 'abc' in a "
                                  r"number column")


def test_text_in_number_column_hints_decimal_comma(tmp_path):
    text = "time_s;spindle_torque_nm;spindle_speed_rpm;axial_force_n\n0.5;2;3;4\n1;2;3;4,5\n"
    raises(write(tmp_path, text), r"line 3, column 'axial_force_n': text '4,5' in a number "
                                  r"column \(a decimal comma\? pass decimal=','")


def test_dot_in_decimal_comma_file(tmp_path):
    text = "time_s;axial_force_n\n0,5;2\n1,5;4.5\n"
    raises(write(tmp_path, text), r"line 3, column 'axial_force_n': text '4.5' in a number",
           required=())


def test_wrong_number_of_fields(tmp_path):
    text = TWIN + "\n" + rows(2) + "0.02,20,1000\n"
    raises(write(tmp_path, text), r"log\.csv: line 4: 3 fields but the header \(line 1\) has 4")


def test_bad_clock_line_counts_comments_blank_lines_and_quotes(tmp_path):
    text = ("# a\n# b\n\ntime_s,axial_force_n,note\n0,1,\"two\nlines\"\n\n0.01,1,x\n"
            "0.01,1,y\n")
    raises(write(tmp_path, text), r"line 9, column 'time_s': duplicate time: t = 0\.01 s here "
                                  r"after t = 0\.01 s on line 8", required=())


def test_header_only(tmp_path):
    raises(write(tmp_path, "# c\n" + TWIN + "\n"), r"no data rows after the header \(line 2\)")


def test_only_comments(tmp_path):
    raises(write(tmp_path, "# c\n\n# d\n"), r"no header line: the file holds only comments")


def test_unnamed_column_with_values(tmp_path):
    raises(write(tmp_path, "time_s,,axial_force_n\n0,,1\n1,5,1\n"),
           r"line 3: column 2 has no header but holds values", required=())


def test_delimiter_equals_decimal(tmp_path):
    raises(write(tmp_path, TWIN + "\n" + rows()), r"delimiter and decimal separator are both ','",
           decimal=",")


CSV_PIECES = st.sampled_from([
    b"time_s", b"axial_force_n", b"controller_active", b"[kN]", b",", b";", b"\t", b"\n",
    b"\r\n", b"\r", b'"', b"#", b" ", b"0", b"1", b"2", b".", b"-", b"1e5", b"nan", b"inf",
    b"x", b"\xff", b"\x00", b"\xef\xbb\xbf",
])


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(min_size=1, max_size=200),
                 st.lists(CSV_PIECES, min_size=1, max_size=60).map(b"".join)))
@example(b"time_s\n\xff")
@example(b'time_s\n"0')
@example(b"time_s\n0\n\r")
@example(b"\r\x01")  # a lone CR inside the header once leaked a csv.Error
def test_garbage_gives_input_error_or_table(tmp_path, blob):
    p = write(tmp_path, blob, "fuzz.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        try:
            t = read_table(p, required=())
        except InputError:
            return
    assert t.n_rows >= 1 and "time_s" in t.columns


# --- issue #12: metadata block before the header -----------------------------------------------

def test_metadata_block_is_detected_and_kept(tmp_path):
    text = ("Anlage:\tKUKA KR500 FSW-Zelle 2\nDatum:\t12.03.2024\nBediener:\tMüller\n\n"
            + (TWIN + "\n" + rows(5)).replace(",", "\t"))
    t = read_table(write(tmp_path, text))
    assert t.n_rows == 5 and t.detected["header_line"] == "5"
    assert t.metadata == {"Anlage": "KUKA KR500 FSW-Zelle 2", "Datum": "12.03.2024",
                          "Bediener": "Müller"}


def test_header_line_and_skip_rows_override(tmp_path):
    text = "Messung 7\n2 Kanaele\nx\n" + TWIN + "\n" + rows(3)
    for key, value in (("header_line", 4), ("skip_rows", 3)):
        m = mapping_from_dict({"csv": {key: value}})
        t = read_table(write(tmp_path, text), mapping=m)
        assert t.n_rows == 3 and t.metadata["line 3"] == "x"
    m = mapping_from_dict({"csv": {"header_line": 40}})
    raises(write(tmp_path, text), r"header_line = 40\) is past the end", mapping=m)


def test_table_start_keeps_the_first_line_of_a_plain_table():
    from fswlog.io.delimited import table_start

    assert table_start(["a,b", "1,2", "3,4", "5,6"]) == 0
    assert table_start(["time_s,x", "0,abc", "1,2", "2,3"], frozenset({"time_s"})) == 0
    assert table_start(["Logger:;TC-08", "Zeit;TC1", "0;1", "1;2", "2;3"],
                       frozenset({"Zeit"})) == 1
    assert table_start(["Anlage:\tK", "Zeit\tM\tn", "0\t1\t2", "1\t2\t3", "2\t3\t4"]) == 1


@pytest.mark.parametrize("cut, sep", [("157.", ","), ("1.5e", ","), ("1.5E-", ","),
                                      ("-", ","), ("157,", ";")])
def test_a_number_cut_short_on_the_last_line_is_a_warning_naming_the_line(tmp_path, cut,
                                                                           sep):
    """The logger crashed mid-field: the last line lacks its line break and its last field
    is a number cut after its decimal mark, exponent or sign."""
    rows = [TWIN.split(",") + ["temperature_c"], ["0", "10", "1000", "5000", "150"],
            ["0.01", "10", "1000", "5000", cut]]
    p = write(tmp_path, "\n".join(sep.join(r) for r in rows))
    with pytest.warns(FswlogWarning) as caught:
        try:
            read_table(p)
        except InputError:
            pass  # '1.5e' is not a number: an error, after the warning
    msgs = "\n".join(str(w.message) for w in caught)
    assert (f"{p}: line 3: the last line ends without a line break in {cut!r}, a number "
            "cut short: the file is probably truncated") in msgs, msgs


@pytest.mark.parametrize("last", ["157.5", "157.\n", "157"])
def test_a_complete_last_line_is_not_called_cut(tmp_path, last):
    read_table(write(tmp_path, TWIN + ",temperature_c\n0,10,1000,5000,150\n"
                     "0.01,10,1000,5000," + last))  # strict: no warning
