"""Replay engine (fswlog.engine): the contract, chunking, determinism, compiled versus
reference, the controller schedule (spec §6) and the error paths."""

from __future__ import annotations

import copy
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fswlog import engine
from fswlog.errors import InputError, ParameterError
from fswlog.model import spindle, torque
from fswlog.params import (
    ALLOY_TABLE,
    Controller,
    Experiment,
    ExperimentInfo,
    Material,
    Twin,
)
from fswlog.signals import CONTROLLER_OUTPUTS, REPLAY_SIGNALS

T_S = 0.001
EXP = dataclasses.replace(Experiment(), controller=Controller(T_set_c=530.0, t_on_s=0.05))


def exp_for(alloy: str = "EN AW-6082-T6", friction: str = "seed", **controller) -> Experiment:
    return Experiment(experiment=ExperimentInfo(alloy=alloy),
                      material=Material(**ALLOY_TABLE[alloy]), twin=Twin(friction=friction),
                      controller=Controller(**{"T_set_c": 530.0, **controller}))


def make_log(seed: int, n: int, exp: Experiment, nan_frac: float = 0.02,
             lead_nan: int = 0, logged_active: bool = True,
             logged_set_point: bool = False) -> engine.ReplayInputs:
    """A noisy weld-like log: speed steps, force noise, torque of a drifting temperature,
    scattered NaN (and a NaN lead-in on the torque, so the first steps are skipped)."""
    rng = np.random.default_rng(seed)
    n_rpm = np.abs(np.repeat(rng.uniform(300, 2500, n // 50 + 1), 50)[:n]
                   + rng.normal(0, 5, n))
    F = np.abs(rng.uniform(2000, 11000) + rng.normal(0, 200, n))
    T = np.clip(rng.uniform(250, 560) + np.cumsum(rng.normal(0, 0.5, n)), 30, 580)
    M = (torque.process_torque_nm(T, n_rpm, F, exp.material, exp.tool, exp.twin.friction)
         + spindle.idle_torque_nm(n_rpm, exp.twin.idle_torque_table) + rng.normal(0, 2, n))
    for a in (M, n_rpm, F):
        a[rng.random(n) < nan_frac] = np.nan
    M[:lead_nan] = np.nan
    n_set = np.where(rng.random(n) < nan_frac, np.nan, np.round(n_rpm, -1))
    n_set[0] = 1000.0  # the operator's command is logged from row 0 (bumpless start needs it)
    active = None
    if logged_active:
        edges = np.sort(rng.integers(0, n + 1, 4))
        k = np.arange(n)
        active = ((k >= edges[0]) & (k < edges[1])) | ((k >= edges[2]) & (k < edges[3]))
    r = None
    if logged_set_point:
        r = np.where(rng.random(n) < 0.05, np.nan, 500.0 + 10.0 * np.sin(np.arange(n) / 40))
    return engine.ReplayInputs(M, n_rpm, F, spindle_speed_set_rpm=n_set,
                               controller_active=active, temperature_set_c=r)


def sliced(inputs: engine.ReplayInputs, a: int, b: int) -> engine.ReplayInputs:
    kw = {f.name: None if getattr(inputs, f.name) is None else getattr(inputs, f.name)[a:b]
          for f in dataclasses.fields(inputs)}
    return engine.ReplayInputs(**kw)


def run_chunked(inputs, exp, cuts, **kw) -> tuple[dict, engine.ReplayResult, int, int]:
    state = None
    parts: dict[str, list[np.ndarray]] = {}
    held = skipped = 0
    res = None
    bounds = [0, *sorted(set(cuts)), len(inputs)]
    for a, b in zip(bounds, bounds[1:], strict=False):
        res = engine.run(sliced(inputs, a, b), exp, T_S, state=state, **kw)
        state = res.state
        held += res.held_steps
        skipped += res.skipped_steps
        for name, arr in res.outputs.items():
            parts.setdefault(name, []).append(arr)
    assert res is not None
    return {k: np.concatenate(v) for k, v in parts.items()}, res, held, skipped


def assert_same_bits(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].dtype == np.float64, name
        assert np.array_equal(a[name].view(np.int64), b[name].view(np.int64)), name


# --- contract -------------------------------------------------------------------------


def test_output_names_follow_the_signal_table():
    inputs = make_log(1, 300, EXP)
    twin = engine.run(inputs, EXP, T_S).outputs
    names = [s.name for s in REPLAY_SIGNALS if s.name != "time_s"]
    assert list(twin) == [n for n in names if n not in CONTROLLER_OUTPUTS]
    full = engine.run(inputs, EXP, T_S, controller=True).outputs
    assert list(full) == names
    for name, arr in full.items():
        assert arr.shape == (300,) and arr.dtype == np.float64, name
    for flag in ("soft_sensor_ill_conditioned", "observer_saturated", "input_held",
                 "step_skipped", "controller_active_replay"):
        assert set(np.unique(full[flag])) <= {0.0, 1.0}, flag


def test_counts_match_flags_and_state_advances():
    inputs = make_log(2, 500, EXP, nan_frac=0.05, lead_nan=7)
    res = engine.run(inputs, EXP, T_S)
    assert res.skipped_steps == int(res.outputs["step_skipped"].sum()) >= 7
    assert res.held_steps == int(res.outputs["input_held"].sum()) > 0
    assert res.state.step == 500
    assert res.state.T_hat_c == res.outputs["temperature_hat_replay_c"][-1]


def test_state_is_immutable_and_copyable():
    state = engine.ReplayState.initial(EXP)
    assert (state.step, state.x_c, state.T_hat_c) == (0, 25.0, 25.0)
    assert not (state.started or state.M_s_seen or state.n_seen or state.F_z_seen)
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.x_c = 1.0  # type: ignore[misc]
    res = engine.run(make_log(3, 200, EXP), EXP, T_S, controller=True)
    s = res.state
    assert copy.deepcopy(s).bits() == copy.copy(s).bits() == s.copy().bits() == s.bits()
    start = dataclasses.replace(EXP, twin=Twin(T_init_c=300.0))
    assert engine.ReplayState.initial(start).T_hat_c == 300.0


def test_empty_input():
    res = engine.run(engine.ReplayInputs([], [], [], spindle_speed_set_rpm=[]), EXP, T_S,
                     controller=True)
    assert all(a.shape == (0,) for a in res.outputs.values())
    assert res.state.bits() == engine.ReplayState.initial(EXP).bits()


def test_import_does_not_load_numba():
    code = "import sys, fswlog.engine; assert 'numba' not in sys.modules, 'numba imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


# --- chunking and determinism -----------------------------------------------------------

CHUNK_SETTINGS = settings(max_examples=40, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])


@CHUNK_SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1, 400),
       cuts=st.lists(st.integers(0, 400), max_size=8), lead_nan=st.integers(0, 30),
       controller=st.booleans(), logged_active=st.booleans(),
       logged_set_point=st.booleans())
