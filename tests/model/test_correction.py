"""fswlog.model.correction: the torque correction ΔM(v, F_z) of a calibration (spec §9)."""

from __future__ import annotations

import pytest

from fswlog.errors import ParameterError
from fswlog.model.correction import (
    correction_row,
    process_point,
    torque_correction_at,
    torque_correction_nm,
)
from fswlog.params import Calibration, Experiment, ExperimentInfo

LINEAR = Calibration(model="linear", alloys=("AA6082", "*"),
                     coefficients_nm=((2.0, 0.01, -0.001), (1.0, 0.02, 0.002)),
                     v_ref_mm_min=400.0, F_ref_n=8000.0)


def test_correction_row_prefers_the_alloys_own_row():
    assert correction_row(LINEAR, "AA6082") == (2.0, 0.01, -0.001)
    assert correction_row(LINEAR, "AA5083") == (1.0, 0.02, 0.002)


def test_correction_row_without_a_match_names_the_alloys():
    cal = Calibration(alloys=("AA6082", "AA7075"), coefficients_nm=((1.0,), (2.0,)))
    assert correction_row(cal, "AA7075") == (2.0,)
    with pytest.raises(ParameterError, match="no torque correction for alloy 'AA5083'") as e:
        correction_row(cal, "AA5083")
    assert "'AA6082', 'AA7075'" in e.value.message
    assert e.value.where == "[calibration] alloys"


def test_constant_correction_ignores_the_process_point():
    assert torque_correction_at((3.5,), 100.0, 5000.0, 400.0, 8000.0) == 3.5


def test_linear_correction_by_hand():
    # 2 + 0.01·(500 − 400) − 0.001·(9000 − 8000) = 2 + 1 − 1 = 2
    assert torque_correction_at((2.0, 0.01, -0.001), 500.0, 9000.0, 400.0, 8000.0) == \
        pytest.approx(2.0)
    # 1 + 0.02·(300 − 400) + 0.002·(7000 − 8000) = 1 − 2 − 2 = −3
    assert torque_correction_at((1.0, 0.02, 0.002), 300.0, 7000.0, 400.0, 8000.0) == \
        pytest.approx(-3.0)
    # at the reference point: c0
    assert torque_correction_at((1.25, 7.0, 9.0), 400.0, 8000.0, 400.0, 8000.0) == 1.25


def _exp(cal, **info):
    return Experiment(experiment=ExperimentInfo(**info), calibration=cal)


def test_torque_correction_nm_of_an_experiment():
    assert torque_correction_nm(Experiment()) == 0.0
    const = Calibration(coefficients_nm=((4.0,),))
    assert torque_correction_nm(_exp(const)) == 4.0  # no process point needed
    lin = _exp(LINEAR, alloy="AA6082", welding_speed_mm_min=600.0, axial_force_n=8500.0)
    # 2 + 0.01·200 − 0.001·500 = 3.5
    assert torque_correction_nm(lin) == pytest.approx(3.5)


@pytest.mark.parametrize("info, missing", [
    ({"axial_force_n": 8000.0}, "welding_speed_mm_min"),
    ({"welding_speed_mm_min": 400.0}, "axial_force_n")])
def test_linear_correction_needs_the_process_point(info, missing):
    exp = _exp(LINEAR, **info)
    with pytest.raises(ParameterError, match="needs the weld's nominal") as e:
        torque_correction_nm(exp)
    assert e.value.where == f"[experiment] {missing}"


def test_process_point():
    assert process_point(_exp(None, welding_speed_mm_min=450.0, axial_force_n=7900.0)) == \
        (450.0, 7900.0)
