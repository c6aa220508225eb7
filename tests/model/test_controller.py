"""Reference L1 controller (spec §5) and its timing rules (§6)."""

from __future__ import annotations

import cmath
import dataclasses
import math

import pytest

from fswlog.model import controller as l1
from fswlog.model.state import ReplayState
from fswlog.params import Controller, Experiment

T_S = 0.001
PARAMS = Controller(T_set_c=530.0)


def coeffs(params: Controller = PARAMS, T_s: float = T_S) -> l1.L1Coefficients:
    return l1.l1_coefficients(params, T_s)


class L1State:
    """The controller fields of a :class:`ReplayState`, stepped in place."""

    def __init__(self, n_set_hold_rpm: float = math.nan) -> None:
        self.state = dataclasses.replace(ReplayState.start(25.0), n_set_hold_rpm=n_set_hold_rpm)

    active_prev = property(lambda self: self.state.l1_active_prev)
    y_hat_c = property(lambda self: self.state.l1_y_hat_c)
    s1 = property(lambda self: self.state.l1_s1)
    s2 = property(lambda self: self.state.l1_s2)
    n_set_hold_rpm = property(lambda self: self.state.n_set_hold_rpm)


def step(holder: L1State, c: l1.L1Coefficients, params: Controller, T_hat: float, r: float,
         active: bool, n_log: float) -> l1.L1Step:
    """One :func:`l1.step` (its constants are *c* = ``coeffs(params)``)."""
    assert c == coeffs(params)
    holder.state, out = l1.step(holder.state, Experiment(controller=params), T_S, T_hat, r,
                                active, n_log)
    return out


def test_coefficients_closed_form():
    c = coeffs()
    assert c.a == math.exp(-T_S / 3.0)
    assert c.K == math.tan(3.0 * T_S / 2.0)
    assert c.D == 1.0 + math.sqrt(2.0) * c.K + c.K ** 2
    assert c.b0 == pytest.approx(c.K ** 2 / c.D, rel=1e-15)
    assert (c.b1, c.b2) == (2.0 * c.b0, c.b0)
    assert c.a1 == pytest.approx(2.0 * (c.K ** 2 - 1.0) / c.D, rel=1e-15)
    assert c.a2 == pytest.approx((1.0 - math.sqrt(2.0) * c.K + c.K ** 2) / c.D, rel=1e-15)
    # pinned: K = tan(0.0015), D = 1 + √2·K + K², b0 = K²/D = 2.2452355e-06 (ω_c = 3 rad/s, 1 kHz)
    assert c.b0 == pytest.approx(2.245235456e-06, rel=1e-9)


@pytest.mark.parametrize("T_s", [0.001, 0.01, 0.1])
def test_filter_is_a_prewarped_butterworth(T_s):
    """Unit DC gain and −3 dB exactly at ω_c (the point of prewarping)."""
    c = coeffs(T_s=T_s)
    assert c.b0 + c.b1 + c.b2 == pytest.approx(1.0 + c.a1 + c.a2, rel=1e-12, abs=1e-15)
    z = cmath.exp(1j * PARAMS.omega_c_rad_s * T_s)
    h = (c.b0 + c.b1 / z + c.b2 / z ** 2) / (1.0 + c.a1 / z + c.a2 / z ** 2)
    assert abs(h) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-9)


def test_inactive_passes_the_logged_command_through():
    state = L1State()
    out = step(state, coeffs(), PARAMS, 480.0, 530.0, False, 1234.5)
    assert out.n_set_rpm == 1234.5 and not out.active
    assert all(math.isnan(v) for v in (out.sigma_hat_rpm, out.y_hat_c, out.u_rpm))
    assert state.n_set_hold_rpm == 1234.5 and not state.active_prev
    out = step(state, coeffs(), PARAMS, 480.0, 530.0, False, math.nan)
    assert math.isnan(out.n_set_rpm)  # passes through unchanged, NaN included
    assert state.n_set_hold_rpm == 1234.5  # but the hold keeps the last finite command