@example(seed=0, n=50, cuts=list(range(1, 50)), lead_nan=5, controller=True,
         logged_active=False, logged_set_point=False)  # length-1 chunks, simulator style
def test_chunked_equals_one_pass_compiled(seed, n, cuts, lead_nan, controller, logged_active,
                                          logged_set_point):
    inputs = make_log(seed, n, EXP, lead_nan=lead_nan, logged_active=logged_active,
                      logged_set_point=logged_set_point)
    cuts = [c for c in cuts if c < n]
    whole = engine.run(inputs, EXP, T_S, controller=controller)
    parts, last, held, skipped = run_chunked(inputs, EXP, cuts, controller=controller)
    assert_same_bits(parts, whole.outputs)
    assert last.state.bits() == whole.state.bits()
    assert (held, skipped) == (whole.held_steps, whole.skipped_steps)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1, 120),
       cuts=st.lists(st.integers(0, 120), max_size=5), controller=st.booleans())
def test_chunked_equals_one_pass_reference(seed, n, cuts, controller):
    inputs = make_log(seed, n, EXP, lead_nan=3)
    cuts = [c for c in cuts if c < n]
    whole = engine.run(inputs, EXP, T_S, controller=controller, engine="reference")
    parts, last, _, _ = run_chunked(inputs, EXP, cuts, controller=controller,
                                    engine="reference")
    assert_same_bits(parts, whole.outputs)
    assert last.state.bits() == whole.state.bits()


