"""fswlog.io.checks: the clock and flag checks and the plausibility warnings."""

from __future__ import annotations

import pytest

from fswlog.errors import FswlogWarning
from fswlog.io import read_table
from fswlog.io.mapping import Mapping
from tests.helpers import TWIN_HEADER as TWIN
from tests.helpers import read_raises as raises
from tests.helpers import strict_warnings
from tests.helpers import write_log as write

_strict = pytest.fixture(autouse=True)(strict_warnings)


def test_force_in_kn_labelled_n_warns(tmp_path):
    text = TWIN + "\n" + "".join(f"{k / 100},20,1000,8.3\n" for k in range(10))
    with pytest.warns(FswlogWarning, match=r"column 'axial_force_n': axial_force_n is labelled "
                                           r"N but its median non-zero magnitude is 8.3 N: "
                                           r"looks like kN"):
        t = read_table(write(tmp_path, text))
    assert t.columns["axial_force_n"][0] == 8.3


def test_standing_spindle_warns_with_time_range(tmp_path):
    text = TWIN + "\n" + "".join(f"{k / 100},20,0,8300\n" for k in range(100))
    with pytest.warns(FswlogWarning, match=r"spindle_speed_rpm is 0 in every row "
                                           r"\(t = 0 s to 0.99 s\): the spindle is standing"):
        read_table(write(tmp_path, text))


def test_lifted_tool_warns_with_time_range(tmp_path):
    force = ["0"] * 30 + ["8300"] * 40 + ["0"] * 130
    text = TWIN + "\n" + "".join(f"{k / 100},20,1000,{f}\n" for k, f in enumerate(force))
    with pytest.warns(FswlogWarning, match=r"t = 0.7 s to 1.99 s, column 'axial_force_n': "
                                           r"axial_force_n is 0 over t = 0.7 s to 1.99 s: tool "
                                           r"lifted\?") as rec:
        t = read_table(write(tmp_path, text))
    assert len(rec) == 1 and t.n_rows == 200  # the 0.29 s stretch at the start is too short


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("0,1\n0.01,1\n0.01,1\n", r"line 4, column 'time_s': duplicate time: t = 0\.01 s here "
                                  r"after t = 0\.01 s on line 3; time_s must be strictly "
                                  r"increasing"),
        ("0,1\n0.02,1\n0.01,1\n", r"line 4, column 'time_s': time goes backwards: t = 0\.01 s "
                                  r"here after t = 0\.02 s on line 3"),
        ("0,1\n,1\n", r"line 3, column 'time_s': time_s is empty: every row needs a time"),
        ("0,1\nnan,1\n", r"line 3, column 'time_s': time_s is not a finite number \(nan\)"),
        ("0,1\ninf,1\n", r"line 3, column 'time_s': time_s is not a finite number \(inf\)"),
    ],
)
def test_bad_clock(tmp_path, body, match):
    raises(write(tmp_path, "time_s,axial_force_n\n" + body), match, required=())


def test_bad_clock_in_milliseconds_reports_seconds(tmp_path):
    text = "Zeit [ms],axial_force_n\n0,1\n20,1\n10,1\n"
    raises(write(tmp_path, text), r"line 4, column 'Zeit \[ms\]': time goes backwards: "
                                  r"t = 0\.01 s here after t = 0\.02 s on line 3",
           mapping=Mapping(columns={"time_s": "Zeit [ms]"}), required=())


def test_controller_active_must_be_flag(tmp_path):
    text = "time_s,controller_active\n0,0\n1,1\n2,\n3,2\n"
    raises(write(tmp_path, text), r"line 5, column 'controller_active': controller_active must "
                                  r"be 0 or 1, not 2\.0", required=())
