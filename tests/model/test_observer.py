"""PI observer (spec §4): hold and skip rules, sign, clamps, steady state."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fswlog import engine
from fswlog.model import observer, spindle, torque
from fswlog.params import ALLOY_TABLE, Experiment, ExperimentInfo, Material, Twin

EXP = Experiment()
T_S = 0.001
NAN, INF = math.nan, math.inf


def measured_torque(exp: Experiment, T_c: float, n: float, F: float) -> float:
    """Spindle torque a process at T_c would show at constant speed (M_a = 0)."""
    return (torque.process_torque_nm(T_c, n, F, exp.material, exp.tool, exp.twin.friction)
            + spindle.idle_torque_nm(n, exp.twin.idle_torque_table))


M_S = measured_torque(EXP, 450.0, 1000.0, 8300.0)
#: Hand-made case: step 0 is skipped (no torque seen yet); steps 1, 2 and 4 use held
#: values; the held values equal the finite ones, so steps 1-5 must equal a clean run.
HAND = [
    (NAN, 1000.0, 8300.0),
    (M_S, NAN, 8300.0),
    (NAN, NAN, NAN),
    (M_S, 1000.0, 8300.0),
    (INF, 1000.0, -INF),
    (M_S, 1000.0, 8300.0),
]


def run_reference_steps(exp, rows):
    state = engine.ReplayState.initial(exp)
    steps = []
    for row in rows:
        state, s = observer.step(state, *row, exp, T_S)
        steps.append(s)
    return state, steps


def test_hand_made_hold_and_skip_case_reference():
    state, steps = run_reference_steps(EXP, HAND)
    assert [s.skipped for s in steps] == [True, False, False, False, False, False]
    assert [s.held for s in steps] == [False, True, True, False, True, False]
    first = steps[0]
    assert first.T_hat_c == EXP.T_init_c == 25.0
    assert all(math.isnan(v) for v in (first.M_p_nm, first.M_a_nm, first.M_I_nm,
                                       first.M_s_model_nm, first.e_nm,
                                       first.sensitivity_nm_per_k))
    assert not first.ill_conditioned and first.saturated
    # n_f starts at the (held) speed of the first step that is not skipped: ṅ = 0 there
    assert steps[1].M_a_nm == 0.0
    _, clean = run_reference_steps(EXP, [(M_S, 1000.0, 8300.0)] * 5)
    assert [dataclasses.replace(s, held=False) for s in steps[1:]] == clean
    assert state.M_s_hold_nm == M_S and state.F_z_hold_n == 8300.0


@pytest.mark.parametrize("engine_name", engine.ENGINES)
def test_hand_made_hold_and_skip_case_engine(engine_name):
    cols = list(zip(*HAND, strict=True))
    res = engine.run(engine.ReplayInputs(*cols), EXP, T_S, engine=engine_name)
    assert res.skipped_steps == 1 and res.held_steps == 3
    out = res.outputs
    assert out["step_skipped"].tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert out["input_held"].tolist() == [0.0, 1.0, 1.0, 0.0, 1.0, 0.0]
    assert out["soft_sensor_ill_conditioned"][0] == 0.0
    assert out["observer_saturated"][0] == 1.0
    assert np.isnan(out["torque_sensitivity_nm_per_k"][0])
    clean = engine.run(engine.ReplayInputs([M_S] * 5, [1000.0] * 5, [8300.0] * 5), EXP, T_S,
                       engine=engine_name).outputs
    for name in engine.TWIN_OUTPUTS:
        if name in ("input_held", "step_skipped"):
            continue
        assert np.array_equal(out[name][1:], clean[name]), name


@pytest.mark.parametrize("engine_name", engine.ENGINES)
def test_skip_until_every_signal_was_seen(engine_name):
    M = [NAN, 50.0, 50.0, 50.0, 50.0]
    n = [1000.0, NAN, 1000.0, NAN, 1000.0]
    F = [NAN, NAN, NAN, 8000.0, 8000.0]
    res = engine.run(engine.ReplayInputs(M, n, F), EXP, T_S, engine=engine_name)
    assert res.outputs["step_skipped"].tolist() == [1.0, 1.0, 1.0, 0.0, 0.0]
    assert res.outputs["input_held"].tolist() == [0.0, 0.0, 0.0, 1.0, 0.0]
    assert (res.skipped_steps, res.held_steps) == (3, 1)
    assert res.outputs["temperature_hat_replay_c"][:3].tolist() == [25.0, 25.0, 25.0]
    assert np.all(np.isnan(res.outputs["process_torque_model_nm"][:3]))
    assert res.state.started and res.state.n_f_rpm == 1000.0
    # everything non-finite, from the start: all skipped, the state stays at the start
    res = engine.run(engine.ReplayInputs([NAN] * 3, [NAN] * 3, [NAN] * 3), EXP, T_S,
                     engine=engine_name)
    assert res.skipped_steps == 3 and res.held_steps == 0
    assert res.state.bits() == dataclasses.replace(
        engine.ReplayState.initial(EXP), step=3).bits()
    assert not res.state.started and not res.state.M_s_seen


def test_sign_model_above_measured_raises_the_estimate():
    state = engine.ReplayState.initial(EXP)
    _, s = observer.step(state, 10.0, 1000.0, 8300.0, EXP, T_S)  # model (~410 N·m) ≫ 10
    assert s.e_nm > 0.0 and s.T_hat_c > EXP.T_init_c
    _, s = observer.step(state, 1e4, 1000.0, 8300.0, EXP, T_S)  # measured ≫ model: too hot
    assert s.e_nm < 0.0 and s.T_hat_c == EXP.material.T_inf_c and s.saturated


@pytest.mark.parametrize("engine_name", engine.ENGINES)
def test_clamps_at_melting_temperature(engine_name):
    idle = spindle.idle_torque_nm(1000.0, EXP.twin.idle_torque_table)
    N = 200
    res = engine.run(engine.ReplayInputs([idle] * N, [1000.0] * N, [8300.0] * N), EXP, T_S,
                     engine=engine_name)
    T = res.outputs["temperature_hat_replay_c"]
    assert T.max() == EXP.material.T_m_c
    assert res.outputs["observer_saturated"][-1] == 1.0
    assert res.state.x_c <= EXP.material.T_m_c
    # at T̂ = T_m the model torque is zero and the sensitivity is reported as 0
    assert res.outputs["process_torque_model_nm"][-1] == 0.0
    assert res.outputs["torque_sensitivity_nm_per_k"][-1] == 0.0
    assert res.outputs["soft_sensor_ill_conditioned"][-1] == 1.0


@pytest.mark.parametrize("alloy", list(ALLOY_TABLE))
@pytest.mark.parametrize("T_true", [300.0, 450.0, 560.0])
def test_converges_to_constant_input_steady_state(alloy, T_true):
    exp = Experiment(experiment=ExperimentInfo(alloy=alloy),
                     material=Material(**ALLOY_TABLE[alloy]), twin=Twin())
    M = measured_torque(exp, T_true, 1200.0, 7800.0)
    N = 3000
    res = engine.run(engine.ReplayInputs([M] * N, [1200.0] * N, [7800.0] * N), exp, T_S)
    out = res.outputs
    assert out["temperature_hat_replay_c"][-1] == pytest.approx(T_true, abs=1e-9)
    assert abs(out["torque_error_nm"][-1]) < 1e-9
    assert np.all(out["acceleration_torque_nm"] == 0.0)
    assert res.state.x_c == pytest.approx(T_true, abs=1e-9)
    # and the sensitivity there is the analytic one at the converged estimate
    assert out["torque_sensitivity_nm_per_k"][-1] == pytest.approx(
        torque.process_torque_sensitivity_nm_per_k(T_true, 1200.0, 7800.0, exp.material,
                                                   exp.tool), rel=1e-6)


def test_step_model_uses_previous_estimate():
    """M_p,k is evaluated at T̂_{k−1} (no algebraic loop)."""
    exp = dataclasses.replace(EXP, twin=Twin(T_init_c=400.0))
    state = engine.ReplayState.initial(exp)
    state, s = observer.step(state, 150.0, 1000.0, 8300.0, exp, T_S)
    assert s.M_p_nm == torque.process_torque_nm(400.0, 1000.0, 8300.0, exp.material, exp.tool)
    state, s2 = observer.step(state, 150.0, 1000.0, 8300.0, exp, T_S)
    assert s2.M_p_nm == torque.process_torque_nm(s.T_hat_c, 1000.0, 8300.0, exp.material,
                                                 exp.tool)