@pytest.mark.parametrize("engine_name", engine.ENGINES)
def test_same_input_twice_gives_the_same_bits(engine_name):
    inputs = make_log(4, 600, EXP, lead_nan=4)
    a = engine.run(inputs, EXP, T_S, controller=True, engine=engine_name)
    b = engine.run(inputs, EXP, T_S, controller=True, engine=engine_name)
    assert_same_bits(a.outputs, b.outputs)
    assert a.state.bits() == b.state.bits()


# --- compiled versus reference (docs/model.md: bit for bit) -------------------------------


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), alloy=st.sampled_from(list(ALLOY_TABLE)),
       friction=st.sampled_from(["seed", "coulomb"]), logged_set_point=st.booleans())
@example(seed=201, alloy="EN AW-6082-T6", friction="seed", logged_set_point=False)
def test_compiled_and_reference_agree_bit_for_bit(seed, alloy, friction, logged_set_point):
    exp = exp_for(alloy, friction, n_max_rpm=2000.0, T_corr_k=-15.0)
    inputs = make_log(seed, 250, exp, nan_frac=0.03, lead_nan=2,
                      logged_set_point=logged_set_point)
    a = engine.run(inputs, exp, T_S, controller=True, engine="compiled")
    b = engine.run(inputs, exp, T_S, controller=True, engine="reference")
    assert_same_bits(a.outputs, b.outputs)
    assert a.state.bits() == b.state.bits()
    assert (a.held_steps, a.skipped_steps) == (b.held_steps, b.skipped_steps)


@settings(max_examples=150, deadline=None)
@given(T=st.floats(-20, 700), n=st.floats(0, 4000), F=st.floats(0, 30000),
       alloy=st.sampled_from(list(ALLOY_TABLE)), friction=st.sampled_from(["seed", "coulomb"]))
@example(T=587.9999, n=1000.0, F=8300.0, alloy="EN AW-6082-T6", friction="coulomb")
def test_kernel_step_torque_equals_torque_module_bits(T, n, F, alloy, friction):
    """Step 0 evaluates M_p and |∂M_p/∂T| at T_init: the kernel (with its sticking
    shortcut) must give the torque module's scalar bits."""
    mat = Material(**ALLOY_TABLE[alloy])
    T0 = min(max(T, mat.T_inf_c), mat.T_m_c)
    exp = Experiment(experiment=ExperimentInfo(alloy=alloy), material=mat,
                     twin=Twin(friction=friction, T_init_c=T0))
    out = engine.run(engine.ReplayInputs([100.0], [n], [F]), exp, T_S).outputs
    assert out["process_torque_model_nm"][0] == torque.process_torque_nm(
        T0, n, F, mat, exp.tool, friction)
    assert out["torque_sensitivity_nm_per_k"][0] == \
        torque.process_torque_sensitivity_nm_per_k(T0, n, F, mat, exp.tool, friction)
    assert out["idle_torque_nm"][0] == spindle.idle_torque_nm(n, exp.twin.idle_torque_table)