def test_bumpless_first_active_step():
    """At the set point the first command equals the last operator command."""
    state = L1State()
    step(state, coeffs(), PARAMS, 530.0, 530.0, False, 1000.0)
    out = step(state, coeffs(), PARAMS, 530.0, 530.0, True, 999.0)
    c = coeffs()
    assert out.active and out.y_hat_c == 530.0
    assert out.sigma_hat_rpm == 530.0 / 0.08 - 1000.0  # u_prev: row k−1, not row k
    assert out.n_set_rpm == pytest.approx(1000.0, abs=1e-9)
    # filter started at the steady state whose output is u_prev, then advanced once
    v = 530.0 / 0.08 - out.sigma_hat_rpm
    u = c.b0 * v + (1.0 - c.b0) * 1000.0
    assert out.u_rpm == u
    assert state.s1 == c.b1 * v - c.a1 * u + (c.b2 - c.a2) * 1000.0
    assert state.s2 == c.b2 * v - c.a2 * u
    assert state.y_hat_c == c.a * 530.0 + 0.08 * (1.0 - c.a) * (out.n_set_rpm + out.sigma_hat_rpm)


def test_active_from_the_first_step_uses_its_own_row():
    state = L1State()
    out = step(state, coeffs(), PARAMS, 530.0, 530.0, True, 800.0)
    assert out.sigma_hat_rpm == 530.0 / 0.08 - 800.0
    assert out.n_set_rpm == pytest.approx(800.0, abs=1e-9)


def test_later_steps_use_the_adaptive_law():
    state = L1State()
    c = coeffs()
    step(state, c, PARAMS, 500.0, 530.0, True, 1000.0)
    y_hat = state.y_hat_c
    out = step(state, c, PARAMS, 501.0, 530.0, True, 1000.0)
    assert out.y_hat_c == y_hat
    assert out.sigma_hat_rpm == -c.a * (y_hat - 501.0) / (0.08 * (1.0 - c.a))


def test_each_switch_on_is_a_new_bumpless_start():
    c = coeffs()
    state = L1State()
    for k in range(50):
        step(state, c, PARAMS, 500.0 + k, 530.0, True, 1000.0)
    step(state, c, PARAMS, 510.0, 530.0, False, 1400.0)
    again = step(state, c, PARAMS, 512.0, 530.0, True, 1500.0)
    fresh_state = L1State(n_set_hold_rpm=1400.0)
    fresh = step(fresh_state, c, PARAMS, 512.0, 530.0, True, 1500.0)
    assert again == fresh
    assert state.state.bits() == fresh_state.state.bits()


def test_command_is_clipped_but_the_filter_keeps_the_unclipped_output():
    params = dataclasses.replace(PARAMS, n_min_rpm=400.0, n_max_rpm=1100.0)
    c = coeffs(params)
    state = L1State()
    out = step(state, c, params, 300.0, 530.0, True, 1099.0)  # far too cold: speed up
    for _ in range(3000):
        out = step(state, c, params, 300.0, 530.0, True, 1099.0)
    assert out.u_rpm > 1100.0 and out.n_set_rpm == 1100.0
    state = L1State()
    for _ in range(3000):
        out = step(state, c, params, 580.0, 300.0, True, 500.0)  # far too hot
    assert out.u_rpm < 400.0 and out.n_set_rpm == 400.0
    # T_corr shifts the controlled signal: y = T̂ + T_corr
    p2 = dataclasses.replace(PARAMS, T_corr_k=-31.0)
    out = step(L1State(), coeffs(p2), p2, 561.0, 530.0, True, 1000.0)
    assert out.y_hat_c == 530.0 and out.n_set_rpm == pytest.approx(1000.0, abs=1e-9)


@pytest.mark.parametrize("plant_gain, plant_tau_s", [(0.08, 3.0), (0.1, 5.0), (0.05, 1.0)])
def test_closed_loop_reaches_the_set_point(plant_gain, plant_tau_s):
    """A first-order plant (matched and mismatched to the reference model) with a large
    input disturbance is driven to the set point; the command reaches the spindle one
    step later (spec §6)."""
    c = coeffs()
    state = L1State()
    a_p = math.exp(-T_S / plant_tau_s)
    disturbance = 450.0 / plant_gain - 1000.0  # steady at 450 °C under 1000 1/min
    y, applied, out = 450.0, 1000.0, None
    for k in range(40000):
        out = step(state, c, PARAMS, y, 500.0, k >= 1000, 1000.0)
        y = a_p * y + plant_gain * (1.0 - a_p) * (applied + disturbance)
        applied = out.n_set_rpm
    assert out is not None
    assert y == pytest.approx(500.0, abs=0.5)
    assert out.n_set_rpm == pytest.approx(500.0 / plant_gain - disturbance, rel=0.01)
