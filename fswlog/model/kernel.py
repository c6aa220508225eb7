"""The replay loop: spec §4 (twin + observer) and optionally §5/§6 (L1 controller) over
all samples, in one function that runs two ways.

:func:`replay` is plain Python over arrays. The reference engine runs it as it is (on
lists of Python floats, so every operation is CPython's and the C library's); the
compiled engine runs the same source through :func:`fswlog.model.jit.compiled`, which
inlines the step functions (:func:`~fswlog.model.observer.observer_step`,
:func:`~fswlog.model.controller.l1_step` and the equations they call) with numba. Both
perform the same IEEE operations in the same order and call the same libm (numba lowers
``math.log``/``math.tanh``/``**`` to it, as CPython does); no fastmath. Exponents
(m, j, 1/j) stay run-time values: a compile-time ``x ** 2.0`` would be turned into
``x*x`` by LLVM, which differs from libm's ``pow`` in the last bit.

This module knows nothing about logs: the engine owns the mapping of signals to the
rows of :data:`Row` and the state array (:data:`~fswlog.model.state.Slot`).
"""

from __future__ import annotations

from typing import Any

from ..signals import CONTROLLER_OUTPUTS, REPLAY_SIGNALS
from .controller import l1_step
from .observer import observer_step
from .parameters import ReplayParameters
from .state import Slot, index_enum

#: Twin outputs (every replay signal except time and the controller's), in row order.
TWIN_ROWS: tuple[str, ...] = tuple(
    s.name for s in REPLAY_SIGNALS if s.name != "time_s" and s.name not in CONTROLLER_OUTPUTS)
#: Controller outputs, in row order after :data:`TWIN_ROWS`.
CONTROLLER_ROWS: tuple[str, ...] = tuple(CONTROLLER_OUTPUTS)

#: Row of each output signal in the output block (members generated from the signal
#: names, so a type checker cannot know them: Any).
Row: Any = index_enum("Row", TWIN_ROWS + CONTROLLER_ROWS, __name__)


def replay(M_s: Any, n: Any, F_z: Any, n_set_log: Any, active: Any, r: Any,
           constants: tuple[float, ...],
           idle_x: Any, idle_y: Any, idle_s: Any, state: Any, out: Any, counts: Any,
           with_controller: bool) -> None:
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
    constants : tuple of float
        ``tuple(ReplayParameters)``: the per-run constants as a plain tuple, which numba
        dispatches on fast; the loop turns it back into the record.
    idle_x, idle_y, idle_s
        Idle-torque table: speeds [1/min], torques [N·m], segment slopes [N·m·min].
    state : float64[len(Slot)]
        :meth:`~fswlog.model.state.ReplayState.to_array` of the previous chunk;
        overwritten with the state after the last step.
    out : float64[11 or 16, N]
        Output rows (:data:`Row`), overwritten.
    counts : int64[2]
        Set to (held steps, skipped steps) of this call.
    with_controller
        Also run the controller (rows of :data:`CONTROLLER_ROWS`).
    """
    p = ReplayParameters(*constants)
    x = state[Slot.x_c]
    T_hat = state[Slot.T_hat_c]
    n_f = state[Slot.n_f_rpm]
    hold_M = state[Slot.M_s_hold_nm]
    hold_n = state[Slot.n_hold_rpm]
    hold_F = state[Slot.F_z_hold_n]
    active_prev = state[Slot.l1_active_prev] != 0.0
    y_hat = state[Slot.l1_y_hat_c]
    sigma = state[Slot.l1_sigma_hat_rpm]
    s1 = state[Slot.l1_s1]
    s2 = state[Slot.l1_s2]
    n_set_hold = state[Slot.n_set_hold_rpm]
    T_inf = p.T_inf_c
    T_m = p.T_m_c
    threshold = p.threshold
    seg = 0
    r_step = 1 if len(r) > 1 else 0
    held_count = 0
    skipped_count = 0
    for k in range(len(M_s)):
        (x, T_hat, n_f, hold_M, hold_n, hold_F, seg, M_p, M_a, M_I, M_hat, e, sens, held,
         skipped) = observer_step(p, idle_x, idle_y, idle_s, seg, x, T_hat, n_f, hold_M,
                                  hold_n, hold_F, M_s[k], n[k], F_z[k])
        if skipped:
            skipped_count += 1
        elif held:
            held_count += 1
        out[Row.temperature_hat_replay_c, k] = T_hat
        out[Row.process_torque_model_nm, k] = M_p
        out[Row.acceleration_torque_nm, k] = M_a
        out[Row.idle_torque_nm, k] = M_I
        out[Row.spindle_torque_model_nm, k] = M_hat
        out[Row.torque_error_nm, k] = e
        out[Row.torque_sensitivity_nm_per_k, k] = sens
        out[Row.soft_sensor_ill_conditioned, k] = 1.0 if sens < threshold else 0.0
        out[Row.observer_saturated, k] = 1.0 if (T_hat == T_inf or T_hat == T_m) else 0.0
        out[Row.input_held, k] = 1.0 if held else 0.0
        out[Row.step_skipped, k] = 1.0 if skipped else 0.0
        if with_controller:
            on = active[k]
            (active_prev, y_hat, sigma, s1, s2, n_set_hold, n_set, sigma_k, y_hat_k,
             u) = l1_step(p, on, active_prev, y_hat, sigma, s1, s2, n_set_hold, T_hat,
                          r[k * r_step], n_set_log[k])
            out[Row.spindle_speed_set_replay_rpm, k] = n_set
            out[Row.l1_sigma_hat_rpm, k] = sigma_k
            out[Row.l1_predictor_c, k] = y_hat_k
            out[Row.l1_filter_output_rpm, k] = u
            out[Row.controller_active_replay, k] = 1.0 if on else 0.0
    state[Slot.x_c] = x
    state[Slot.T_hat_c] = T_hat
    state[Slot.n_f_rpm] = n_f
    state[Slot.M_s_hold_nm] = hold_M
    state[Slot.n_hold_rpm] = hold_n
    state[Slot.F_z_hold_n] = hold_F
    state[Slot.l1_active_prev] = 1.0 if active_prev else 0.0
    state[Slot.l1_y_hat_c] = y_hat
    state[Slot.l1_sigma_hat_rpm] = sigma
    state[Slot.l1_s1] = s1
    state[Slot.l1_s2] = s2
    state[Slot.n_set_hold_rpm] = n_set_hold
    counts[0] = held_count
    counts[1] = skipped_count


__all__ = ["TWIN_ROWS", "CONTROLLER_ROWS", "Row", "replay"]