def test_replay_reproduces_a_closed_loop_run_step_by_step():
    """A simulator-style loop (length-1 calls, the state passed along, the command fed to
    a toy plant one step later) writes a log; one replay pass reproduces its T̂ and n_set
    bit for bit."""
    exp = dataclasses.replace(EXP, controller=Controller(T_set_c=520.0, t_on_s=0.2))
    N = 1500
    rng = np.random.default_rng(7)
    state = engine.ReplayState.initial(exp)
    T_proc, n_cmd = 430.0, 1000.0
    log = {k: np.empty(N) for k in ("M", "n", "F", "n_set", "T_hat")}
    for k in range(N):
        n_act = n_cmd + rng.normal(0, 2)
        F = 8300.0 + rng.normal(0, 30)
        T_proc += T_S / 1.5 * (0.43 * n_cmd - T_proc)  # hotter when faster
        M = (torque.process_torque_nm(T_proc, n_act, F, exp.material, exp.tool)
             + spindle.idle_torque_nm(n_act, exp.twin.idle_torque_table) + rng.normal(0, 1))
        step = engine.ReplayInputs([M], [n_act], [F], spindle_speed_set_rpm=[1000.0])
        res = engine.run(step, exp, T_S, controller=True, state=state)
        state = res.state
        log["M"][k], log["n"][k], log["F"][k] = M, n_act, F
        log["n_set"][k] = res.outputs["spindle_speed_set_replay_rpm"][0]
        log["T_hat"][k] = res.outputs["temperature_hat_replay_c"][0]
        n_cmd = log["n_set"][k]  # reaches the spindle from step k+1 on
    replay = engine.run(engine.ReplayInputs(log["M"], log["n"], log["F"],
                                            spindle_speed_set_rpm=log["n_set"]),
                        exp, T_S, controller=True)
    assert np.array_equal(replay.outputs["spindle_speed_set_replay_rpm"], log["n_set"])
    assert np.array_equal(replay.outputs["temperature_hat_replay_c"], log["T_hat"])
    # the states agree except for the command hold: the loop fed the operator's 1000,
    # the log holds what was written (the controller's command while it was on)
    assert dataclasses.replace(replay.state, n_set_hold_rpm=1000.0).bits() == state.bits()
    assert log["n_set"][:200].tolist() == [1000.0] * 200  # operator command before t_on
    assert log["n_set"][-1] != 1000.0


# --- controller schedule (spec §6) ----------------------------------------------------


def test_schedule_logged_signal_wins():
    exp = dataclasses.replace(EXP, controller=Controller(t_on_s=0.0))
    got = engine.controller_schedule(5, T_S, exp, logged_active=[0, 1, 1.0, 0.5, np.nan])
    assert got.tolist() == [False, True, True, False, False]
    got = engine.controller_schedule(3, T_S, exp, logged_active=np.array([True, False, True]))
    assert got.tolist() == [True, False, True]
    with pytest.raises(InputError, match="controller_active has 2 samples, expected 3"):
        engine.controller_schedule(3, T_S, exp, logged_active=[1, 0])


def test_schedule_from_t_on_t_off():
    ctl = Controller(t_on_s=0.003, t_off_s=0.006)
    exp = dataclasses.replace(EXP, controller=ctl)
    assert engine.controller_schedule(8, T_S, exp).tolist() == [
        False, False, False, True, True, True, False, False]
    assert engine.controller_schedule(4, T_S, exp, step_offset=4).tolist() == [
        True, True, False, False]
    never_off = dataclasses.replace(EXP, controller=Controller(t_on_s=0.002))
    assert engine.controller_schedule(4, T_S, never_off).tolist() == [False, False, True, True]
    always = dataclasses.replace(EXP, controller=Controller())
    assert engine.controller_schedule(3, T_S, always).tolist() == [True, True, True]
    off_only = dataclasses.replace(EXP, controller=Controller(t_off_s=0.001))
    assert engine.controller_schedule(3, T_S, off_only).tolist() == [True, False, False]


@settings(max_examples=300, deadline=None)
@given(t_on=st.one_of(st.none(), st.floats(-1, 10)), t_off=st.one_of(st.none(), st.floats(0, 12)),
       T_s=st.sampled_from([0.001, 0.002, 0.0005, 1 / 3000, 0.01, 0.1]),
       offset=st.integers(0, 20000), n=st.integers(0, 300))
