"""Process torque model (spec §3): pinned numbers, limits, the analytic sensitivity and
properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fswlog.model import torque
from fswlog.params import ALLOY_TABLE, Material, Tool

M6082 = Material(**ALLOY_TABLE["EN AW-6082-T6"])
M5083 = Material(**ALLOY_TABLE["EN AW-5083-H111"])
TOOL = Tool()


def literal_process_torque(T, n, F, mat, tool, friction):
    """Spec §3 steps 1-9 transcribed literally (left-to-right order), as an independent
    second implementation."""
    th = min(max((T - mat.T_inf_c) / (mat.T_m_c - mat.T_inf_c), 0.0), 1.0)
    eps = mat.A_mpa / mat.E_mpa
    rate = max((2 * math.pi * abs(n) / (8 * mat.w_mm)) * (3 * tool.r_p_mm + tool.r_s_mm) / 60,
               mat.eps0_per_s)
    sy = (mat.A_mpa + mat.B_mpa * eps ** mat.k) * (1 + mat.C * math.log(rate / mat.eps0_per_s)) \
        * (1 - th ** mat.m)
    ts = sy / math.sqrt(3)
    if friction == "seed":
        tf = mat.mu * F / (math.pi * (tool.r_s_mm / 1000) ** 3) / 1e6
    else:
        tf = mat.mu * F / (math.pi * tool.r_s_mm ** 2)
    tc = ts * math.tanh((tf / ts) ** mat.j) ** (1 / mat.j) if ts > 0 and tf > 0 else 0.0
    a = math.radians(tool.alpha_p_deg)
    r_s, r_p, l_p = tool.r_s_mm, tool.r_p_mm, tool.l_p_mm
    G = (r_s ** 3 - (r_p + math.tan(a) * l_p) ** 3) / 3 + l_p * (
        r_p ** 2 + r_p * l_p * math.tan(a) + l_p ** 2 * math.tan(a) ** 2 / 3) / math.cos(a) \
        + r_p ** 3 / 3
    return 2 * math.pi * tc * G / 1000


def test_geometry_factor_default_tool():
    assert torque.geometry_factor_mm3(TOOL) == pytest.approx(376.4461270393498, rel=1e-14)


def test_geometry_factor_flat_shoulder():
    """Without a probe cone or length G is the shoulder disc r_s³/3 (plus nothing)."""
    tool = Tool(r_s_mm=10.0, r_p_mm=2.0, l_p_mm=0.0, alpha_p_deg=0.0)
    assert torque.geometry_factor_mm3(tool) == pytest.approx(1000.0 / 3.0, rel=1e-15)


def test_theta_clips():
    assert torque.theta(-10.0, M6082) == 0.0
    assert torque.theta(25.0, M6082) == 0.0
    assert torque.theta(306.5, M6082) == pytest.approx(0.5, rel=1e-15)
    assert torque.theta(588.0, M6082) == 1.0
    assert torque.theta(700.0, M6082) == 1.0
    assert np.array_equal(torque.theta([0.0, 306.5, 900.0], M6082), [0.0, 0.5, 1.0])


def test_strain_and_strain_rate():
    assert torque.strain(M6082) == 285.0 / 70000.0
    # 2π·1000/(8·1.2)·(3·2.35 + 10)/60 = 185.9866… 1/s
    assert torque.strain_rate_per_s(1000.0, M6082, TOOL) == pytest.approx(
        2 * math.pi * 1000 / 9.6 * 17.05 / 60, rel=1e-15)
    assert torque.strain_rate_per_s(-1000.0, M6082, TOOL) == torque.strain_rate_per_s(
        1000.0, M6082, TOOL)
    # floored at ε̇₀ when the spindle (nearly) stands: ln stays ≥ 0
    assert torque.strain_rate_per_s(0.0, M6082, TOOL) == 1.0
    assert torque.strain_rate_per_s(1.0, M6082, TOOL) == 1.0


def test_yield_stress_limits():
    assert torque.yield_stress_mpa(0.0, 1.0, M6082) == pytest.approx(
        285.0 + 94.0 * (285.0 / 70000.0) ** 0.41, rel=1e-15)
    assert torque.yield_stress_mpa(1.0, 500.0, M6082) == 0.0


def test_friction_variants():
    # seed: μ·F/(π·(r_s/1000)³)/10⁶ — about 1000 MPa at 8 kN (practically full sticking)
    assert torque.friction_shear_stress_mpa(8000.0, M6082, TOOL) == pytest.approx(
        0.4 * 8000 / (math.pi * 1e-6) / 1e6, rel=1e-15)
    assert torque.friction_shear_stress_mpa(8000.0, M6082, TOOL) == pytest.approx(1018.59,
                                                                                  abs=0.01)
    # coulomb: μ·F/(π·r_s²) ≈ 10 MPa
    assert torque.friction_shear_stress_mpa(8000.0, M6082, TOOL, "coulomb") == pytest.approx(
        10.1859, abs=1e-4)
    with pytest.raises(ValueError, match="unknown friction variant 'tresca'"):
        torque.friction_shear_stress_mpa(8000.0, M6082, TOOL, "tresca")


def test_contact_shear_stress_limits():
    # sliding: τ_f ≪ τ_s → τ_c ≈ τ_f; sticking: τ_f ≫ τ_s → τ_c = τ_s
    assert torque.contact_shear_stress_mpa(100.0, 0.01, 2.0) == pytest.approx(0.01, rel=1e-8)
    assert torque.contact_shear_stress_mpa(100.0, 1000.0, 2.0) == 100.0
    assert torque.contact_shear_stress_mpa(0.0, 1000.0, 2.0) == 0.0
    assert torque.contact_shear_stress_mpa(100.0, 0.0, 2.0) == 0.0
    # at τ_f = τ_s, j = 2: τ_c = τ_s·sqrt(tanh(1))
    assert torque.contact_shear_stress_mpa(50.0, 50.0, 2.0) == pytest.approx(
        50.0 * math.sqrt(math.tanh(1.0)), rel=1e-15)
    arr = torque.contact_shear_stress_mpa([0.0, 100.0, 50.0], [1.0, 1000.0, 50.0], 2.0)
    assert arr.tolist() == [0.0, 100.0, pytest.approx(50.0 * math.sqrt(math.tanh(1.0)))]


def test_tanh_rounds_to_one_above_the_shortcut_threshold():
    """The kernel's sticking shortcut relies on this property of the C library."""
    for p in np.concatenate([np.linspace(torque.TANH_SATURATION_ARG * (1 - 1e-9), 40.0, 20001),
                             np.geomspace(40.0, 1e300, 500)]):
        assert math.tanh(float(p)) == 1.0
    assert 1.0 ** 0.5 == 1.0 and 1.0 ** (1 / 3) == 1.0


