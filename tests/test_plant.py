"""Plant physics of the simulator (fswlog.plant): everything here is SIMULATED."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fswlog import params
from fswlog import plant as pl
from fswlog.errors import ParameterError
from fswlog.model import spindle
from fswlog.model.parameters import ReplayParameters

EXP_6082 = params.Experiment()
EXP_5083 = params.from_dict({"experiment": {"alloy": "EN AW-5083-H111"}})
P = pl.PlantParams()


def T_ss(n, v, F=8300.0, p=P, T_m=588.0):
    return float(pl.steady_state_temperature(n, v, F, T_m_c=T_m, p=p))


@settings(max_examples=60, deadline=None)
@given(n=st.floats(200, 3000), dn=st.floats(10, 500), v=st.floats(50, 800),
       F=st.floats(5000, 10000))
def test_steady_state_rises_with_n_and_falls_with_v(n, dn, v, F):
    assert T_ss(n + dn, v, F) > T_ss(n, v, F)
    assert T_ss(n, v * 1.5, F) < T_ss(n, v, F)
    assert T_ss(n, v, F * 1.1) > T_ss(n, v, F)
    assert T_ss(n, v, F) < P.saturation_max * 588.0 + 1e-9


def test_steady_state_in_the_papers_range():
    # Table 1 / Table 2 settings land around 400-580 °C in the weld phase
    for n, v, F in [(400, 100, 8300), (800, 100, 8300), (1350, 400, 8300), (670, 100, 7300),
                    (2400, 600, 8300)]:
        assert 450 < T_ss(n, v, F) < 575
    # exp. 11: T ≈ 494 °C at n ≈ 670 1/min; exp. 12: T ≈ 548 °C at n ≈ 1350 1/min
    assert T_ss(670, 100, 7300) == pytest.approx(494, abs=3)
    assert T_ss(1350, 400, 8300) == pytest.approx(548, abs=3)


def test_pseudo_heat_index_units():
    # n = 1000 1/min, v = 254 mm/min = 10 in/min: 1e6 / (10·1e4) = 10
    assert float(pl.pseudo_heat_index(1000.0, 254.0)) == pytest.approx(10.0, rel=1e-12)


def test_soft_saturation_is_continuous_and_bounded():
    u = np.linspace(0.0, 3.0, 3001)
    h = pl.soft_saturation(u, 0.85, 0.975)
    assert np.all(np.diff(h) >= 0)
    assert h.max() < 0.975
    np.testing.assert_array_equal(h[u <= 0.85], u[u <= 0.85])
    assert np.max(np.abs(np.diff(h))) <= 0.001 + 1e-12


def test_fast_welds_are_colder_than_their_dwell():
    # v_eff at rest is the dwell speed: a fast weld cools when its motion starts
    dwell = T_ss(1200, 0.0)
    assert T_ss(1200, 600.0) < dwell - 20
    assert abs(T_ss(1200, 100.0) - dwell) < 5


def test_process_torque_matches_the_model_module():
    from fswlog.model import torque

    for exp in (EXP_6082, EXP_5083):
        for T, n, F in [(25.0, 1000.0, 8300.0), (480.0, 700.0, 7300.0),
                        (560.0, 2000.0, 8300.0), (600.0, 0.0, 0.0)]:
            ref = torque.process_torque_nm(T, n, F, exp.material, exp.tool, "seed")
            assert float(pl.process_torque(T, n, F, exp)) == pytest.approx(ref, rel=1e-12,
                                                                          abs=1e-12)
    coulomb = replace(EXP_6082, twin=replace(EXP_6082.twin, friction="coulomb"))
    ref = torque.process_torque_nm(500.0, 1000.0, 8300.0, coulomb.material, coulomb.tool,
                                   "coulomb")
    assert float(pl.process_torque(500.0, 1000.0, 8300.0, coulomb)) == pytest.approx(
        ref, rel=1e-12)


def test_probe_geometry():
    assert pl.probe_geometry_mm3(10.0, 2.35, 6.0, 11.0) == pytest.approx(376.4461270393498,
                                                                        rel=1e-12)


def test_idle_torque_holds_the_ends():
    table = EXP_6082.twin.idle_torque_table
    assert float(pl.idle_torque(50.0, table)) == 1.4278
    assert float(pl.idle_torque(5000.0, table)) == 5.6981
    assert float(pl.idle_torque(150.0, table)) == pytest.approx(1.37115)


def test_torque_mismatch_table():
    t = pl.MISMATCH_TABLE_NM["EN AW-6082-T6"]
    assert pl.torque_mismatch_nm(100.0, 8300.0, "EN AW-6082-T6") == t[8.3][0]
    assert pl.torque_mismatch_nm(400.0, 7800.0, "EN AW-6082-T6") == t[7.8][2]
    # bilinear between the grid points, end values held
    mid = pl.torque_mismatch_nm(150.0, 8050.0, "EN AW-6082-T6")
    assert mid == pytest.approx((t[7.8][0] + t[7.8][1] + t[8.3][0] + t[8.3][1]) / 4)
    assert pl.torque_mismatch_nm(900.0, 9000.0, "EN AW-6082-T6") == t[8.3][3]
    assert pl.torque_mismatch_nm(0.0, 1000.0, "EN AW-6082-T6") == t[7.3][0]
    # the error grows with v (more torque than the model, a colder estimate)
    for f in (7300.0, 7800.0, 8300.0):
        assert pl.torque_mismatch_nm(600.0, f, "EN AW-6082-T6") > pl.torque_mismatch_nm(
            100.0, f, "EN AW-6082-T6")
    assert pl.torque_mismatch_nm(600.0, 7800.0, "unknown alloy") == t[7.8][3]


def test_plant_params_defaults_and_validation():
    assert pl.plant_params({}) == pl.PlantParams()
    p = pl.plant_params({"seed": 7, "tau_slow_s": 5, "pyramid": False})
    assert (p.seed, p.tau_slow_s, p.pyramid) == (7, 5.0, False)
    assert pl.plant_params(pl.plant_dict(p)) == p
    with pytest.raises(ParameterError, match=r"\[plant\] tau_slw_s: unknown key"):
        pl.plant_params({"tau_slw_s": 1.0})
    with pytest.raises(ParameterError, match=r"\[plant\] seed: expected an integer"):
        pl.plant_params({"seed": 1.5})
    with pytest.raises(ParameterError, match=r"\[plant\] pyramid: expected true or false"):
        pl.plant_params({"pyramid": 1})
    with pytest.raises(ParameterError, match=r"\[plant\] tau_slow_s: must be > 0"):
        pl.plant_params({"tau_slow_s": 0.0})
    with pytest.raises(ParameterError, match=r"\[plant\] heat_index_k: expected a number"):
        pl.plant_params({"heat_index_k": "high"})
    with pytest.raises(ParameterError, match=r"must be finite"):
        pl.plant_params({"heat_index_k": math.inf})
    with pytest.raises(ParameterError, match=r"n_last_rpm: must be ≥ n_first_rpm"):
        pl.plant_params({"n_first_rpm": 800.0, "n_last_rpm": 400.0})


def test_thermocouple_rate_lag_quantisation_and_dropouts():
    ts = 0.001
    n = 60_000
    T = np.where(np.arange(n) < 30_000, 400.0, 500.0)
    p = replace(P, tc_noise_k=0.0)
    y = pl.thermocouple(T, p, ts, np.random.default_rng(3))
    idx = np.flatnonzero(np.isfinite(y))
    assert np.all(np.diff(idx) % 100 == 0)  # 10 Hz samples of a 1 kHz clock
    lost = 1.0 - idx.size / (n // 100)
    assert 0.01 < lost < 0.2  # dropouts
    np.testing.assert_array_equal(y[idx], np.rint(y[idx] * 10.0) / 10.0)  # 0.1 °C
    # lag: 0.15 s after the step the reading is about 63 % of the way
    k = idx[(idx > 30_100) & (idx < 30_400)]
    frac = (y[k] - 400.0) / 100.0
    expected = 1.0 - np.exp(-(k - 29_999) * ts / p.tc_tau_s)
    np.testing.assert_allclose(frac, expected, atol=0.01)


def test_ar1_noise_statistics():
    x = pl.ar1(np.random.default_rng(0), 200_000, 2.0, 0.05, 0.001)
    assert np.std(x) == pytest.approx(2.0, rel=0.05)
    r1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert r1 == pytest.approx(math.exp(-0.001 / 0.05), abs=0.01)


def _run_plant(n_set, eng, v, F, p=P, exp=EXP_6082, ts=0.001):
    n = len(n_set)
    par = pl.parameter_vector(p, exp, ts)
    twin = ReplayParameters.from_experiment(exp, ts)
    table = exp.twin.idle_torque_table
    idle_x, idle_y = (a.copy() for a in spindle.idle_table_arrays(table))
    out = [np.zeros(n) for _ in range(7)]
    state = pl.initial_state(float(n_set[0]), 25.0)
    pl.advance(0, n, np.asarray(n_set, float), np.asarray(eng, float), np.asarray(v, float),
               np.asarray(F, float), np.zeros(n), np.zeros((n, 6)), state, par, twin,
               idle_x, idle_y, spindle.idle_table_slopes(table).copy(), *out)
    return out, state


def test_spindle_receives_the_command_one_step_later():
    n = 200
    n_set = np.full(n, 1000.0)
    n_set[100:] = 800.0
    out, _ = _run_plant(n_set, np.ones(n), np.full(n, 100.0), np.full(n, 8300.0))
    n_true = out[4]
    assert n_true[100] == 1000.0  # row 100's command acts from row 101 on
    assert n_true[101] < 1000.0
    a = 0.001 / (P.tau_spindle_s + 0.001)
    assert n_true[101] == pytest.approx(1000.0 - a * 200.0)


def test_temperature_settles_to_the_steady_state_and_quantisation():
    n = 40_000
    out, _ = _run_plant(np.full(n, 1000.0), np.ones(n), np.full(n, 200.0),
                        np.full(n, 8300.0))
    T = out[3]
    assert T[-1] == pytest.approx(T_ss(1000.0, 200.0), abs=1.0)
    M, nm, Fm = out[0], out[1], out[2]
    np.testing.assert_array_equal(M, np.rint(M * 100.0) / 100.0)
    np.testing.assert_array_equal(nm, np.rint(nm * 10.0) / 10.0)
    np.testing.assert_array_equal(Fm, np.rint(Fm))


def test_robot_vibration_peaks_at_the_eigenfrequency():
    def amplitude(rpm):
        n = 8000
        out, _ = _run_plant(np.full(n, rpm), np.ones(n), np.full(n, 200.0),
                            np.full(n, 8300.0))
        M = out[0][4000:]
        smooth = np.convolve(M, np.ones(201) / 201, mode="valid")
        return np.std(M[100:-100] - smooth)

    peak = amplitude(850.0)
    assert peak > 4 * amplitude(600.0)
    assert peak > 4 * amplitude(1200.0)


def test_smooth_mismatch_is_linear_in_v_and_F():
    f = pl.smooth_torque_mismatch_nm
    a = f(100.0, 7300.0, "EN AW-6082-T6")
    b = f(300.0, 7300.0, "EN AW-6082-T6")
    c = f(500.0, 7300.0, "EN AW-6082-T6")
    assert b - a == pytest.approx(c - b)
    assert f(300.0, 7800.0, "EN AW-6082-T6") == pytest.approx(20.0)
    assert pl.mismatch_nm(100.0, 8300.0, "EN AW-6082-T6", "table") == \
        pl.torque_mismatch_nm(100.0, 8300.0, "EN AW-6082-T6")
    with pytest.raises(ParameterError, match="unknown mismatch"):
        pl.mismatch_nm(100.0, 8300.0, "EN AW-6082-T6", "wavy")