@example(t_on=3.0, t_off=None, T_s=0.001, offset=2990, n=20)
@example(t_on=0.3, t_off=0.7, T_s=0.1, offset=0, n=10)  # 3·0.1 = 0.30000000000000004
def test_schedule_is_exactly_t_on_le_k_Ts_lt_t_off(t_on, t_off, T_s, offset, n):
    if t_on is not None and t_off is not None and t_off <= t_on:
        t_off = None
    exp = dataclasses.replace(EXP, controller=Controller(t_on_s=t_on, t_off_s=t_off))
    t = [(offset + i) * T_s for i in range(n)]
    want = [(t_on is None or tk >= t_on) and (t_off is None or tk < t_off) for tk in t]
    assert engine.controller_schedule(n, T_s, exp, step_offset=offset).tolist() == want


def test_schedule_carries_across_chunks_via_state_step():
    exp = dataclasses.replace(EXP, controller=Controller(T_set_c=520.0, t_on_s=0.1))
    inputs = make_log(9, 300, exp, nan_frac=0.0, logged_active=False)
    whole = engine.run(inputs, exp, T_S, controller=True).outputs["controller_active_replay"]
    assert whole[:100].sum() == 0 and whole[100:].all()
    parts, _, _, _ = run_chunked(inputs, exp, [50, 150, 151], controller=True)
    assert np.array_equal(parts["controller_active_replay"], whole)


def test_controller_off_passes_command_through_and_internals_are_nan():
    inputs = make_log(5, 400, EXP)
    out = engine.run(inputs, EXP, T_S, controller=True).outputs
    off = out["controller_active_replay"] == 0.0
    on = ~off
    assert off.any() and on.any()
    np.testing.assert_array_equal(out["spindle_speed_set_replay_rpm"][off],
                                  inputs.spindle_speed_set_rpm[off])
    for name in ("l1_sigma_hat_rpm", "l1_predictor_c", "l1_filter_output_rpm"):
        assert np.isnan(out[name][off]).all() and np.isfinite(out[name][on]).all(), name
    n_set = out["spindle_speed_set_replay_rpm"][on]
    assert n_set.min() >= EXP.controller.n_min_rpm and n_set.max() <= EXP.controller.n_max_rpm


def test_set_point_signal_with_fallback():
    base = make_log(6, 200, EXP, nan_frac=0.0, logged_active=False)
    r = np.full(200, 530.0)
    r[50:60] = np.nan  # falls back to T_set_c = 530 there: same as no signal
    with_signal = dataclasses.replace(base, temperature_set_c=r)
    a = engine.run(with_signal, EXP, T_S, controller=True).outputs
    b = engine.run(base, EXP, T_S, controller=True).outputs
    assert_same_bits(a, b)
    c = engine.run(dataclasses.replace(base, temperature_set_c=np.full(200, 480.0)), EXP, T_S,
                   controller=True).outputs
    assert not np.array_equal(a["spindle_speed_set_replay_rpm"],
                              c["spindle_speed_set_replay_rpm"])


# --- errors -------------------------------------------------------------------------------


def test_missing_set_point_is_a_parameter_error():
    exp = dataclasses.replace(EXP, controller=Controller(T_set_c=None))
    inputs = make_log(1, 20, exp)
    with pytest.raises(ParameterError, match=r"needs a temperature set point.*T_set_c"):
        engine.run(inputs, exp, T_S, controller=True)
    engine.run(inputs, exp, T_S)  # the twin alone needs none
    r = np.full(20, 500.0)
    r[3] = np.nan
    active = np.ones(20, dtype=bool)
    with pytest.raises(ParameterError, match="controller active at step 3 without a temper"):
        engine.run(dataclasses.replace(inputs, temperature_set_c=r, controller_active=active),
                   exp, T_S, controller=True)


