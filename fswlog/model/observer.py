"""Reference PI observer of the digital twin (spec §4): one step in plain Python.

The observer inverts the torque model: it compares the modelled spindle torque
M̂_s = M_p(T̂) + M_a + M_I (eq. 9) with the measured one and moves the temperature
estimate T̂ with a PI law on the error until the two agree. This module is the
readable reference; :mod:`fswlog.model.kernel` is the fast, bit-identical copy.

Non-finite inputs (spec §4 [choice]): each of M_s, n, F_z has a zero-order-hold memory
that is updated whenever that signal is finite. A step where some signal has never had
a finite value is *skipped*: x, T̂ and n_f stay, T̂_k = T̂_{k−1} and the intermediates are
NaN. A step that is not skipped but used at least one held value counts as *held*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import Experiment
from . import spindle, torque

_NAN = math.nan


@dataclass
class ObserverState:
    """Mutable state of the observer between steps.

    Attributes
    ----------
    x_c
        Integrator x (clamped to [T_∞, T_m]). [°C]
    T_hat_c
        Estimate T̂ of the last step. [°C]
    n_f_rpm
        Filtered speed n_f of the last step; NaN before the first step that is not
        skipped. [1/min]
    M_s_hold_nm, n_hold_rpm, F_z_hold_n
        Last finite value of each input; NaN while that signal has had none.
        [N·m], [1/min], [N]
    """

    x_c: float
    T_hat_c: float
    n_f_rpm: float = _NAN
    M_s_hold_nm: float = _NAN
    n_hold_rpm: float = _NAN
    F_z_hold_n: float = _NAN

    @classmethod
    def initial(cls, exp: Experiment) -> ObserverState:
        """The start of spec §4: x_{−1} = T̂_{−1} = T_init, nothing seen yet."""
        return cls(x_c=exp.T_init_c, T_hat_c=exp.T_init_c)


@dataclass(frozen=True)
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


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def step(state: ObserverState, M_s_nm: float, n_rpm: float, F_z_n: float, exp: Experiment,
         sample_period_s: float) -> ObserverStep:
    """Advance the observer by one sample (spec §4 steps 1–9); updates *state* in place.

    Parameters
    ----------
    state
        Observer state after step k−1; holds step k's state on return.
    M_s_nm
        Measured spindle torque M_s,k (may be non-finite). [N·m]
    n_rpm
        Measured spindle speed n_k (may be non-finite). [1/min]
    F_z_n
        Measured axial force F_z,k (may be non-finite). [N]
    exp
        Parameters: ``material``, ``tool``, ``twin`` sections.
    sample_period_s
        Sample period T_s. [s]

    Returns
    -------
    ObserverStep
        T̂_k and the step's intermediates and flags.
    """
    M_s, n, F_z = float(M_s_nm), float(n_rpm), float(F_z_n)
    held = False
    if math.isfinite(M_s):
        state.M_s_hold_nm = M_s
    else:
        held = True
    if math.isfinite(n):
        state.n_hold_rpm = n
    else:
        held = True
    if math.isfinite(F_z):
        state.F_z_hold_n = F_z
    else:
        held = True
    mat, tw = exp.material, exp.twin
    T_prev = state.T_hat_c
    saturated_prev = T_prev == mat.T_inf_c or T_prev == mat.T_m_c
    if not (math.isfinite(state.M_s_hold_nm) and math.isfinite(state.n_hold_rpm)
            and math.isfinite(state.F_z_hold_n)):
        return ObserverStep(T_prev, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, False,
                            saturated_prev, False, True)
    M_s, n, F_z = state.M_s_hold_nm, state.n_hold_rpm, state.F_z_hold_n

    # steps 1-3: filtered speed, its derivative, acceleration torque (eq. 10)
    n_f_prev = n if math.isnan(state.n_f_rpm) else state.n_f_rpm
    gain = spindle.speed_filter_gain(sample_period_s, tw.tau_d_s)
    n_f = spindle.filtered_speed_rpm(n_f_prev, n, gain)
    n_dot = spindle.speed_derivative_rpm_per_s(n_f, n_f_prev, sample_period_s)
    M_a = spindle.acceleration_torque_nm(n_dot, tw.inertia_kg_m2)
    # step 4: idle torque (Table A2)
    M_I = spindle.idle_torque_nm(n, tw.idle_torque_table)
    # step 5: process torque at the previous estimate (eqs. 1-8)
    M_p = torque.process_torque_nm(T_prev, n, F_z, mat, exp.tool, tw.friction)
    sens = torque.process_torque_sensitivity_nm_per_k(T_prev, n, F_z, mat, exp.tool,
                                                      tw.friction)
    # steps 6-9: eq. (9), error, clamped PI
    M_hat = M_p + M_a + M_I
    e = M_hat - M_s
    x = _clip(state.x_c + tw.K_i * sample_period_s * e, mat.T_inf_c, mat.T_m_c)
    T_hat = _clip(x + tw.K_p * e, mat.T_inf_c, mat.T_m_c)

    state.n_f_rpm = n_f
    state.x_c = x
    state.T_hat_c = T_hat
    return ObserverStep(
        T_hat, M_p, M_a, M_I, M_hat, e, sens,
        sens < tw.sensitivity_threshold_nm_per_k,
        T_hat == mat.T_inf_c or T_hat == mat.T_m_c,
        held, False,
    )


__all__ = ["ObserverState", "ObserverStep", "step"]
