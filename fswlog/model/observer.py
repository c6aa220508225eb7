"""PI observer of the digital twin (spec §4): one step, written once.

The observer inverts the torque model: it compares the modelled spindle torque
M̂_s = M_p(T̂) + M_a + M_I (eq. 9) with the measured one and moves the temperature
estimate T̂ with a PI law on the error until the two agree.

Non-finite inputs (spec §4 [choice]): each of M_s, n, F_z has a zero-order-hold memory
that is updated whenever that signal is finite. A step where some signal has never had
a finite value is *skipped*: x, T̂ and n_f stay, T̂_k = T̂_{k−1} and the intermediates are
NaN. A step that is not skipped but used at least one held value counts as *held*.

:func:`observer_step` is the one implementation (floats in, a tuple out): the replay loop
(:mod:`fswlog.model.kernel`) runs it as Python or compiled. :func:`step` is the readable
record API on a :class:`~fswlog.model.state.ReplayState`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from ..params import Experiment
from .jit import scalar
from .parameters import ReplayParameters
from .spindle import (
    acceleration_torque_at,
    filtered_speed_rpm,
    idle_table_arrays,
    idle_table_slopes,
    idle_torque_at,
    speed_derivative_rpm_per_s,
)
from .state import ReplayState
from .torque import process_torque_at

_NAN = math.nan


@scalar
def clip(v: float, lo: float, hi: float) -> float:
    """v held to [lo, hi] (NaN passes through)."""
    return lo if v < lo else (hi if v > hi else v)


@scalar
def observer_step(p: Any, idle_x: Any, idle_y: Any, idle_s: Any, seg: int, x: float,
                  T_hat: float, n_f: float, hold_M: float, hold_n: float, hold_F: float,
                  M_s: float, n: float, F_z: float) -> tuple[
                      float, float, float, float, float, float, int,
                      float, float, float, float, float, float, bool, bool]:
    """Advance the observer by one sample (spec §4: hold rules and steps 1–9), in
    ``p.substeps`` sub-steps of ``p.T_s`` with the inputs held (spec §9; one: §4 exactly).

    Parameters
    ----------
    p
        Per-run constants (:class:`~fswlog.model.parameters.ReplayParameters`).
    idle_x, idle_y, idle_s
        Idle-torque table speeds [1/min], torques [N·m] and slopes [N·m·min].
    seg
        Idle-table segment of the previous step (a search hint).
    x, T_hat, n_f
        Integrator x [°C], estimate T̂_{k−1} [°C], filtered speed n_f,k−1 [1/min]
        (NaN before the first step that is not skipped).
    hold_M, hold_n, hold_F
        Hold memories of M_s [N·m], n [1/min], F_z [N] (NaN: nothing finite yet).
    M_s, n, F_z
        Measured spindle torque [N·m], speed [1/min] and axial force [N] at step k
        (may be non-finite).

    Returns
    -------
    (x, T̂_k, n_f, hold_M, hold_n, hold_F, seg, M_p, M_a, M_I, M̂_s, e, |∂M_p/∂T|,
    held, skipped): the new state, then the intermediates of the last sub-step
    [N·m, N·m/K] (NaN on a
    skipped step) and flags.
    """
    held = False
    if math.isfinite(M_s):
        hold_M = M_s
    else:
        held = True
    if math.isfinite(n):
        hold_n = n
    else:
        held = True
    if math.isfinite(F_z):
        hold_F = F_z
    else:
        held = True
    if not (math.isfinite(hold_M) and math.isfinite(hold_n) and math.isfinite(hold_F)):
        return (x, T_hat, n_f, hold_M, hold_n, hold_F, seg,
                _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, False, True)
    T_inf, T_m, h = p.T_inf_c, p.T_m_c, p.T_s
    # step 4: idle torque (Table A2); the inputs are held over the sub-steps
    M_I, seg = idle_torque_at(hold_n, idle_x, idle_y, idle_s, seg)
    n_f_prev = hold_n if math.isnan(n_f) else n_f
    M_p = M_a = M_hat = e = sens = _NAN
    # N sub-steps of length h = T_s/N (spec §9); N = 1 is spec §4 exactly
    for _ in range(int(p.substeps)):
        # steps 1-3: filtered speed, its derivative, acceleration torque (eq. 10)
        n_f = filtered_speed_rpm(n_f_prev, hold_n, p.gain)
        n_dot = speed_derivative_rpm_per_s(n_f, n_f_prev, h)
        M_a = acceleration_torque_at(n_dot, p.accel_coef)
        # step 5: process torque at the previous estimate (eqs. 1-8) and |∂M_p/∂T| there
        M_p, sens = process_torque_at(
            T_hat, hold_n, hold_F, T_inf, T_m, p.m, p.strength_mpa, p.C,
            p.eps0_per_s, p.rate_coef, p.friction_coef, p.j,
            p.q_sat, p.torque_per_stress)
        # steps 6-9: eq. (9) (plus a calibration's ΔM, 0 without one), error, clamped PI
        M_hat = M_p + M_a + M_I + p.M_corr_nm
        e = M_hat - hold_M
        x = clip(x + p.K_i * h * e, T_inf, T_m)
        T_hat = clip(x + p.K_p * e, T_inf, T_m)
        n_f_prev = n_f
    return (x, T_hat, n_f, hold_M, hold_n, hold_F, seg,
            M_p, M_a, M_I, M_hat, e, sens, held, False)


@dataclass(frozen=True, slots=True)
class ObserverStep:
    """What one observer step produced (units as in :data:`fswlog.signals.REPLAY_SIGNALS`).

    Intermediates are NaN on a skipped step; ``sensitivity_nm_per_k`` is |∂M_p/∂T| at
    T̂_{k−1}, the estimate this step's model used.
    """

    T_hat_c: float
    M_p_nm: float
    M_a_nm: float
    M_I_nm: float
    M_s_model_nm: float
    e_nm: float
    sensitivity_nm_per_k: float
    ill_conditioned: bool
    saturated: bool
    held: bool
    skipped: bool


def step(state: ReplayState, M_s_nm: float, n_rpm: float, F_z_n: float, exp: Experiment,
         sample_period_s: float) -> tuple[ReplayState, ObserverStep]:
    """One observer step (:func:`observer_step`) on a state record.

    Parameters
    ----------
    state
        State after step k−1.
    M_s_nm, n_rpm, F_z_n
        Measured spindle torque [N·m], speed [1/min], axial force [N] (may be non-finite).
    exp
        Parameters: ``material``, ``tool``, ``twin`` sections.
    sample_period_s
        Sample period T_s. [s]

    Returns
    -------
    (state after step k, what the step produced)
    """
    p = ReplayParameters.from_experiment(exp, sample_period_s)
    table = exp.twin.idle_torque_table
    xs, ys = idle_table_arrays(table)
    (x, T_hat, n_f, hold_M, hold_n, hold_F, _, M_p, M_a, M_I, M_hat, e, sens, held,
     skipped) = observer_step(p, xs.tolist(), ys.tolist(),
                              idle_table_slopes(table).tolist(), 0, state.x_c,
                              state.T_hat_c, state.n_f_rpm, state.M_s_hold_nm,
                              state.n_hold_rpm, state.F_z_hold_n, float(M_s_nm),
                              float(n_rpm), float(F_z_n))
    new = replace(state, step=state.step + 1, x_c=x, T_hat_c=T_hat, n_f_rpm=n_f,
                  M_s_hold_nm=hold_M, n_hold_rpm=hold_n, F_z_hold_n=hold_F)
    T_inf, T_m = exp.material.T_inf_c, exp.material.T_m_c
    return new, ObserverStep(T_hat, M_p, M_a, M_I, M_hat, e, sens,
                             sens < p.threshold, T_hat == T_inf or T_hat == T_m,
                             held, skipped)


__all__ = ["clip", "observer_step", "ObserverStep", "step"]