def test_controller_needs_the_logged_command():
    inputs = engine.ReplayInputs([100.0] * 3, [1000.0] * 3, [8000.0] * 3)
    with pytest.raises(InputError, match="needs the logged speed command"):
        engine.run(inputs, EXP, T_S, controller=True)
    nan_cmd = dataclasses.replace(inputs, spindle_speed_set_rpm=np.array([np.nan, np.nan, 900.0]),
                                  controller_active=np.array([False, True, True]))
    with pytest.raises(InputError, match="switches on at step 1 but no finite"):
        engine.run(nan_cmd, EXP, T_S, controller=True)


def test_bad_arguments():
    with pytest.raises(InputError, match="'axial_force_n' has 2 samples, spindle_torque_nm has 3"):
        engine.ReplayInputs([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(InputError, match="must be one-dimensional"):
        engine.ReplayInputs([[1.0]], [[1.0]], [[1.0]])
    with pytest.raises(InputError, match="is not numeric"):
        engine.ReplayInputs(["a"], [1.0], [1.0])
    inputs = engine.ReplayInputs([1.0], [1.0], [1.0])
    with pytest.raises(ParameterError, match="unknown engine 'fast'"):
        engine.run(inputs, EXP, T_S, engine="fast")
    for bad in (0.0, -1e-3, math.nan, math.inf):
        with pytest.raises(ParameterError, match="sample period must be finite and > 0"):
            engine.run(inputs, EXP, bad)


def test_read_only_inputs_are_accepted():
    M = np.full(10, 150.0)
    M.setflags(write=False)
    res = engine.run(engine.ReplayInputs(M, np.full(10, 1000.0), np.full(10, 8000.0)), EXP, T_S)
    assert np.isfinite(res.outputs["temperature_hat_replay_c"]).all()


# --- sub-steps (spec §9) ------------------------------------------------------------------

EXP_SUB = dataclasses.replace(EXP, twin=Twin(substeps=7))


@pytest.mark.parametrize("controller", [False, True])
def test_substeps_compiled_reference_and_chunks_agree(controller):
    inputs = make_log(11, 300, EXP_SUB, lead_nan=3)
    a = engine.run(inputs, EXP_SUB, T_S, controller=controller, engine="compiled")
    b = engine.run(inputs, EXP_SUB, T_S, controller=controller, engine="reference")
    assert_same_bits(a.outputs, b.outputs)
    parts, last, _, _ = run_chunked(inputs, EXP_SUB, [1, 77, 150], controller=controller)
    assert_same_bits(parts, a.outputs)
    assert last.state.bits() == a.state.bits()


def test_one_substep_is_spec_section_4():
    """substeps = 1 (what "auto" gives at 1 kHz) is the spec's step exactly."""
    inputs = make_log(12, 300, EXP)
    one = dataclasses.replace(EXP, twin=Twin(substeps=1))
    assert_same_bits(engine.run(inputs, one, T_S, controller=True).outputs,
                     engine.run(inputs, EXP, T_S, controller=True).outputs)


def test_substeps_integrate_like_a_faster_log():
    """N sub-steps of a held sample are N samples of a log N times faster with the same
    value repeated."""
    inputs = make_log(13, 40, EXP, nan_frac=0.0)
    n = 5
    slow = dataclasses.replace(EXP, twin=Twin(substeps=n))
    fast = dataclasses.replace(EXP, twin=Twin(substeps=1))
    rep = engine.ReplayInputs(*(np.repeat(getattr(inputs, f), n) for f in
                                ("spindle_torque_nm", "spindle_speed_rpm", "axial_force_n")))
    a = engine.run(engine.ReplayInputs(inputs.spindle_torque_nm, inputs.spindle_speed_rpm,
                                       inputs.axial_force_n), slow, T_S * n)
    b = engine.run(rep, fast, T_S)
    np.testing.assert_allclose(a.outputs["temperature_hat_replay_c"],
                               b.outputs["temperature_hat_replay_c"][n - 1::n], rtol=1e-12)
