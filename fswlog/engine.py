"""Step-exact replay engine: the digital twin and PI observer (spec §4) and the L1
controller (spec §5) run over arrays of logged inputs, in one pass or in chunks with the
state carried across.

CONTRACT (shared by the replay command, the simulator and the tests; keep it stable):

    state = ReplayState.initial(exp)                  # fresh start (spec §4 "Start")
    result = run(inputs, exp, sample_period_s,
                 controller=False | True,
                 engine="compiled" | "reference",
                 state=None | state)                    # None means ReplayState.initial(exp)
    result.outputs      -> dict[str, np.ndarray]: canonical replay names from
                           fswlog.signals.REPLAY_SIGNALS (without "time_s"); controller
                           outputs only when controller=True
    result.state        -> ReplayState after the last step (pass it to continue)
    result.held_steps   -> int: steps not skipped that used >= 1 held input
    result.skipped_steps-> int: steps skipped (some input had no finite value yet)

    ReplayInputs(spindle_torque_nm, spindle_speed_rpm, axial_force_n,   # float64 [N], may hold NaN
                 spindle_speed_set_rpm=None,   # logged command n_set,k (controller replay)
                 controller_active=None,       # bool/0-1 per step: controller on at step k
                 temperature_set_c=None)       # r_k per step; None -> exp.controller.T_set_c

    controller_schedule(n_steps, sample_period_s, exp, logged_active=None, step_offset=0)
        -> np.ndarray[bool]: spec §6 (logged signal wins; else t_on <= k*T_s < t_off)

A replay cut into chunks gives the same bits as one pass; the compiled and the reference
engines are compared in the tests.

Details
-------
Engines. Both run the one replay loop :func:`fswlog.model.kernel.replay`, which composes
the step functions :func:`fswlog.model.observer.observer_step` and
:func:`fswlog.model.controller.l1_step` (and through them the equations of
:mod:`fswlog.model.torque` and :mod:`fswlog.model.spindle`). ``engine="reference"`` runs
it as plain Python on Python floats: slow (µs per step), the definition the tests check
the vectors against. ``engine="compiled"`` (the default) runs the same source compiled by
numba (:func:`fswlog.model.jit.compiled`); the two agree bit for bit (docs/model.md).
numba is imported on the first compiled run only, so ``import fswlog.engine`` stays
cheap. The state crosses calls as :class:`~fswlog.model.state.ReplayState` (re-exported
here), the per-run constants as :class:`~fswlog.model.parameters.ReplayParameters`.

Extensions (spec §9). ``exp.twin.substeps`` integrates the observer N times per sample
with the inputs held (``"auto"``: :func:`fswlog.model.stability.resolve_substeps`, N = 1
at 1 kHz with the paper's gains); a ``[calibration]`` adds its torque correction ΔM to
eq. (9) (:mod:`fswlog.model.correction`). Both enter through
:class:`~fswlog.model.parameters.ReplayParameters`; without them the arithmetic is §4.

Outputs. Every output is a float64 array of the input length; flags are 0.0/1.0.
The arrays of one call are rows of one block (views): copy one before mutating it if
the others must stay untouched.

* ``temperature_hat_replay_c`` — T̂_k; on a skipped step T̂_{k−1}.
* ``process_torque_model_nm``, ``acceleration_torque_nm``, ``idle_torque_nm``,
  ``spindle_torque_model_nm``, ``torque_error_nm`` — M_p, M_a, M_I, M̂_s, e; NaN on a
  skipped step.
* ``torque_sensitivity_nm_per_k`` — |∂M_p/∂T| at T̂_{k−1} (the estimate the step's
  model used); NaN on a skipped step.
* ``soft_sensor_ill_conditioned`` — sensitivity < ``exp.twin.sensitivity_threshold_nm_per_k``;
  0 on a skipped step.
* ``observer_saturated`` — T̂_k equals T_∞ or T_m (also on skipped steps, where
  T̂_k = T̂_{k−1}; so the skipped start of a log with T_init = T_∞ shows 1).
* ``input_held``, ``step_skipped`` — spec §4 hold rules, per step.
* with ``controller=True``: ``spindle_speed_set_replay_rpm`` (the command written at
  step k: the controller's while active, the logged command unchanged while inactive),
  ``l1_sigma_hat_rpm`` (σ̂_k), ``l1_predictor_c`` (ŷ_k, the predictor of
  y = T̂ + T_corr used at step k), ``l1_filter_output_rpm`` (u_k before saturation) —
  the three L1 internals are NaN while inactive — and ``controller_active_replay``.

Controller inputs (spec §5, §6). ``spindle_speed_set_rpm`` is required with
``controller=True`` (:class:`~fswlog.errors.InputError` otherwise): it is passed
through while the controller is off and gives u_prev at each first active step — the
last finite command logged before that step (a non-finite logged command is held, as
§4 holds the measured inputs), or the one logged at the step itself when nothing was
logged before (active from step 0). The set point r_k is ``temperature_set_c[k]`` where
that signal is given and finite, else ``exp.controller.T_set_c``; a controller replay
without either raises :class:`~fswlog.errors.ParameterError`. Without
``controller_active`` the schedule is ``t_on ≤ k·T_s < t_off`` with k counted from the
start of the whole replay (``state.step`` carries it across chunks); ``t_on_s = None``
means on from the first step, ``t_off_s = None`` never off.

Per-step use. A closed-loop simulator calls :func:`run` with length-1 (or short)
inputs and passes ``result.state`` back in. The compiled engine costs about
10–20 µs per call then (numba dispatch, one output block, state packing); per-run
constants are cached per experiment object and sample period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .errors import InputError, ParameterError
from .model import kernel as _kernel
from .model import spindle as _spindle
from .model.jit import compiled
from .model.parameters import ReplayParameters
from .model.state import ReplayState
from .params import Experiment

ENGINES = ("compiled", "reference")

#: Twin outputs in the kernel's row order (every replay signal except time and controller).
TWIN_OUTPUTS: tuple[str, ...] = _kernel.TWIN_ROWS
#: Controller outputs, in the kernel's row order.
CONTROLLER_OUTPUT_NAMES: tuple[str, ...] = _kernel.CONTROLLER_ROWS

_NAN = math.nan


# --- inputs ----------------------------------------------------------------------------


def _as_float_array(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(f"replay input {name!r} is not numeric: {err}") from err
    if arr.ndim != 1:
        raise InputError(f"replay input {name!r} must be one-dimensional, got shape "
                         f"{arr.shape}")
    if not arr.flags.writeable:  # keep the compiled kernel at one type signature
        arr = arr.copy()
    return arr


@dataclass(frozen=True)
class ReplayInputs:
    """Logged inputs of a replay, one value per base-clock step (units of
    :data:`fswlog.signals.LOG_SIGNALS`).

    Parameters
    ----------
    spindle_torque_nm
        Measured spindle torque M_s (magnitude; NaN where missing). [N·m]
    spindle_speed_rpm
        Measured spindle speed n (magnitude). [1/min]
    axial_force_n
        Measured axial force F_z (magnitude). [N]
    spindle_speed_set_rpm
        Logged speed command n_set,k; required for a controller replay. [1/min]
    controller_active
        Controller on at step k (bool or 0/1; only exactly 1 counts as on). If absent,
        the schedule comes from ``exp.controller.t_on_s``/``t_off_s``.
    temperature_set_c
        Set point r_k; where absent or non-finite, ``exp.controller.T_set_c``. [°C]

    All arrays are converted to C-contiguous float64 (``controller_active`` to bool)
    and must have the same length; otherwise :class:`~fswlog.errors.InputError`.
    """

    spindle_torque_nm: np.ndarray
    spindle_speed_rpm: np.ndarray
    axial_force_n: np.ndarray
    spindle_speed_set_rpm: np.ndarray | None = None
    controller_active: np.ndarray | None = None
    temperature_set_c: np.ndarray | None = None

    def __post_init__(self) -> None:
        n_steps = None
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if f.name == "controller_active":
                arr = _active_array(value, f.name)
            else:
                arr = _as_float_array(f.name, value)
            if n_steps is None:
                n_steps = arr.shape[0]
            elif arr.shape[0] != n_steps:
                raise InputError(f"replay input {f.name!r} has {arr.shape[0]} samples, "
                                 f"spindle_torque_nm has {n_steps}")
            object.__setattr__(self, f.name, arr)

    def __len__(self) -> int:
        return int(self.spindle_torque_nm.shape[0])


def _active_array(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1:
        raise InputError(f"replay input {name!r} must be one-dimensional, got shape "
                         f"{arr.shape}")
    if arr.dtype == np.bool_:
        arr = np.ascontiguousarray(arr)
        return arr if arr.flags.writeable else arr.copy()
    try:
        return np.ascontiguousarray(arr.astype(np.float64) == 1.0)
    except (TypeError, ValueError) as err:
        raise InputError(f"replay input {name!r} must be bool or 0/1: {err}") from err


@dataclass(frozen=True)
class ReplayResult:
    """Result of :func:`run`.

    Attributes
    ----------
    outputs
        Canonical replay signal name → float64 array (one value per input step).
    state
        State after the last step; pass it to the next :func:`run` to continue.
    held_steps
        Steps of this call that were not skipped but used at least one held input.
    skipped_steps
        Steps of this call that were skipped (some input had no finite value yet).
    """

    outputs: dict[str, np.ndarray]
    state: ReplayState
    held_steps: int
    skipped_steps: int


# --- schedule and set point ------------------------------------------------------------


def controller_schedule(n_steps: int, sample_period_s: float, exp: Experiment,
                        logged_active: Any = None, step_offset: int = 0) -> np.ndarray:
    """When the controller is on (spec §6).

    Parameters
    ----------
    n_steps
        Number of steps.
    sample_period_s
        Sample period T_s. [s]
    exp
        Uses ``exp.controller.t_on_s`` and ``t_off_s`` [s] when there is no logged signal.
    logged_active
        The log's ``controller_active`` signal, if it has one: it wins; the controller
        is on where it is exactly 1 (or True).
    step_offset
        Index k of the first step (for a chunk of a longer replay).

    Returns
    -------
    bool array of length *n_steps*: on at step k ⇔ logged 1, or (no log signal)
    t_on ≤ k·T_s < t_off with t_k = k·T_s. ``t_on_s = None`` means on from the first
    step, ``t_off_s = None`` means never off.
    """
    if logged_active is not None:
        arr = _active_array(logged_active, "controller_active")
        if arr.shape[0] != n_steps:
            raise InputError(f"controller_active has {arr.shape[0]} samples, expected "
                             f"{n_steps}")
        return arr.copy()
    T_s = _check_period(sample_period_s)
    ctl = exp.controller
    # t_k = k·T_s is non-decreasing in k, so "on" is one run of steps [k_on, k_off)
    k_on = 0 if ctl.t_on_s is None else _first_step_at(ctl.t_on_s, T_s)
    on = np.zeros(n_steps, dtype=bool)
    lo = min(max(k_on - step_offset, 0), n_steps)
    if ctl.t_off_s is None:
        on[lo:] = True
    else:
        hi = min(max(_first_step_at(ctl.t_off_s, T_s) - step_offset, 0), n_steps)
        on[lo:hi] = True
    return on


def _first_step_at(t_s: float, T_s: float) -> int:
    """Smallest k ≥ 0 with k·T_s ≥ t_s, evaluated exactly as the float product k·T_s."""
    if t_s <= 0.0:
        return 0
    k = max(math.ceil(t_s / T_s), 0)
    while k > 0 and (k - 1) * T_s >= t_s:
        k -= 1
    while k * T_s < t_s:
        k += 1
    return k


def _set_points(inputs: ReplayInputs, exp: Experiment, active: np.ndarray,
                step_offset: int) -> np.ndarray:
    fallback = exp.controller.T_set_c
    logged = inputs.temperature_set_c
    if logged is None:
        if fallback is None:
            raise ParameterError(
                "controller replay needs a temperature set point: the inputs have no "
                "temperature_set_c signal and [controller] T_set_c is not set",
                where="[controller] T_set_c")
        return np.array([float(fallback)])  # one value for every step
    r = np.where(np.isfinite(logged), logged, _NAN if fallback is None else float(fallback))
    bad = active & ~np.isfinite(r)
    if bad.any():
        k = step_offset + int(np.argmax(bad))
        raise ParameterError(
            f"controller active at step {k} without a temperature set point "
            "(temperature_set_c is not finite there and [controller] T_set_c is not set)",
            where="[controller] T_set_c")
    return r


def _check_u_prev(n_set: np.ndarray, active: np.ndarray, state: ReplayState) -> None:
    """u_prev must exist at every first active step (spec §5)."""
    if math.isfinite(state.n_set_hold_rpm) or not active.any():
        return
    before = np.empty_like(active)
    before[0] = state.l1_active_prev
    before[1:] = active[:-1]
    starts = np.flatnonzero(active & ~before)
    if starts.size == 0:
        return
    finite = np.isfinite(n_set)
    first_finite = int(np.argmax(finite)) if finite.any() else n_set.shape[0]
    if starts[0] < first_finite:
        raise InputError(
            f"controller switches on at step {state.step + int(starts[0])} but no finite "
            "spindle_speed_set_rpm was logged at or before it (bumpless start needs "
            "u_prev, spec §5)")


def _check_period(sample_period_s: float) -> float:
    try:
        T_s = float(sample_period_s)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"sample period must be a number, got {sample_period_s!r}",
                             where="sample_period_s") from err
    if not (math.isfinite(T_s) and T_s > 0.0):
        raise ParameterError(f"sample period must be finite and > 0, got {sample_period_s!r}",
                             where="sample_period_s")
    return T_s


# --- run ------------------------------------------------------------------------------


def run(inputs: ReplayInputs, exp: Experiment, sample_period_s: float, *,
        controller: bool = False, engine: str = "compiled",
        state: ReplayState | None = None) -> ReplayResult:
    """Replay the twin (spec §4) and, with *controller*, the L1 controller (§5, §6).

    Parameters
    ----------
    inputs
        Logged inputs of the steps to replay.
    exp
        Experiment parameters (material, tool, twin, controller sections).
    sample_period_s
        Nominal sample period T_s of the real-time system. [s]
    controller
        Also replay the controller (needs ``inputs.spindle_speed_set_rpm`` and a set
        point).
    engine
        ``"compiled"`` (numba kernel, default) or ``"reference"`` (plain Python).
    state
        State after the previous chunk; ``None`` starts fresh
        (:meth:`ReplayState.initial`).

    Returns
    -------
    ReplayResult

    Raises
    ------
    ParameterError
        Bad sample period or engine name; controller replay without a set point.
    InputError
        Inputs of unequal length; controller replay without a logged speed command or
        switched on before any command was logged.
    """
    T_s = _check_period(sample_period_s)
    if engine not in ENGINES:
        raise ParameterError(f"unknown engine {engine!r}; expected one of "
                             f"{', '.join(repr(e) for e in ENGINES)}", where="engine")
    if state is None:
        state = ReplayState.initial(exp)
    n_steps = len(inputs)
    active = r = n_set = None
    if controller:
        n_set = inputs.spindle_speed_set_rpm
        if n_set is None:
            raise InputError("controller replay needs the logged speed command "
                             "spindle_speed_set_rpm (passed through while the controller "
                             "is off, u_prev at switch-on)")
        active = controller_schedule(n_steps, T_s, exp, inputs.controller_active,
                                     step_offset=state.step)
        r = _set_points(inputs, exp, active, state.step)
        _check_u_prev(n_set, active, state)
    if engine == "compiled":
        return _run_compiled(inputs, exp, T_s, state, n_set, active, r)
    return _run_reference(inputs, exp, T_s, state, n_set, active, r)


# --- the two engines: one loop (fswlog.model.kernel.replay), compiled or as Python ------

_EMPTY_F = np.empty(0, dtype=np.float64)
_EMPTY_B = np.empty(0, dtype=np.bool_)
# (exp, T_s) -> (parameters, idle_x, idle_y, idle_s); identity-keyed (Experiment is frozen)
_param_cache: list[tuple[Experiment, float, tuple[tuple[float, ...], np.ndarray, np.ndarray,
                                                  np.ndarray]]] = []


def _kernel_parameters(exp: Experiment, T_s: float) -> tuple[tuple[float, ...], np.ndarray,
                                                             np.ndarray, np.ndarray]:
    """(constants, idle_x, idle_y, idle_s) of one run, cached per experiment object; the
    constants are ``tuple(ReplayParameters)``, a plain tuple (numba dispatches on it fast)."""
    for e, ts, arrays in _param_cache:
        if e is exp and ts == T_s:
            return arrays
    table = exp.twin.idle_torque_table
    ix, iy = _spindle.idle_table_arrays(table)
    arrays = (tuple(ReplayParameters.from_experiment(exp, T_s)),
              ix.copy(), iy.copy(),  # writable: one numba signature
              _spindle.idle_table_slopes(table).copy())
    _param_cache.insert(0, (exp, T_s, arrays))
    del _param_cache[8:]
    return arrays


def _run_compiled(inputs: ReplayInputs, exp: Experiment, T_s: float, state: ReplayState,
                  n_set: np.ndarray | None, active: np.ndarray | None,
                  r: np.ndarray | None) -> ReplayResult:
    p, idle_x, idle_y, idle_s = _kernel_parameters(exp, T_s)
    with_controller = active is not None
    n_steps = len(inputs)
    names = TWIN_OUTPUTS + CONTROLLER_OUTPUT_NAMES if with_controller else TWIN_OUTPUTS
    st = state.to_array()
    out = np.empty((len(names), n_steps), dtype=np.float64)
    counts = np.zeros(2, dtype=np.int64)
    compiled(_kernel.replay)(
        inputs.spindle_torque_nm, inputs.spindle_speed_rpm, inputs.axial_force_n,
        _EMPTY_F if n_set is None else n_set, _EMPTY_B if active is None else active,
        _EMPTY_F if r is None else r, p, idle_x, idle_y, idle_s, st, out, counts,
        with_controller)
    new_state = ReplayState.from_array(state.step + n_steps, st)
    outputs = dict(zip(names, out, strict=True))
    return ReplayResult(outputs, new_state, int(counts[0]), int(counts[1]))


def _run_reference(inputs: ReplayInputs, exp: Experiment, T_s: float, state: ReplayState,
                   n_set: np.ndarray | None, active: np.ndarray | None,
                   r: np.ndarray | None) -> ReplayResult:
    p, idle_x, idle_y, idle_s = _kernel_parameters(exp, T_s)
    with_controller = active is not None
    n_steps = len(inputs)
    names = TWIN_OUTPUTS + CONTROLLER_OUTPUT_NAMES if with_controller else TWIN_OUTPUTS
    st = state.to_list()
    out = np.empty((len(names), n_steps), dtype=np.float64)
    counts = [0, 0]
    # Python floats and lists throughout: CPython's arithmetic and libm, not NumPy scalars
    _kernel.replay(
        inputs.spindle_torque_nm.tolist(), inputs.spindle_speed_rpm.tolist(),
        inputs.axial_force_n.tolist(), [] if n_set is None else n_set.tolist(),
        [] if active is None else active.tolist(), [] if r is None else r.tolist(),
        p, idle_x.tolist(), idle_y.tolist(), idle_s.tolist(), st, out, counts,
        with_controller)
    new_state = ReplayState.from_array(state.step + n_steps, st)
    return ReplayResult(dict(zip(names, out, strict=True)), new_state, counts[0], counts[1])


__all__ = [
    "ENGINES",
    "TWIN_OUTPUTS",
    "CONTROLLER_OUTPUT_NAMES",
    "ReplayInputs",
    "ReplayState",
    "ReplayResult",
    "run",
    "controller_schedule",
]