@pytest.mark.parametrize("friction", ["seed", "coulomb"])
@pytest.mark.parametrize("mat", [M6082, M5083], ids=["6082", "5083"])
def test_process_torque_matches_literal_transcription(mat, friction):
    rng = np.random.default_rng(3)
    for _ in range(300):
        T, n, F = rng.uniform(-20, 700), rng.uniform(0, 4000), rng.uniform(0, 15000)
        ref = literal_process_torque(T, n, F, mat, TOOL, friction)
        got = torque.process_torque_nm(T, n, F, mat, TOOL, friction)
        assert got == pytest.approx(ref, rel=1e-13, abs=1e-12)


def test_process_torque_pinned_value():
    """6082, seed, 400 °C, 1000 1/min, 8.3 kN (full sticking: τ_c = τ_s = 72.22 MPa)."""
    assert torque.process_torque_nm(400.0, 1000.0, 8300.0, M6082, TOOL) == pytest.approx(
        170.8242, abs=1e-4)
    assert torque.process_torque_nm(400.0, 1000.0, 8300.0, M6082, TOOL, "coulomb") == \
        pytest.approx(24.9941, abs=1e-4)


def test_scalar_and_array_paths_agree():
    rng = np.random.default_rng(4)
    T, n, F = rng.uniform(0, 650, 500), rng.uniform(0, 3600, 500), rng.uniform(0, 12000, 500)
    for friction in ("seed", "coulomb"):
        arr = torque.process_torque_nm(T, n, F, M5083, TOOL, friction)
        sc = [torque.process_torque_nm(a, b, c, M5083, TOOL, friction) for a, b, c in
              zip(T.tolist(), n.tolist(), F.tolist(), strict=True)]
        np.testing.assert_allclose(arr, sc, rtol=1e-13, atol=1e-12)
        sarr = torque.process_torque_sensitivity_nm_per_k(T, n, F, M5083, TOOL, friction)
        ssc = [torque.process_torque_sensitivity_nm_per_k(a, b, c, M5083, TOOL, friction)
               for a, b, c in zip(T.tolist(), n.tolist(), F.tolist(), strict=True)]
        np.testing.assert_allclose(sarr, ssc, rtol=1e-9, atol=1e-13)


