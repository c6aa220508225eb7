"""L1 adaptive temperature controller (spec §5) with the timing rules of §6: one step,
written once.

The controller treats the process as the first-order reference system
M(s) = K_m/(τ_m·s + 1) from the speed command n_set [1/min] to the controlled temperature
y = T̂ + T_corr [°C]. A discrete state predictor ŷ runs that model; the adaptive law puts
the whole prediction error into a piecewise-constant input disturbance σ̂ [1/min]
(σ̂ is the speed offset that would explain the error within one step). The command that
would reach the set point r without the disturbance, r/K_m − σ̂, is passed through a
second-order Butterworth low-pass C(s) (cut-off ω_c) — the filter that gives L1 control
its robustness — and clipped to [n_min, n_max].

:func:`l1_step` is the one implementation (floats in, a tuple out), run by the replay
loop as Python or compiled; :func:`step` is the record API on a
:class:`~fswlog.model.state.ReplayState`. The per-run constants are
:func:`~fswlog.model.parameters.l1_coefficients`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from ..params import Experiment
from .jit import scalar
from .observer import clip
from .parameters import L1Coefficients, ReplayParameters, l1_coefficients
from .state import ReplayState

_NAN = math.nan


@scalar
def l1_step(p: Any, active: bool, active_prev: bool, y_hat: float, sigma: float, s1: float,
            s2: float, n_set_hold: float, T_hat: float, r: float, n_log: float) -> tuple[
                bool, float, float, float, float, float, float, float, float, float]:
    """One controller step k (spec §5, timing of §6).

    While inactive, the logged command passes through unchanged. At a first active step
    (off→on, or active at the very first step) the controller starts bumpless from
    u_prev, the command written at step k−1: the last finite logged n_set before step k,
    or, if none was logged yet (active from step 0), the one logged at step k.

    Parameters
    ----------
    p
        Per-run constants (:class:`~fswlog.model.parameters.ReplayParameters`).
    active
        Controller on at step k.
    active_prev, y_hat, sigma, s1, s2, n_set_hold
        State after step k−1: on-flag, predictor ŷ_k [°C], last σ̂ [1/min], filter
        states [1/min], last finite logged command [1/min].
    T_hat
        Observer estimate T̂_k of this step (also on a skipped step). [°C]
    r
        Set point r_k. [°C]
    n_log
        Command logged at step k (the operator's while inactive). [1/min]

    Returns
    -------
    (active_prev, ŷ_{k+1}, σ̂, s1, s2, n_set_hold): the new state; then
    (n_set,k, σ̂_k, ŷ_k, u_k) [1/min, 1/min, °C, 1/min], the L1 internals NaN while
    inactive.
    """
    if not active:
        if math.isfinite(n_log):
            n_set_hold = n_log
        return False, y_hat, sigma, s1, s2, n_set_hold, n_log, _NAN, _NAN, _NAN
    a, K_m = p.a, p.K_m
    b0, b1, b2, a1, a2 = p.b0, p.b1, p.b2, p.a1, p.a2
    y = T_hat + p.T_corr
    if not active_prev:
        u_prev = n_set_hold if math.isfinite(n_set_hold) else n_log
        y_hat = y
        sigma = y / K_m - u_prev
        s1 = (1.0 - b0) * u_prev
        s2 = (b2 - a2) * u_prev
    else:
        sigma = -a * (y_hat - y) / (K_m * (1.0 - a))
    v = r / K_m - sigma
    u = b0 * v + s1
    s1 = b1 * v - a1 * u + s2
    s2 = b2 * v - a2 * u
    n_set = clip(u, p.n_min, p.n_max)
    y_next = a * y_hat + K_m * (1.0 - a) * (n_set + sigma)
    if math.isfinite(n_log):
        n_set_hold = n_log
    return True, y_next, sigma, s1, s2, n_set_hold, n_set, sigma, y_hat, u


@dataclass(frozen=True, slots=True)
class L1Step:
    """What one controller step produced; the L1 internals are NaN while inactive."""

    n_set_rpm: float  #: command written at this step [1/min]
    sigma_hat_rpm: float  #: σ̂_k [1/min]
    y_hat_c: float  #: predictor ŷ_k used at this step [°C]
    u_rpm: float  #: filter output u_k before saturation [1/min]
    active: bool


def step(state: ReplayState, exp: Experiment, sample_period_s: float, T_hat_c: float,
         r_c: float, active: bool, n_set_logged_rpm: float) -> tuple[ReplayState, L1Step]:
    """One controller step (:func:`l1_step`) on a state record.

    Parameters
    ----------
    state
        State after step k−1 (its observer fields are not used).
    exp
        Uses the ``[controller]`` section.
    sample_period_s
        Sample period T_s. [s]
    T_hat_c
        Observer estimate T̂_k. [°C]
    r_c
        Set point r_k. [°C]
    active
        Controller on at step k.
    n_set_logged_rpm
        Command logged at step k. [1/min]

    Returns
    -------
    (state after step k, what the step produced)
    """
    p = ReplayParameters.from_experiment(exp, sample_period_s)
    (active_prev, y_hat, sigma, s1, s2, hold, n_set, sigma_k, y_hat_k, u) = l1_step(
        p, bool(active), state.l1_active_prev, state.l1_y_hat_c,
        state.l1_sigma_hat_rpm, state.l1_s1, state.l1_s2, state.n_set_hold_rpm,
        float(T_hat_c), float(r_c), float(n_set_logged_rpm))
    new = replace(state, l1_active_prev=active_prev, l1_y_hat_c=y_hat,
                  l1_sigma_hat_rpm=sigma, l1_s1=s1, l1_s2=s2, n_set_hold_rpm=hold)
    return new, L1Step(n_set, sigma_k, y_hat_k, u, bool(active))


__all__ = ["L1Coefficients", "l1_coefficients", "l1_step", "L1Step", "step"]
