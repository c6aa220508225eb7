"""The replay loop (fswlog.model.kernel): one source, run as Python and compiled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fswlog import engine
from fswlog.model import kernel, spindle
from fswlog.model.jit import compiled
from fswlog.model.parameters import ReplayParameters
from fswlog.model.state import ReplayState, Slot
from fswlog.params import Controller, Experiment
from fswlog.signals import CONTROLLER_OUTPUTS, REPLAY_SIGNALS

EXP = Experiment(controller=Controller(T_set_c=530.0))
T_S = 0.001


def test_rows_are_the_replay_signals_in_order():
    names = [s.name for s in REPLAY_SIGNALS if s.name != "time_s"]
    assert list(kernel.TWIN_ROWS) + list(kernel.CONTROLLER_ROWS) == [
        n for n in names if n not in CONTROLLER_OUTPUTS] + list(CONTROLLER_OUTPUTS)
    assert [r.name for r in kernel.Row] == list(kernel.TWIN_ROWS + kernel.CONTROLLER_ROWS)
    assert engine.TWIN_OUTPUTS == kernel.TWIN_ROWS
    assert engine.CONTROLLER_OUTPUT_NAMES == kernel.CONTROLLER_ROWS


def _inputs(n: int, seed: int = 3) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    M = 120.0 + rng.normal(0, 3, n)
    speed = 900.0 + rng.normal(0, 5, n)
    F = 8300.0 + rng.normal(0, 40, n)
    M[rng.random(n) < 0.03] = math.nan
    speed[:4] = math.nan  # a skipped lead-in
    n_set = np.full(n, 900.0)
    active = np.arange(n) >= n // 3
    return M, speed, F, n_set, active, np.array([530.0])


def _run(loop, n: int, as_python: bool):
    p = ReplayParameters.from_experiment(EXP, T_S)
    table = EXP.twin.idle_torque_table
    ix, iy = (a.copy() for a in spindle.idle_table_arrays(table))
    isl = spindle.idle_table_slopes(table).copy()
    args = list(_inputs(n))
    state = ReplayState.initial(EXP).to_array()
    out = np.empty((len(kernel.Row), n))
    counts = np.zeros(2, dtype=np.int64)
    if as_python:
        args = [a.tolist() for a in args]
        ix, iy, isl = ix.tolist(), iy.tolist(), isl.tolist()
        state = state.tolist()
        counts = [0, 0]
    loop(*args, tuple(p), ix, iy, isl, state, out, counts, True)
    return out, list(state), list(counts)


def test_compiled_loop_is_the_python_loop_bit_for_bit():
    out_c, state_c, counts_c = _run(compiled(kernel.replay), 3000, as_python=False)
    out_p, state_p, counts_p = _run(kernel.replay, 3000, as_python=True)
    assert np.array_equal(out_c.view(np.int64), out_p.view(np.int64))
    assert np.array_equal(np.array(state_c).view(np.int64), np.array(state_p).view(np.int64))
    assert counts_c == counts_p and counts_c[1] == 4 and counts_c[0] > 0


def test_state_array_round_trip_by_field_name():
    out, state, _ = _run(kernel.replay, 50, as_python=True)
    s = ReplayState.from_array(50, state)
    assert s.bits()[1:] == tuple(np.array(state).view(np.int64).tolist())
    assert s.T_hat_c == state[Slot.T_hat_c] == out[kernel.Row.temperature_hat_replay_c, -1]
    assert s.l1_active_prev is True


@pytest.mark.parametrize("engine_name", engine.ENGINES)
def test_engine_runs_this_loop(engine_name):
    M, speed, F, n_set, active, _ = _inputs(400)
    res = engine.run(engine.ReplayInputs(M, speed, F, spindle_speed_set_rpm=n_set,
                                         controller_active=active), EXP, T_S,
                     controller=True, engine=engine_name)
    out, state, counts = _run(kernel.replay, 400, as_python=True)
    for row in kernel.Row:
        assert np.array_equal(res.outputs[row.name].view(np.int64), out[row].view(np.int64))
    assert res.state.bits() == ReplayState.from_array(400, state).bits()
    assert (res.held_steps, res.skipped_steps) == tuple(counts)
