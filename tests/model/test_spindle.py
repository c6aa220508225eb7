"""Spindle torque model (spec §4 steps 1-4): idle torque, speed filter, eq. (10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fswlog.model import spindle
from fswlog.params import IDLE_TORQUE_TABLE

TABLE = IDLE_TORQUE_TABLE


def test_idle_torque_knots_are_exact():
    for n, m in TABLE:
        assert spindle.idle_torque_nm(n, TABLE) == m
    xs = np.array([r[0] for r in TABLE])
    assert spindle.idle_torque_nm(xs, TABLE).tolist() == [r[1] for r in TABLE]


def test_idle_torque_interpolates_and_holds_ends():
    assert spindle.idle_torque_nm(150.0, TABLE) == pytest.approx(1.37115, abs=1e-12)
    # the table has no 2100 point: halfway between 2000 and 2200
    assert spindle.idle_torque_nm(2100.0, TABLE) == pytest.approx((2.1603 + 2.2487) / 2,
                                                                  abs=1e-12)
    assert spindle.idle_torque_nm(0.0, TABLE) == 1.4278
    assert spindle.idle_torque_nm(50.0, TABLE) == 1.4278
    assert spindle.idle_torque_nm(5000.0, TABLE) == 5.6981
    assert spindle.idle_torque_nm(-1000.0, TABLE) == 2.0696  # magnitude
    assert math.isnan(spindle.idle_torque_nm(math.nan, TABLE))
    assert np.isnan(spindle.idle_torque_nm(np.array([np.nan]), TABLE)[0])


def test_idle_torque_scalar_and_array_bits_agree():
    n = np.random.default_rng(1).uniform(-100, 3800, 2000)
    arr = spindle.idle_torque_nm(n, TABLE)
    sc = np.array([spindle.idle_torque_nm(v, TABLE) for v in n.tolist()])
    assert np.array_equal(arr, sc)


def test_idle_torque_single_point_table():
    table = ((1000.0, 2.0),)
    assert spindle.idle_torque_nm(10.0, table) == 2.0
    assert spindle.idle_torque_nm(3000.0, table) == 2.0
    assert spindle.idle_torque_nm(np.array([10.0, 3000.0]), table).tolist() == [2.0, 2.0]


def test_speed_filter_and_derivative():
    gain = spindle.speed_filter_gain(0.001, 0.05)
    assert gain == pytest.approx(0.001 / 0.051, rel=1e-15)
    assert spindle.speed_filter_gain(0.001, 0.0) == 1.0
    n_f = spindle.filtered_speed_rpm(1000.0, 1100.0, gain)
    assert n_f == pytest.approx(1000.0 + 100.0 / 51.0, rel=1e-14)
    assert spindle.speed_derivative_rpm_per_s(n_f, 1000.0, 0.001) == pytest.approx(
        100.0 / 51.0 / 0.001, rel=1e-12)


def test_speed_derivative_series_starts_at_rest_and_settles():
    n = np.concatenate([np.full(10, 1000.0), np.full(2000, 1200.0)])
    n_f, n_dot = spindle.speed_derivative_series(n, 0.001, 0.05)
    assert n_dot[0] == 0.0 and n_f[0] == 1000.0
    assert np.all(n_dot[:10] == 0.0)
    # a 200 1/min step through a first-order filter: the derivative peaks at 200/(τ_d+T_s)
    assert n_dot.max() == pytest.approx(200.0 / 0.051, rel=1e-9)
    assert n_f[-1] == pytest.approx(1200.0, abs=1e-6)
    # the derivative integrates to the step
    assert n_dot.sum() * 0.001 == pytest.approx(200.0, abs=1e-6)


def test_acceleration_torque_eq10():
    # I·ṅ·2π/60 with I = 0.02285 kg·m² and ṅ = 600 1/(min·s) (10 rev/s²)
    assert spindle.acceleration_torque_nm(600.0, 0.02285) == pytest.approx(
        0.02285 * 20 * math.pi, rel=1e-15)
    assert spindle.acceleration_torque_nm(-600.0, 0.02285) < 0.0
    assert spindle.acceleration_torque_nm(0.0, 0.02285) == 0.0
