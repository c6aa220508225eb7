"""fswlog.calibrate: the torque correction, its leave-one-out, the spindle fit."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import calibrate, params, simulate
from fswlog import plant as pl
from fswlog.report.compute import report_file
from fswlog.report.records import ReportOptions
from tests.helpers import short_welds


@pytest.fixture(scope="module")
def smooth_welds(tmp_path_factory):
    return short_welds(tmp_path_factory.mktemp("smooth"), (1, 2, 3, 9))


def test_cross_validation_is_what_report_gives_with_the_others_calibration(smooth_welds,
                                                                           tmp_path):
    fit = calibrate.fit_correction(smooth_welds, model="linear", cross_validate=True)
    for i, row in enumerate(fit.rows):
        others = smooth_welds[:i] + smooth_welds[i + 1:]
        alone = calibrate.fit_correction(others, model="linear")
        cal = tmp_path / f"loo{i}.toml"
        calibrate.write_fragment(calibrate.correction_fragment(alone), str(cal))
        r = report_file(smooth_welds[i],
                        ReportOptions(overrides=params.calibration_assignments(cal)))
        assert r.error_stats.rmspe_percent == row.rmspe_held_out_percent
        assert r.error_stats.bias_k == row.bias_held_out_k


def test_smooth_plant_error_is_removed_on_held_out_welds(smooth_welds):
    fit = calibrate.fit_correction(smooth_welds, model="linear", cross_validate=True)
    for row in fit.rows:
        assert 10.0 < abs(row.bias_before_k) < 30.0
        if row.inside_range:
            assert abs(row.bias_held_out_k) <= 5.0
            assert row.generalises


def test_table_plant_exp9_does_not_generalise(tmp_path):
    """The shipped mismatch changes sign with F_z (exp. 1, 9, 10): a model smooth in F_z
    cannot predict exp. 9 from the others, and the fit says so."""
    paths = short_welds(tmp_path, (1, 9, 10), mismatch="table")
    fit = calibrate.fit_correction(paths, model="linear", cross_validate=True)
    row9 = fit.rows[1]
    assert not row9.generalises
    assert any("does not generalise" in n and row9.id in n for n in fit.notes)


def test_fragment_round_trips_through_metadata(smooth_welds):
    fit = calibrate.fit_correction(smooth_welds[:2], model="constant")
    exp = params.with_overrides(params.Experiment(), calibrate.calibration_sets(fit.calibration))
    assert params.from_metadata(params.to_metadata(exp)) == exp
    assert exp.calibration == fit.calibration


def test_air_run_fit_recovers_the_plants_inertia_and_idle_torque(tmp_path):
    res = simulate.air_run()
    csv, _ = simulate.write_raw(res, tmp_path)
    with pytest.warns(Warning):
        fit = calibrate.fit_spindle([str(csv)])
    p = pl.PlantParams()
    assert fit.inertia_kg_m2 == pytest.approx(p.inertia_kg_m2, rel=0.05)
    true = np.array([y * p.idle_torque_factor for _, y in params.IDLE_TORQUE_TABLE])
    got = np.array([y for _, y in fit.idle_torque_table])
    assert np.max(np.abs(got / true - 1.0)) < 0.02