@settings(max_examples=200, deadline=None)
@given(T1=st.floats(-50, 700), dT=st.floats(0, 300), n=st.floats(0, 4000),
       F=st.floats(0, 20000), friction=st.sampled_from(["seed", "coulomb"]),
       alloy=st.sampled_from(list(ALLOY_TABLE)))
@example(T1=24.0, dT=2.0, n=0.0, F=8300.0, friction="seed", alloy="EN AW-5083-H111")
def test_process_torque_non_increasing_in_T(T1, dT, n, F, friction, alloy):
    mat = Material(**ALLOY_TABLE[alloy])
    m1 = torque.process_torque_nm(T1, n, F, mat, TOOL, friction)
    m2 = torque.process_torque_nm(T1 + dT, n, F, mat, TOOL, friction)
    assert m1 >= 0.0 and m2 >= 0.0
    assert m2 <= m1 * (1 + 1e-12) + 1e-12


@pytest.mark.parametrize("friction", ["seed", "coulomb"])
@pytest.mark.parametrize("mat", [M6082, M5083], ids=["6082", "5083"])
def test_sensitivity_matches_finite_difference(mat, friction):
    for T in (60.0, 200.0, 350.0, 480.0, 530.0, 570.0):
        for F in (3000.0, 8300.0):
            h = 1e-3
            fd = (torque.process_torque_nm(T - h, 900.0, F, mat, TOOL, friction)
                  - torque.process_torque_nm(T + h, 900.0, F, mat, TOOL, friction)) / (2 * h)
            s = torque.process_torque_sensitivity_nm_per_k(T, 900.0, F, mat, TOOL, friction)
            assert s >= 0.0
            assert s == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_sensitivity_zero_where_theta_clipped_or_no_force():
    for T in (-5.0, 25.0, 588.0, 650.0):
        assert torque.process_torque_sensitivity_nm_per_k(T, 1000.0, 8300.0, M6082, TOOL) == 0.0
    assert torque.process_torque_sensitivity_nm_per_k(400.0, 1000.0, 0.0, M6082, TOOL) == 0.0
    arr = torque.process_torque_sensitivity_nm_per_k(
        np.array([25.0, 400.0, 588.0]), 1000.0, 8300.0, M6082, TOOL)
    assert arr[0] == 0.0 and arr[2] == 0.0 and arr[1] == pytest.approx(0.8434, abs=1e-4)


def test_coulomb_is_flat_below_520_and_seed_is_not():
    """The numbers behind docs/model.md "Why friction = seed is the default"."""
    args = (1000.0, 8300.0, M6082, TOOL)
    flat = torque.process_torque_nm(25.0, *args, "coulomb") - torque.process_torque_nm(
        520.0, *args, "coulomb")
    assert 0.0 < flat < 0.1  # N·m over 495 K
    assert torque.process_torque_sensitivity_nm_per_k(520.0, *args, "coulomb") < 0.01
    assert torque.process_torque_sensitivity_nm_per_k(520.0, *args, "seed") > 0.9
