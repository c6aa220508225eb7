"""fswlog.io.resolve: source headers matched to canonical signals, units, required signals."""

from __future__ import annotations

import pytest

from fswlog.errors import InputError
from fswlog.io import read_table
from fswlog.io.mapping import Mapping
from tests.helpers import read_raises as raises
from tests.helpers import strict_warnings
from tests.helpers import twin_rows as rows
from tests.helpers import write_log as write

_strict = pytest.fixture(autouse=True)(strict_warnings)


def test_header_units_converted_without_mapping_for_canonical_names(tmp_path):
    text = "time_s [s],spindle_torque_nm (N·m),spindle_speed_rpm [rpm],axial_force_n [N]\n"
    t = read_table(write(tmp_path, text + rows(2)))
    assert t.units["spindle_speed_rpm"] == "rpm" and t.units["axial_force_n"] == "N"
    assert not any("->" in n for n in t.notes)


def test_canonical_header_with_contradicting_unit(tmp_path):
    text = "time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n [kN]\n" + rows(2)
    with pytest.raises(InputError, match=r"column 'axial_force_n \[kN\]': unit 'kN' "
                                         r"contradicts the unit of the canonical signal "
                                         r"axial_force_n \(N\)"):
        read_table(write(tmp_path, text))


def test_mapped_header_units(tmp_path):
    text = "Zeit [ms];M [N*m];n [1/s];F [daN];T [K]\n0;-10;10;830;773,15\n10;-11;10;830;\n"
    m = Mapping(columns={"time_s": "Zeit", "spindle_torque_nm": "M", "spindle_speed_rpm": "n",
                         "axial_force_n": "F", "temperature_c": "T"})
    t = read_table(write(tmp_path, text), mapping=m)
    assert t.columns["time_s"].tolist() == [0.0, 0.01]
    assert t.columns["spindle_torque_nm"].tolist() == [10.0, 11.0]
    assert t.columns["spindle_speed_rpm"].tolist() == [600.0, 600.0]
    assert t.columns["axial_force_n"].tolist() == [8300.0, 8300.0]
    assert t.columns["temperature_c"][0] == 773.15 - 273.15
    assert t.notes == ["delimiter ';', decimal ','", "time_s: ms -> s (/1000)",
                       "spindle_torque_nm: negative sign convention folded to magnitude "
                       "(2 of 2 values negative)",
                       "spindle_speed_rpm: 1/s -> 1/min (x60)", "axial_force_n: daN -> N (x10)",
                       "temperature_c: K -> °C (-273.15)"]


def test_unknown_unit(tmp_path):
    text = "time_s,Kraft [kN/m]\n0,1\n"
    raises(write(tmp_path, text), r"column 'Kraft \[kN/m\]': unknown force unit 'kN/m' \(known: "
                                  r"N, kN, daN, lbf\) for axial_force_n",
           mapping=Mapping(columns={"axial_force_n": "Kraft [kN/m]"}), required=())


def test_missing_required_signal(tmp_path):
    text = "time_s,Drehmoment [Nm],spindle_speed_rpm\n0,1,2\n"
    raises(write(tmp_path, text), r"log\.csv: missing required signals spindle_torque_nm, "
                                  r"axial_force_n; columns found: 'time_s', 'Drehmoment \[Nm\]', "
                                  r"'spindle_speed_rpm'; map them in a MAP\.toml \[columns\]")


def test_time_always_required(tmp_path):
    raises(write(tmp_path, "t,axial_force_n\n0,1\n"), r"missing required signal time_s;",
           required=())


def test_duplicate_header(tmp_path):
    raises(write(tmp_path, "time_s,x,x\n0,1,2\n"), r"duplicate column header 'x' \(columns 2 "
                                                   r"and 3\)", required=())


def test_signal_from_two_columns(tmp_path):
    raises(write(tmp_path, "time_s,axial_force_n,axial_force_n [N]\n0,1,2\n"),
           r"axial_force_n is given by two columns: 'axial_force_n' and 'axial_force_n \[N\]'",
           required=())
