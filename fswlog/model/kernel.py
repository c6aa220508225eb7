"""Compiled replay kernel: the whole per-sample recursion of spec §4 (twin + observer) and
optionally §5/§6 (L1 controller) in one numba loop.

This module imports numba; :mod:`fswlog.engine` imports it only when the compiled engine
is first used. It is a leaf: it knows nothing about logs or signal names beyond the
row layout below, and the engine owns the mapping.

Bit-identity with the reference path. Every expression below performs the same IEEE
operations in the same order as :mod:`fswlog.model.torque`, :mod:`~fswlog.model.spindle`,
:mod:`~fswlog.model.observer` and :mod:`~fswlog.model.controller`, and calls the same C
library functions (numba lowers ``math.log``/``math.tanh``/``**`` to libm, as CPython
does). Per-run constants are computed once, in Python, by the reference modules'
own helpers (:func:`parameters`), and only sub-expressions that the reference evaluates
first anyway are hoisted. Exponents (m, j, 1/j) stay run-time values: a compile-time
``x ** 2.0`` would be turned into ``x*x`` by LLVM, which differs from libm's ``pow`` in
the last bit. No fastmath. The only shortcut is exact: when (τ_f/τ_s)^j ≥ 20,
tanh(·) rounds to 1.0 and 1.0^(1/j) = 1.0, so τ_c = τ_s is taken without evaluating
them (and ∂τ_c/∂τ_s = 1). Where (τ_f/τ_s)^j is below the smallest normal double, both
paths take the sliding limit τ_c = τ_f, ∂τ_c/∂τ_s = 0 (:data:`torque.SLIDING_LIMIT_ARG`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Experiment
from . import controller as _controller
from . import spindle, torque

#: (τ_f/τ_s)^j below this: the sliding limit τ_c = τ_f (a compile-time constant).
SLIDING_LIMIT = torque.SLIDING_LIMIT_ARG
# --- state layout (float64 array, in and out) ------------------------------------------

STATE_FIELDS: tuple[str, ...] = (
    "x_c", "T_hat_c", "n_f_rpm", "M_s_hold_nm", "n_hold_rpm", "F_z_hold_n",
    "l1_active_prev", "l1_y_hat_c", "l1_sigma_hat_rpm", "l1_s1", "l1_s2",
    "n_set_hold_rpm",
)
(S_X, S_T_HAT, S_N_F, S_M_S_HOLD, S_N_HOLD, S_F_Z_HOLD, S_ACTIVE_PREV, S_Y_HAT,
 S_SIGMA, S_S1, S_S2, S_N_SET_HOLD) = range(len(STATE_FIELDS))

# --- output rows (float64 2-D array, preallocated by the caller) -------------------------

TWIN_ROWS: tuple[str, ...] = (
    "T_hat", "M_p", "M_a", "M_I", "M_s_model", "e", "sensitivity", "ill_conditioned",
    "saturated", "held", "skipped",
)
CONTROLLER_ROWS: tuple[str, ...] = ("n_set", "sigma_hat", "y_hat", "u", "active")
(O_T_HAT, O_M_P, O_M_A, O_M_I, O_M_S_MODEL, O_E, O_SENS, O_ILL, O_SAT, O_HELD,
 O_SKIPPED, O_N_SET, O_SIGMA, O_Y_HAT, O_U, O_ACTIVE) = range(
    len(TWIN_ROWS) + len(CONTROLLER_ROWS))

# --- parameter vector ------------------------------------------------------------------

PARAMETER_FIELDS: tuple[str, ...] = (
    # torque model (spec §3)
    "T_inf", "T_m", "dT", "inv_dT", "m", "strength", "C", "eps0", "rate_coef", "inv_sqrt3",
    "friction_coef", "j", "inv_j", "q_sat", "torque_per_stress",
    # spindle model and observer (spec §4)
    "gain", "T_s", "accel_coef", "K_i", "K_p", "threshold",
    # controller (spec §5)
    "a", "K_m", "K_m_1ma", "b0", "b1", "b2", "a1", "a2", "one_minus_b0", "b2_minus_a2",
    "n_min", "n_max", "T_corr",
)
(P_T_INF, P_T_M, P_DT, P_INV_DT, P_M, P_STRENGTH, P_C, P_EPS0, P_RATE_COEF, P_INV_SQRT3,
 P_FRICTION_COEF, P_J, P_INV_J, P_Q_SAT, P_TORQUE_PER_STRESS, P_GAIN, P_T_S, P_ACCEL_COEF,
 P_K_I, P_K_P, P_THRESHOLD, P_A, P_K_M, P_K_M_1MA, P_B0, P_B1, P_B2, P_A1, P_A2,
 P_ONE_MINUS_B0, P_B2_MINUS_A2, P_N_MIN, P_N_MAX, P_T_CORR) = range(len(PARAMETER_FIELDS))


def parameters(exp: Experiment, sample_period_s: float) -> np.ndarray:
    """The per-run constants of one replay, computed by the reference modules' helpers.

    Parameters
    ----------
    exp
        Experiment parameters.
    sample_period_s
        Sample period T_s. [s]

    Returns
    -------
    float64 array in the order of :data:`PARAMETER_FIELDS`.
    """
    mat, tool, tw, ctl = exp.material, exp.tool, exp.twin, exp.controller
    c = _controller.l1_coefficients(ctl, sample_period_s)
    dT = mat.T_m_c - mat.T_inf_c
    values = dict(
        T_inf=mat.T_inf_c, T_m=mat.T_m_c, dT=dT, inv_dT=1.0 / dT, m=mat.m,
        strength=torque.strain_hardening_stress_mpa(mat), C=mat.C, eps0=mat.eps0_per_s,
        rate_coef=torque.strain_rate_coefficient(mat, tool), inv_sqrt3=1.0 / math.sqrt(3.0),
        friction_coef=torque.friction_coefficient_mpa_per_n(mat, tool, tw.friction),
        j=mat.j, inv_j=1.0 / mat.j,
        # (τ_f/τ_s) ≥ q_sat  ⇒  (τ_f/τ_s)^j ≥ 20·(1 − 1e-12) ⇒ tanh(...) == 1.0 exactly
        q_sat=torque.TANH_SATURATION_ARG ** (1.0 / mat.j) * (1.0 + 1e-12),
        torque_per_stress=torque.torque_per_stress_nm_per_mpa(tool),
        gain=spindle.speed_filter_gain(sample_period_s, tw.tau_d_s), T_s=sample_period_s,
        accel_coef=spindle.acceleration_torque_coefficient(tw.inertia_kg_m2),
        K_i=tw.K_i, K_p=tw.K_p,
        threshold=tw.sensitivity_threshold_nm_per_k,
        a=c.a, K_m=ctl.K_m, K_m_1ma=ctl.K_m * (1.0 - c.a), b0=c.b0, b1=c.b1, b2=c.b2,
        a1=c.a1, a2=c.a2, one_minus_b0=1.0 - c.b0, b2_minus_a2=c.b2 - c.a2,
        n_min=ctl.n_min_rpm, n_max=ctl.n_max_rpm, T_corr=ctl.T_corr_k,
    )
    return np.array([float(values[name]) for name in PARAMETER_FIELDS], dtype=np.float64)


@njit(cache=True, nogil=True)
def replay(M_s, n, F_z, n_set_log, active, r, p, idle_x, idle_y, idle_s, state, out,
           counts, with_controller):  # pragma: no cover - compiled
    """Run spec §4 (and §5/§6 if *with_controller*) over all samples.

    Parameters
    ----------
    M_s, n, F_z : float64[N]
        Logged inputs (non-finite values are held, spec §4). [N·m], [1/min], [N]
    n_set_log : float64[N] (or [0] without controller)
        Logged speed command. [1/min]
    active : bool[N] (or [0])
        Controller on at each step (spec §6).
    r : float64[N] (or [1]: the same for every step; [0] without controller)
        Set point per step. [°C]
    p : float64[len(PARAMETER_FIELDS)]
        From :func:`parameters`.
    idle_x, idle_y : float64[M]
        Idle-torque table (speeds [1/min], torques [N·m]).
    idle_s : float64[M-1]
        Segment slopes of the table. [N·m·min]
    state : float64[len(STATE_FIELDS)]
        State after the previous chunk; overwritten with the state after the last step.
    out : float64[11 or 16, N]
        Output rows (:data:`TWIN_ROWS` then :data:`CONTROLLER_ROWS`), overwritten.
    counts : int64[2]
        Set to (held steps, skipped steps) of this call.
    with_controller : bool
    """
    N = M_s.shape[0]
    T_inf = p[P_T_INF]
    T_m = p[P_T_M]
    dT = p[P_DT]
    inv_dT = p[P_INV_DT]
    m_exp = p[P_M]
    strength0 = p[P_STRENGTH]
    C = p[P_C]
    eps0 = p[P_EPS0]
    rate_coef = p[P_RATE_COEF]
    inv_sqrt3 = p[P_INV_SQRT3]
    friction_coef = p[P_FRICTION_COEF]
    j = p[P_J]
    inv_j = p[P_INV_J]
    q_sat = p[P_Q_SAT]
    torque_per_stress = p[P_TORQUE_PER_STRESS]
    gain = p[P_GAIN]
    T_s = p[P_T_S]
    accel_coef = p[P_ACCEL_COEF]
    K_i = p[P_K_I]
    K_p = p[P_K_P]
    threshold = p[P_THRESHOLD]
    a = p[P_A]
    K_m = p[P_K_M]
    K_m_1ma = p[P_K_M_1MA]
    b0 = p[P_B0]
    b1 = p[P_B1]
    b2 = p[P_B2]
    a1 = p[P_A1]
    a2 = p[P_A2]
    one_minus_b0 = p[P_ONE_MINUS_B0]
    b2_minus_a2 = p[P_B2_MINUS_A2]
    n_min = p[P_N_MIN]
    n_max = p[P_N_MAX]
    T_corr = p[P_T_CORR]
    nan = np.nan

    x = state[S_X]
    T_hat = state[S_T_HAT]
    n_f = state[S_N_F]
    hold_M = state[S_M_S_HOLD]
    hold_n = state[S_N_HOLD]
    hold_F = state[S_F_Z_HOLD]
    active_prev = state[S_ACTIVE_PREV] != 0.0
    y_hat = state[S_Y_HAT]
    sigma = state[S_SIGMA]
    s1 = state[S_S1]
    s2 = state[S_S2]
    n_set_hold = state[S_N_SET_HOLD]

    n_idle = idle_x.shape[0]
    x_first = idle_x[0]
    x_last = idle_x[n_idle - 1]
    seg = 0
    r_step = 1 if r.shape[0] > 1 else 0
    held_count = 0
    skipped_count = 0

    for k in range(N):
        # --- spec §4: zero-order hold of non-finite inputs -------------------------
        held = False
        v = M_s[k]
        if math.isfinite(v):
            hold_M = v
        else:
            held = True
        v = n[k]
        if math.isfinite(v):
            hold_n = v
        else:
            held = True
        v = F_z[k]
        if math.isfinite(v):
            hold_F = v
        else:
            held = True

        if not (math.isfinite(hold_M) and math.isfinite(hold_n) and math.isfinite(hold_F)):
            skipped_count += 1
            out[O_T_HAT, k] = T_hat
            out[O_M_P, k] = nan
            out[O_M_A, k] = nan
            out[O_M_I, k] = nan
            out[O_M_S_MODEL, k] = nan
            out[O_E, k] = nan
            out[O_SENS, k] = nan
            out[O_ILL, k] = 0.0
            out[O_HELD, k] = 0.0
            out[O_SKIPPED, k] = 1.0
        else:
            if held:
                held_count += 1
            nk = hold_n
            # steps 1-3: speed filter, derivative, acceleration torque (eq. 10)
            n_f_prev = nk if math.isnan(n_f) else n_f
            n_f = n_f_prev + gain * (nk - n_f_prev)
            n_dot = (n_f - n_f_prev) / T_s
            M_a = accel_coef * n_dot
            # step 4: idle torque, linear interpolation in Table A2, ends held
            n_abs = abs(nk)
            if n_abs <= x_first:
                M_I = idle_y[0]
            elif n_abs >= x_last:
                M_I = idle_y[n_idle - 1]
            else:
                # same segment as bisect_right(...) - 1, searched from the last one
                while seg > 0 and idle_x[seg] > n_abs:
                    seg -= 1
                while seg < n_idle - 2 and idle_x[seg + 1] <= n_abs:
                    seg += 1
                M_I = idle_y[seg] + idle_s[seg] * (n_abs - idle_x[seg])
            # step 5: process torque at T̂_{k-1} (spec §3), and |∂M_p/∂T| there
            u_th = (T_hat - T_inf) / dT
            th = 0.0 if u_th < 0.0 else (1.0 if u_th > 1.0 else u_th)
            rate = rate_coef * n_abs
            if not rate > eps0:
                rate = eps0
            strength = strength0 * (1.0 + C * math.log(rate / eps0))
            th_m = th ** m_exp
            tau_s = strength * (1.0 - th_m) * inv_sqrt3
            tau_f = friction_coef * hold_F
            if tau_s > 0.0 and tau_f > 0.0:
                if tau_f >= q_sat * tau_s:
                    tau_c = tau_s
                    dtau_c = 1.0
                else:
                    pj = (tau_f / tau_s) ** j
                    if pj < SLIDING_LIMIT:  # see torque.SLIDING_LIMIT_ARG
                        tau_c = tau_f
                        dtau_c = 0.0
                    else:
                        t = math.tanh(pj)
                        h = t ** inv_j
                        tau_c = tau_s * h
                        if t >= 1.0:
                            dtau_c = 1.0
                        elif t <= 0.0:
                            dtau_c = 0.0
                        else:
                            dtau_c = h * (1.0 - pj * ((1.0 - t) * (1.0 + t)) / t)
            else:
                tau_c = 0.0
                dtau_c = 0.0
            M_p = torque_per_stress * tau_c
            if u_th > 0.0 and u_th < 1.0:
                dsigma = -strength * m_exp * (th_m / th) * inv_dT
                sens = abs(torque_per_stress * dtau_c * (dsigma * inv_sqrt3))
            else:
                sens = 0.0
            # steps 6-9: eq. (9), error, clamped PI observer
            M_hat = M_p + M_a + M_I
            e = M_hat - hold_M
            x = x + K_i * T_s * e
            x = T_inf if x < T_inf else (T_m if x > T_m else x)
            T_new = x + K_p * e
            T_hat = T_inf if T_new < T_inf else (T_m if T_new > T_m else T_new)

            out[O_T_HAT, k] = T_hat
            out[O_M_P, k] = M_p
            out[O_M_A, k] = M_a
            out[O_M_I, k] = M_I
            out[O_M_S_MODEL, k] = M_hat
            out[O_E, k] = e
            out[O_SENS, k] = sens
            out[O_ILL, k] = 1.0 if sens < threshold else 0.0
            out[O_HELD, k] = 1.0 if held else 0.0
            out[O_SKIPPED, k] = 0.0
        out[O_SAT, k] = 1.0 if (T_hat == T_inf or T_hat == T_m) else 0.0

        # --- spec §5 / §6: L1 controller ----------------------------------------------
        if with_controller:
            n_log = n_set_log[k]
            if active[k]:
                y = T_hat + T_corr
                if not active_prev:
                    u_prev = n_set_hold if math.isfinite(n_set_hold) else n_log
                    y_hat = y
                    sigma = y / K_m - u_prev
                    s1 = one_minus_b0 * u_prev
                    s2 = b2_minus_a2 * u_prev
                else:
                    sigma = -a * (y_hat - y) / K_m_1ma
                v = r[k * r_step] / K_m - sigma
                u = b0 * v + s1
                s1 = b1 * v - a1 * u + s2
                s2 = b2 * v - a2 * u
                n_set = n_min if u < n_min else (n_max if u > n_max else u)
                out[O_N_SET, k] = n_set
                out[O_SIGMA, k] = sigma
                out[O_Y_HAT, k] = y_hat
                out[O_U, k] = u
                out[O_ACTIVE, k] = 1.0
                y_hat = a * y_hat + K_m_1ma * (n_set + sigma)
                active_prev = True
            else:
                out[O_N_SET, k] = n_log
                out[O_SIGMA, k] = nan
                out[O_Y_HAT, k] = nan
                out[O_U, k] = nan
                out[O_ACTIVE, k] = 0.0
                active_prev = False
            if math.isfinite(n_log):
                n_set_hold = n_log

    state[S_X] = x
    state[S_T_HAT] = T_hat
    state[S_N_F] = n_f
    state[S_M_S_HOLD] = hold_M
    state[S_N_HOLD] = hold_n
    state[S_F_Z_HOLD] = hold_F
    state[S_ACTIVE_PREV] = 1.0 if active_prev else 0.0
    state[S_Y_HAT] = y_hat
    state[S_SIGMA] = sigma
    state[S_S1] = s1
    state[S_S2] = s2
    state[S_N_SET_HOLD] = n_set_hold
    counts[0] = held_count
    counts[1] = skipped_count


__all__ = [
    "STATE_FIELDS",
    "TWIN_ROWS",
    "CONTROLLER_ROWS",
    "PARAMETER_FIELDS",
    "parameters",
    "replay",
]
