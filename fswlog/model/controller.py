"""Reference L1 adaptive temperature controller (spec §5) with the timing rules of §6,
one step in plain Python.

The controller treats the process as the first-order reference system
M(s) = K_m/(τ_m·s + 1) from the speed command n_set [1/min] to the controlled temperature
y = T̂ + T_corr [°C]. A discrete state predictor ŷ runs that model; the adaptive law puts
the whole prediction error into a piecewise-constant input disturbance σ̂ [1/min]
(σ̂ is the speed offset that would explain the error within one step). The command that
would reach the set point r without the disturbance, r/K_m − σ̂, is passed through a
second-order Butterworth low-pass C(s) (cut-off ω_c) — the filter that gives L1 control
its robustness — and clipped to [n_min, n_max].

:mod:`fswlog.model.kernel` holds the fast, bit-identical copy of this step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import Controller

_NAN = math.nan


@dataclass(frozen=True)
class L1Coefficients:
    """Per-run constants of spec §5 (closed form).

    Attributes
    ----------
    a
        Predictor pole exp(−T_s/τ_m). [-]
    K, D
        Bilinear-transform terms tan(ω_c·T_s/2) and 1 + √2·K + K². [-]
    b0, b1, b2, a1, a2
        Butterworth filter coefficients (unit DC gain: b0 + b1 + b2 = 1 + a1 + a2). [-]
    """

    a: float
    K: float
    D: float
    b0: float
    b1: float
    b2: float
    a1: float
    a2: float


def l1_coefficients(params: Controller, sample_period_s: float) -> L1Coefficients:
    """Constants of spec §5 for sample period T_s.

    a = exp(−T_s/τ_m); bilinear transform of C(s) = ω_c²/(s² + √2·ω_c·s + ω_c²) with
    prewarping at ω_c: K = tan(ω_c·T_s/2), D = 1 + √2·K + K², b0 = K²/D, b1 = 2·b0,
    b2 = b0, a1 = 2·(K² − 1)/D, a2 = (1 − √2·K + K²)/D.

    Parameters
    ----------
    params
        ``[controller]`` section: uses ``tau_m_s`` (τ_m) [s] and ``omega_c_rad_s``
        (ω_c) [rad/s].
    sample_period_s
        Sample period T_s. [s]
    """
    a = math.exp(-sample_period_s / params.tau_m_s)
    K = math.tan(params.omega_c_rad_s * sample_period_s / 2.0)
    sqrt2 = math.sqrt(2.0)
    D = 1.0 + sqrt2 * K + K ** 2
    b0 = K ** 2 / D
    return L1Coefficients(
        a=a, K=K, D=D, b0=b0, b1=2.0 * b0, b2=b0,
        a1=2.0 * (K ** 2 - 1.0) / D,
        a2=(1.0 - sqrt2 * K + K ** 2) / D,
    )


@dataclass
class L1State:
    """Mutable controller state between steps.

    Attributes
    ----------
    active_prev
        The controller was active at the previous step (a step with ``False`` here and
        active now is a first active step: bumpless start).
    y_hat_c
        Predictor value for the next step, ŷ_{k+1}. [°C]
    sigma_hat_rpm
        Last adaptive estimate σ̂_k (for inspection; not needed by the recursion). [1/min]
    s1, s2
        States of the transposed direct-form-II filter. [1/min]
    n_set_hold_rpm
        Last finite logged speed command n_set (NaN if none yet): the u_prev of the next
        first active step. [1/min]
    """

    active_prev: bool = False
    y_hat_c: float = _NAN
    sigma_hat_rpm: float = _NAN
    s1: float = _NAN
    s2: float = _NAN
    n_set_hold_rpm: float = _NAN


@dataclass(frozen=True)
class L1Step:
    """What one controller step produced; the L1 internals are NaN while inactive."""

    n_set_rpm: float  #: command written at this step [1/min]
    sigma_hat_rpm: float  #: σ̂_k [1/min]
    y_hat_c: float  #: predictor ŷ_k used at this step [°C]
    u_rpm: float  #: filter output u_k before saturation [1/min]
    active: bool


def step(state: L1State, coeffs: L1Coefficients, params: Controller, T_hat_c: float,
         r_c: float, active: bool, n_set_logged_rpm: float) -> L1Step:
    """One controller step k (spec §5, timing of §6); updates *state* in place.

    While inactive, the logged command passes through unchanged. At a first active step
    (off→on, or active at the very first step) the controller starts bumpless from
    u_prev, the command written at step k−1: the last finite logged n_set before step k,
    or, if none was logged yet (active from step 0), the one logged at step k.

    Parameters
    ----------
    state
        Controller state after step k−1.
    coeffs
        From :func:`l1_coefficients`.
    params
        ``[controller]`` section: ``K_m`` [K·min], ``T_corr_k`` [K], ``n_min_rpm``,
        ``n_max_rpm`` [1/min].
    T_hat_c
        Observer estimate T̂_k of this step (also on a skipped step). [°C]
    r_c
        Set point r_k. [°C]
    active
        Controller on at step k.
    n_set_logged_rpm
        Command logged at step k (the operator's while inactive). [1/min]

    Returns
    -------
    L1Step
    """
    c, K_m = coeffs, params.K_m
    n_log = float(n_set_logged_rpm)
    if not active:
        state.active_prev = False
        if math.isfinite(n_log):
            state.n_set_hold_rpm = n_log
        return L1Step(n_log, _NAN, _NAN, _NAN, False)

    y = T_hat_c + params.T_corr_k
    if not state.active_prev:
        u_prev = state.n_set_hold_rpm if math.isfinite(state.n_set_hold_rpm) else n_log
        y_hat = y
        sigma = y / K_m - u_prev
        state.s1 = (1.0 - c.b0) * u_prev
        state.s2 = (c.b2 - c.a2) * u_prev
    else:
        y_hat = state.y_hat_c
        sigma = -c.a * (y_hat - y) / (K_m * (1.0 - c.a))
    v = r_c / K_m - sigma
    u = c.b0 * v + state.s1
    state.s1 = c.b1 * v - c.a1 * u + state.s2
    state.s2 = c.b2 * v - c.a2 * u
    n_set = params.n_min_rpm if u < params.n_min_rpm else (
        params.n_max_rpm if u > params.n_max_rpm else u)
    state.y_hat_c = c.a * y_hat + K_m * (1.0 - c.a) * (n_set + sigma)
    state.sigma_hat_rpm = sigma
    state.active_prev = True
    if math.isfinite(n_log):
        state.n_set_hold_rpm = n_log
    return L1Step(n_set, sigma, y_hat, u, True)


__all__ = ["L1Coefficients", "l1_coefficients", "L1State", "L1Step", "step"]
