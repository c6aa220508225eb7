"""fswlog.sweep: every value equals report rmspe with the same --set alone."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import sweep
from fswlog.errors import ParameterError
from fswlog.report.compute import report_file
from fswlog.report.records import ReportOptions
from tests.helpers import short_welds


@pytest.fixture(scope="module")
def welds(tmp_path_factory):
    return short_welds(tmp_path_factory.mktemp("sweep"), (1, 5))


def test_each_value_equals_report_with_set(welds):
    res = sweep.sweep(welds, ["twin.K_i=600,1000", "twin.K_p=0.1,0.15"], jobs=2)
    assert len(res.rows) == 4 * len(welds)
    assert res.rows[0].overrides == {"twin.K_i": 600, "twin.K_p": 0.1}
    for row in res.rows:
        sets = sweep.assignments(row.overrides)
        r = report_file(row.path, ReportOptions(overrides=sets))
        assert r.error_stats.rmspe_percent == row.rmspe_percent
        assert r.error_stats.bias_k == row.bias_k
    assert len(res.summaries) == 4
    assert res.best is not None
    assert res.best.mean_rmspe_percent == min(s.mean_rmspe_percent for s in res.summaries)


def test_bad_grid_is_a_parameter_error():
    with pytest.raises(ParameterError, match="unknown key"):
        sweep.parse_grid(["twin.nope=1,2"])
    with pytest.raises(ParameterError, match="expected"):
        sweep.parse_grid(["twin.K_i"])


def test_controller_sweep_of_a_simulated_closed_loop_weld_resimulates(tmp_path):
    from fswlog import params, simulate

    exp = params.with_overrides(simulate.paper_experiment(11),
                                ["plant.weld_s=8.0", "plant.plunge_s=3.0", "plant.dwell_s=2.0"])
    csv, _ = simulate.write_raw(simulate.simulate(exp), tmp_path, stem="exp11")
    res = sweep.sweep([str(csv)], ["controller.omega_c_rad_s=1.5,3.0"], kind="control", jobs=1)
    assert [r.method for r in res.rows] == ["closed-loop simulation"] * 2
    assert all(r.error is None for r in res.rows)
    a, b = res.rows
    assert a.deviation_T_mean_k != b.deviation_T_mean_k
    # the default ω_c re-simulated is the logged weld itself
    again = simulate.simulate(params.with_overrides(exp, ["controller.omega_c_rad_s=3.0"]))
    assert np.array_equal(again.columns["spindle_speed_set_rpm"],
                          simulate.simulate(exp).columns["spindle_speed_set_rpm"])
