"""fswlog.io.mapping: MAP.toml loading, validation, and its use by read_table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fswlog.errors import InputError, ParameterError
from fswlog.io import read_table
from fswlog.io.mapping import Mapping, load_mapping, mapping_from_dict

RAW = Path(__file__).resolve().parent.parent / "data" / "raw"


def write(tmp_path: Path, text: str, name: str = "MAP.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_load_fixture_map():
    m = load_mapping(RAW / "foreign_de.map.toml")
    assert m.columns == {
        "time_s": "Zeit [s]",
        "spindle_torque_nm": "Drehmoment [Nm]",
        "spindle_speed_rpm": "Drehzahl [1/min]",
        "spindle_speed_set_rpm": "Drehzahl Soll",
        "axial_force_n": "Kraft [kN]",
        "temperature_c": "Temperatur [°C]",
        "controller_active": "Regler aktiv [-]",
    }
    assert m.units == {}
    assert (m.delimiter, m.decimal) == (";", ",")
    assert m.path == str(RAW / "foreign_de.map.toml")


def test_units_and_tab_delimiter(tmp_path):
    p = write(tmp_path, '[columns]\naxial_force_n = " Kraft "\n[units]\naxial_force_n = "kN"\n'
                        '[csv]\ndelimiter = "\\t"\n')
    m = load_mapping(p)
    assert m.columns == {"axial_force_n": "Kraft"}  # stripped
    assert m.units == {"axial_force_n": "kN"}
    assert m.delimiter == "\t" and m.decimal is None
    assert load_mapping(write(tmp_path, '[csv]\ndelimiter = "tab"\n', "t.toml")).delimiter == "\t"


@pytest.mark.parametrize(
    ("text", "where", "match"),
    [
        ('[columns]\naxial_force = "Kraft"\n', r"\[columns\] axial_force",
         r"unknown canonical signal \(did you mean 'axial_force_n'\?\)"),
        ('[colums]\ntime_s = "t"\n', r"\[colums\]",
         r"unknown section \(did you mean 'columns'\?\)"),
        ('time_s = "t"\n', r"\[time_s\]", r"unknown section"),
        ('[columns]\ntime_s = 3\n', r"\[columns\] time_s", r"must be the source header"),
        ('[columns]\ntime_s = ""\n', r"\[columns\] time_s", r"must be the source header"),
        ('[columns]\ntime_s = "t"\naxial_force_n = "t"\n', r"\[columns\] axial_force_n",
         r"source header 't' is already mapped to time_s"),
        ('[units]\naxial_force_n = "kNm"\n', r"\[units\] axial_force_n",
         r"unknown force unit 'kNm' .*axial_force_n is a force \[N\]"),
        ('[units]\nforce = "kN"\n', r"\[units\] force", r"unknown canonical signal"),
        ('[units]\naxial_force_n = 1000\n', r"\[units\] axial_force_n", r"must be a unit string"),
        ('[csv]\nseparator = ";"\n', r"\[csv\] separator", r"unknown key"),
        ('[csv]\ndelimiter = ":"\n', r"\[csv\] delimiter", r"delimiter must be one of"),
        ('[csv]\ndecimal = ";"\n', r"\[csv\] decimal", r"decimal must be '\.' or ','"),
        ('[csv]\ndelimiter = ","\ndecimal = ","\n', r"\[csv\]",
         r"delimiter and decimal are both ','"),
        ('columns = "x"\n', r"columns", r"must be a table \[columns\]"),
    ],
)
def test_bad_map_file_names_file_and_key(tmp_path, text, where, match):
    p = write(tmp_path, text)
    with pytest.raises(ParameterError, match=match) as info:
        load_mapping(p)
    assert str(info.value).startswith(str(p) + ": ")
    assert info.value.where is not None
    assert __import__("re").fullmatch(where, info.value.where)


def test_invalid_toml(tmp_path):
    p = write(tmp_path, "[columns\ntime_s = 't'\n")
    with pytest.raises(ParameterError, match="invalid TOML"):
        load_mapping(p)


def test_map_file_missing_directory_not_utf8(tmp_path):
    with pytest.raises(ParameterError, match="MAP file does not exist"):
        load_mapping(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="is a directory"):
        load_mapping(tmp_path)
    p = tmp_path / "latin1.toml"
    p.write_bytes('[columns]\ntemperature_c = "T [°C]"\n'.encode("latin-1"))
    with pytest.raises(ParameterError, match=r"not UTF-8 text \(byte \d+\)"):
        load_mapping(p)


def test_mapping_from_dict_without_file():
    m = mapping_from_dict({"columns": {"time_s": "t"}})
    assert m == Mapping(columns={"time_s": "t"})


# --- the mapping at read time -------------------------------------------------------------------


CSV = "t [ms],M [Nm],n [rpm],Kraft\n0,-20,1000,8.3\n10,-21,1000,8.4\n20,-22,1000,8.5\n"
MAP = ('[columns]\ntime_s = "t [ms]"\nspindle_torque_nm = "M"\nspindle_speed_rpm = "n [rpm]"\n'
       'axial_force_n = "Kraft"\n')


def test_mapping_converts_header_units_and_unit_override(tmp_path):
    data = write(tmp_path, CSV, "log.csv")
    m = write(tmp_path, MAP + '[units]\naxial_force_n = "kN"\n')
    t = read_table(data, mapping=m)  # a path is loaded
    assert t.columns["time_s"].tolist() == [0.0, 0.01, 0.02]
    assert t.columns["spindle_torque_nm"].tolist() == [20.0, 21.0, 22.0]
    assert t.columns["axial_force_n"].tolist() == [8.3 * 1000, 8.4 * 1000, 8.5 * 1000]
    assert t.columns["axial_force_n"][0] == 8300.0
    assert t.units == {"time_s": "ms", "spindle_torque_nm": "Nm", "spindle_speed_rpm": "rpm",
                       "axial_force_n": "kN"}
    assert "time_s: ms -> s (/1000)" in t.notes
    assert "axial_force_n: kN -> N (x1000)" in t.notes


def test_units_override_a_header_unit_with_a_note(tmp_path):
    data = write(tmp_path, "time_s,T [°C]\n0,500\n1,510\n", "log.csv")
    m = Mapping(columns={"temperature_c": "T [°C]"}, units={"temperature_c": "K"}, path="M.toml")
    t = read_table(data, mapping=m, required=())
    assert t.columns["temperature_c"].tolist() == [500 - 273.15, 510 - 273.15]
    assert any("unit 'K' from the MAP file overrides '°C'" in n for n in t.notes)


def test_source_header_not_in_file_names_map_and_key(tmp_path):
    data = write(tmp_path, CSV, "log.csv")
    m = write(tmp_path, MAP.replace('"Kraft"', '"Kraft [N]"'))
    with pytest.raises(InputError, match=r"source header 'Kraft \[N\]' is not a column of "
                                         r".*log\.csv; columns found: 't \[ms\]', 'M \[Nm\]'"):
        read_table(data, mapping=m)
    with pytest.raises(InputError) as info:
        read_table(data, mapping=m)
    assert info.value.path == str(m) and info.value.where == "[columns] axial_force_n"


def test_bare_name_matching_must_be_unique(tmp_path):
    data = write(tmp_path, "time_s,n [rpm],n [1/s]\n0,1,2\n", "log.csv")
    m = Mapping(columns={"spindle_speed_rpm": "n"}, path="M.toml")
    with pytest.raises(InputError, match=r"'n' matches several columns .*'n \[rpm\]', "
                                         r"'n \[1/s\]'; write the whole header"):
        read_table(data, mapping=m, required=())


def test_mapped_and_canonical_column_for_one_signal(tmp_path):
    data = write(tmp_path, "time_s,axial_force_n,Kraft [kN]\n0,1,2\n", "log.csv")
    m = Mapping(columns={"axial_force_n": "Kraft [kN]"})
    with pytest.raises(InputError, match=r"axial_force_n is given by two columns: "
                                         r"'Kraft \[kN\]' \(mapped in \[columns\]\) and "
                                         r"'axial_force_n'"):
        read_table(data, mapping=m, required=())


def test_map_csv_section_used_and_kwargs_win(tmp_path):
    data = write(tmp_path, "time_s;axial_force_n\n0,5;8300\n1,5;8301\n", "log.csv")
    m = Mapping(delimiter=";", decimal=",")
    t = read_table(data, mapping=m, required=())
    assert t.columns["time_s"].tolist() == [0.5, 1.5]
    with pytest.raises(InputError, match=r"line 2, column 'time_s': text '0,5' in a number"):
        read_table(data, mapping=m, decimal=".", required=())


def test_unknown_unit_in_mapped_header_suggests_map_units(tmp_path):
    data = write(tmp_path, "time_s,Position (Ist)\n0,1\n", "log.csv")
    m = Mapping(columns={"tool_position_mm": "Position (Ist)"})
    with pytest.raises(InputError, match=r"column 'Position \(Ist\)': unknown length unit 'Ist'"
                                         r" .* for tool_position_mm; set \[units\] "
                                         r"tool_position_mm in a MAP file"):
        read_table(data, mapping=m, required=())
    m2 = Mapping(columns=m.columns, units={"tool_position_mm": "mm"})
    t = read_table(data, mapping=m2, required=())
    assert np.array_equal(t.columns["tool_position_mm"], [1.0])


# --- issue #12: lists of headers, time formats, [csv] encoding/header_line, [files] ----------

def test_list_of_alternative_headers(tmp_path):
    m = mapping_from_dict({"columns": {"time_s": ["Zeit", "Zeitstempel"], "axial_force_n": "F"}})
    assert m.sources("time_s") == ("Zeit", "Zeitstempel") and m.sources("axial_force_n") == ("F",)
    p = tmp_path / "w.csv"
    p.write_text("Zeitstempel,F\n0.0,8300\n0.5,8300\n", encoding="utf-8")
    t = read_table(p, mapping=m, required=("axial_force_n",))
    assert t.sources["time_s"] == "Zeitstempel"


def test_missing_optional_mapped_header_is_a_note_required_an_error(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("t,F\n0.0,8300\n0.5,8300\n", encoding="utf-8")
    m = mapping_from_dict({"columns": {"time_s": "t", "temperature_c": ["T", "TC1"]}},
                          path="M.toml")
    t = read_table(p, mapping=m, required=())
    assert "temperature_c" not in t.columns
    assert "temperature_c: mapped but not in this file" in t.notes
    with pytest.raises(InputError, match=r"M\.toml: \[columns\] temperature_c: none of the "
                                         r"source headers 'T', 'TC1' is a column of"):
        read_table(p, mapping=m, required=("temperature_c",))


@pytest.mark.parametrize(("data", "where", "msg"), [
    ({"columns": {"time_s": []}}, r"\[columns\] time_s", "or a list of them"),
    ({"columns": {"time_s": ["a", 3]}}, r"\[columns\] time_s", "or a list of them"),
    ({"csv": {"encoding": "nope"}}, r"\[csv\] encoding", "unknown text encoding 'nope'"),
    ({"csv": {"header_line": 0}}, r"\[csv\] header_line", "whole number of at least 1"),
    ({"csv": {"skip_rows": True}}, r"\[csv\] skip_rows", "whole number of at least 0"),
    ({"csv": {"skip_rows": 2, "header_line": 3}}, r"\[csv\]", "not both"),
    ({"files": {"TC.csv": {"offset": 1}}}, r"\[files\.'TC\.csv'\] offset", "unknown key"),
    ({"files": {"TC.csv": {"offset_s": "1"}}}, r"\[files\.'TC\.csv'\] offset_s", "a number"),
    ({"files": {"TC.csv": 1}}, r"\[files\.'TC\.csv'\]", "must be a table"),
])
def test_new_keys_are_checked(data, where, msg):
    with pytest.raises(ParameterError, match=rf"M\.toml: {where}: .*{msg}"):
        mapping_from_dict(data, path="M.toml")


def test_time_format_and_csv_keys():
    m = mapping_from_dict({"units": {"time_s": "epoch_ms", "axial_force_n": "kN"},
                           "csv": {"encoding": "cp1252", "skip_rows": 4},
                           "files": {"TC.csv": {"offset_s": 0.42}}})
    assert m.time_format == "epoch_ms" and m.units == {"axial_force_n": "kN"}
    assert m.encoding == "cp1252" and m.header_line == 5 and m.offsets_s == {"TC.csv": 0.42}
    pattern = "%d.%m.%Y %H:%M"
    assert mapping_from_dict({"units": {"time_s": pattern}}).time_format == pattern
    with pytest.raises(ParameterError, match=r"\[units\] time_s"):
        mapping_from_dict({"units": {"time_s": "furlongs"}})


def test_find_mapping_precedence(tmp_path):
    from fswlog.io.mapping import find_mapping

    log = tmp_path / "exp01.csv.gz"
    assert find_mapping(log) is None
    (tmp_path / "fswlog.map.toml").write_text("")
    assert find_mapping(log) == str(tmp_path / "fswlog.map.toml")
    (tmp_path / "exp01.map.toml").write_text("")
    assert find_mapping(log) == str(tmp_path / "exp01.map.toml")
