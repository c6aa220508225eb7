"""The per-run constants of a replay (fswlog.model.parameters)."""

from __future__ import annotations

import math

import pytest

from fswlog.model import spindle, torque
from fswlog.model.parameters import ReplayParameters, l1_coefficients
from fswlog.params import Controller, Experiment, Twin


def test_built_by_the_per_run_functions():
    exp = Experiment(twin=Twin(friction="coulomb", substeps=1),
                     controller=Controller(T_corr_k=-31.0))
    p = ReplayParameters.from_experiment(exp, 0.002)
    mat, tool = exp.material, exp.tool
    c = l1_coefficients(exp.controller, 0.002)
    assert p.strength_mpa == torque.strain_hardening_stress_mpa(mat)
    assert p.rate_coef == torque.strain_rate_coefficient(mat, tool)
    assert p.friction_coef == torque.friction_coefficient_mpa_per_n(mat, tool, "coulomb")
    assert p.q_sat == torque.sticking_ratio(mat.j)
    assert p.torque_per_stress == torque.torque_per_stress_nm_per_mpa(tool)
    assert p.gain == spindle.speed_filter_gain(0.002, exp.twin.tau_d_s)
    assert p.accel_coef == spindle.acceleration_torque_coefficient(exp.twin.inertia_kg_m2)
    assert (p.a, p.b0, p.b1, p.b2, p.a1, p.a2) == (c.a, c.b0, c.b1, c.b2, c.a1, c.a2)
    assert (p.T_s, p.T_corr, p.K_m) == (0.002, -31.0, exp.controller.K_m)
    assert all(isinstance(v, float) for v in p)
    assert (p.substeps, p.M_corr_nm) == (1.0, 0.0)


def test_substeps_divide_the_integration_step():
    """N sub-steps: the filter gain and the step are those of T_s/N (spec §9)."""
    exp = Experiment(twin=Twin(substeps=4))
    p = ReplayParameters.from_experiment(exp, 0.01)
    assert (p.substeps, p.T_s) == (4.0, 0.01 / 4)
    assert p.gain == spindle.speed_filter_gain(0.01 / 4, exp.twin.tau_d_s)


def test_sticking_ratio_gives_tanh_one():
    for j in (0.5, 2.0, 60.0):
        q = torque.sticking_ratio(j)
        assert math.tanh(q ** j) == 1.0
        assert q ** j == pytest.approx(20.0, rel=1e-9)
