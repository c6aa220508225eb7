"""fswlog.sweep: every value equals report rmspe with the same --set alone."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fswlog import params, simulate, sweep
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
    exp = params.with_overrides(simulate.paper_experiment(11),
                                ["plant.weld_s=30.0", "plant.plunge_s=3.0", "plant.dwell_s=2.0"])
    csv, _ = simulate.write_raw(simulate.simulate(exp), tmp_path, stem="exp11")
    res = sweep.sweep([str(csv)], ["controller.omega_c_rad_s=1.5,3.0"], kind="control", jobs=1)
    assert [r.method for r in res.rows] == ["simulated with the plant"] * 2
    assert all(r.error is None for r in res.rows)
    a, b = res.rows
    # the controller is on for long enough to be scored (30 s weld, switched on at 15 s)
    assert np.isfinite(a.deviation_T_mean_k) and np.isfinite(b.deviation_T_mean_k)
    assert a.deviation_T_mean_k != b.deviation_T_mean_k
    # the default ω_c re-simulated is the logged weld itself
    again = simulate.simulate(params.with_overrides(exp, ["controller.omega_c_rad_s=3.0"]))
    assert np.array_equal(again.columns["spindle_speed_set_rpm"],
                          simulate.simulate(exp).columns["spindle_speed_set_rpm"])


def test_controller_sweep_of_a_measured_closed_loop_weld_is_a_shadow_replay(tmp_path):
    """A closed-loop log without its [plant] section cannot be simulated again: the
    controller is replayed in shadow mode and scored by T̂ − T_set and its n_set."""
    exp = params.with_overrides(simulate.paper_experiment(11),
                                ["plant.weld_s=30.0", "plant.plunge_s=3.0", "plant.dwell_s=2.0"])
    csv, toml = simulate.write_raw(simulate.simulate(exp), tmp_path, stem="exp11")
    Path(toml).write_text(params.to_toml(dataclasses.replace(params.load(toml), plant={})))
    assert "[plant]" not in Path(toml).read_text()
    grid = ["controller.omega_c_rad_s=1.5,3.0"]
    res = sweep.sweep([str(csv)], grid, kind="control", jobs=1)
    assert [r.method for r in res.rows] == ["shadow replay: not applied"] * 2
    assert all(r.error is None for r in res.rows)
    a, b = res.rows
    assert a.n_set_steady_rpm != b.n_set_steady_rpm
    for row in res.rows:
        r = report_file(str(csv), ReportOptions(kind="control", mode="shadow",
                                                overrides=sweep.assignments(row.overrides)))
        assert (r.control_info.mode, r.control_info.controller_applied) == ("shadow", False)
        assert (r.control_info.n_set_source, r.control_info.T_hat_source) == ("replay",
                                                                              "replay")
        assert any("closed-loop log" in n for n in r.notes)
        assert row.deviation_T_hat_mean_k == r.control_T_hat.deviation_controlled_mean_k
        assert row.n_set_steady_rpm == r.control.n_set_steady_rpm
    assert res.summaries[0].mean_rmspe_percent == abs(a.deviation_T_hat_mean_k)
    table = sweep.format_sweep(res, "table", kind="control")
    assert "| shadow replay: not applied |" in table and "T̂ − T_set mean [K]" in table
    # the rmspe kind replays the logged inputs: the controller does not enter T̂
    assert [r.method for r in sweep.sweep([str(csv)], grid, jobs=1).rows] == ["replay"] * 2
