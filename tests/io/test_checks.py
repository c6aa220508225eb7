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


def _warnings_of(fn) -> list[str]:
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn()
    return out, [str(w.message) for w in caught if issubclass(w.category, FswlogWarning)]


@pytest.mark.parametrize("seed", range(6))
def test_stream_checks_batch_by_batch_warn_as_the_whole_columns(seed):
    """StreamChecks over random batch splits gives warn_implausible's warnings."""
    import numpy as np

    from fswlog.io.checks import StreamChecks, warn_implausible
    from fswlog.io.resolve import resolve_columns

    rng = np.random.default_rng(seed)
    n = 3000
    t = np.cumsum(rng.choice([0.001, 0.002], n))
    speed = rng.normal(1000, 3, n)
    force = rng.normal(8300, 20, n)
    for v in (speed, force):
        a = int(rng.integers(0, n - 500))
        v[a:a + 500] = 0.0  # at least 0.5 s
        for _ in range(rng.integers(0, 5)):
            a = int(rng.integers(0, n - 10))
            v[a:a + int(rng.integers(1, 600))] = 0.0
        v[rng.integers(0, n, 20)] = np.nan
    if seed == 5:
        speed[:] = 0.0
    temp = np.full(n, np.nan)
    step = int(rng.integers(5, 50))
    temp[::step] = 450.0
    a = int(rng.integers(0, n - 1800))
    temp[a:a + 1800] = np.nan  # at least 2.7 s
    for _ in range(rng.integers(0, 3)):
        a = int(rng.integers(0, n - 10))
        temp[a:a + int(rng.integers(1, 2000))] = np.nan
    if seed == 4:
        temp[:] = np.nan
    cols = {"time_s": t, "spindle_torque_nm": np.full(n, 110.0), "spindle_speed_rpm": speed,
            "axial_force_n": force, "temperature_c": temp}
    res = resolve_columns(list(cols), path="w.csv", mapping=None, required=())
    _, whole = _warnings_of(lambda: warn_implausible("w.csv", cols, res))
    cuts = np.sort(rng.choice(np.arange(1, n), 25, replace=False))

    def streamed():
        checks = StreamChecks("w.csv", res)
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, n], strict=True):
            checks.add({k: v[a:b] for k, v in cols.items()})
        return checks.finish()

    ok, stream = _warnings_of(streamed)
    assert ok and stream == whole
    assert len(whole) >= 2  # zero stretches and a thermocouple warning at least


def test_stream_checks_leave_a_possible_kn_force_to_the_whole_column():
    import numpy as np

    from fswlog.io.checks import StreamChecks
    from fswlog.io.resolve import resolve_columns

    cols = {"time_s": np.arange(10.0), "spindle_torque_nm": np.ones(10),
            "spindle_speed_rpm": np.full(10, 1000.0), "axial_force_n": np.full(10, 8.3)}
    res = resolve_columns(list(cols), path="w.csv", mapping=None, required=())
    checks = StreamChecks("w.csv", res)
    checks.add(cols)
    assert checks.finish() is False
