"""Process torque model M_p(T, n, F_z): spec §3, eqs. (1)–(8) of the paper.

Each equation is one function, written once:

* per-run factors (``strain``, ``strain_hardening_stress_mpa``, ``strain_rate_coefficient``,
  ``friction_coefficient_mpa_per_n``, ``geometry_factor_mm3``,
  ``torque_per_stress_nm_per_mpa``) take the :class:`~fswlog.params.Material` and
  :class:`~fswlog.params.Tool` records and are evaluated once per replay;
* per-sample equations (``*_at``, marked with :func:`fswlog.model.jit.scalar`) take plain
  floats, so that the reference engine calls them as Python and the compiled kernel and
  the plant inline the same source through numba (bit for bit the same: same IEEE
  operations, same C library);
* the public functions of the record API (``theta``, ``process_torque_nm``, …) call the
  per-sample ones on a scalar, or loop over them for an array.

Where a per-run constant can be factored out of a formula without leaving the spec's
tolerance, the function is written in that factored order (e.g. M_p = (2π·G/1000)·τ_c),
so that the constant is computed once and still gives the same bits.

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh, "Torque-Based Temperature Control in
Friction Stir Welding by Using a Digital Twin", Metals 10(7):914, 2020,
doi:10.3390/met10070914 — eqs. (1)–(8), Table A1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..params import FRICTION_VARIANTS, Material, Tool
from .jit import scalar

#: Shortcut threshold of the contact condition: for (τ_f/τ_s)^j ≥ 20, tanh rounds to
#: exactly 1.0 in double precision (1 − tanh(20) ≈ 8.5e-18 < 2⁻⁵⁴), so τ_c = τ_s exactly
#: and tanh and pow need not be evaluated (:func:`sticking_ratio`).
TANH_SATURATION_ARG = 20.0

#: Sliding limit of the contact condition: where (τ_f/τ_s)^j is below the smallest normal
#: double it has lost its precision or underflowed to 0, and tanh(·)^(1/j) would give
#: τ_c = 0 where eq. (3) tends to τ_f. There τ_c = τ_f (and ∂τ_c/∂τ_s = 0) is taken, so
#: M_p stays non-increasing in T for every j > 0. (For j = 2 this only happens at
#: τ_f/τ_s < 1.5e-154, never for a measured force.)
SLIDING_LIMIT_ARG = 2.2250738585072014e-308  # sys.float_info.min

_INV_SQRT3 = 1.0 / math.sqrt(3.0)
_TWO_PI = 2.0 * math.pi

ArrayLike = Any  # float or array-like of floats


# --- per-run factors (records in, one float out) -------------------------------------------


def strain(material: Material) -> float:
    """Strain ε of the shear zone from Hooke's law, eq. (7) (spec §3 step 2): ε = A/E.

    Parameters
    ----------
    material
        Uses ``A_mpa`` (room-temperature yield stress A) [MPa] and ``E_mpa`` (Young's
        modulus E) [MPa].

    Returns
    -------
    ε. [-]
    """
    return material.A_mpa / material.E_mpa


def strain_hardening_stress_mpa(material: Material) -> float:
    """First factor of eq. (6): A + B·ε^k, the yield stress at room temperature and at
    the reference strain rate, with ε from eq. (7).

    Parameters
    ----------
    material
        Uses ``A_mpa`` [MPa], ``B_mpa`` [MPa], ``k`` [-] and, through :func:`strain`,
        ``E_mpa`` [MPa].

    Returns
    -------
    A + B·ε^k. [MPa]
    """
    return material.A_mpa + material.B_mpa * strain(material) ** material.k


def strain_rate_coefficient(material: Material, tool: Tool) -> float:
    """Per-run factor of eq. (8): 2π·(3·r_p + r_s)/(8·w·60), so that ε̇ = factor·|n|.

    Parameters
    ----------
    material
        Uses ``w_mm`` (shear-layer width w). [mm]
    tool
        Uses ``r_p_mm`` and ``r_s_mm``. [mm]

    Returns
    -------
    Strain rate per spindle speed. [1/s per 1/min]
    """
    return _TWO_PI * (3.0 * tool.r_p_mm + tool.r_s_mm) / (8.0 * material.w_mm * 60.0)


def friction_terms(tool: Tool, friction: str = "seed") -> tuple[float, float]:
    """Denominator and scale of the friction model, eq. (4): τ_f = μ·F_z / D / S.

    ``seed``: D = π·(r_s/1000)³ [m³] and S = 10⁶ [Pa/MPa] (eq. 4 as printed, in SI base
    units); ``coulomb``: D = π·r_s² [mm²] and S = 1.

    Parameters
    ----------
    tool
        Uses ``r_s_mm`` (shoulder radius r_s). [mm]
    friction
        ``"seed"`` or ``"coulomb"`` (spec §3 step 6).

    Returns
    -------
    (D, S). [m³ and Pa/MPa for seed; mm² and 1 for coulomb]

    Raises
    ------
    ValueError
        For an unknown variant.
    """
    if friction == "seed":
        return math.pi * (tool.r_s_mm / 1000.0) ** 3, 1e6
    if friction == "coulomb":
        return math.pi * tool.r_s_mm ** 2, 1.0
    raise ValueError(f"unknown friction variant {friction!r}; expected one of "
                     f"{', '.join(repr(v) for v in FRICTION_VARIANTS)}")


def friction_coefficient_mpa_per_n(material: Material, tool: Tool,
                                   friction: str = "seed") -> float:
    """Per-run factor μ/D/S of eq. (4), so that τ_f = factor·F_z (see :func:`friction_terms`).

    Returns
    -------
    Frictional shear stress per axial force. [MPa/N]
    """
    denominator, scale = friction_terms(tool, friction)
    return material.mu / denominator / scale


def sticking_ratio(j: float) -> float:
    """Per-run threshold of the sticking shortcut of eq. (3): τ_f/τ_s ≥ this ⇒
    (τ_f/τ_s)^j ≥ 20·(1 − 1e-12) ⇒ tanh(·) == 1.0 exactly (:data:`TANH_SATURATION_ARG`).

    Parameters
    ----------
    j
        Contact-condition exponent. [-]

    Returns
    -------
    20^(1/j)·(1 + 1e-12). [-]
    """
    return TANH_SATURATION_ARG ** (1.0 / j) * (1.0 + 1e-12)


def geometry_factor_mm3(tool: Tool) -> float:
    """Geometry factor G of the tool–workpiece interface, the bracket of eq. (2)
    (spec §3 step 8): shoulder annulus, conical probe flank and probe tip.

    G = (r_s³ − (r_p + tan α_p·l_p)³)/3 + l_p·(r_p² + r_p·l_p·tan α_p + l_p²·tan²α_p/3)/cos α_p
    + r_p³/3 (376.446… mm³ for the paper's tool).

    Parameters
    ----------
    tool
        ``r_s_mm``, ``r_p_mm``, ``l_p_mm`` [mm] and ``alpha_p_deg`` (probe cone angle,
        converted to radians for tan and cos) [°].

    Returns
    -------
    G. [mm³]
    """
    r_s, r_p, l_p = tool.r_s_mm, tool.r_p_mm, tool.l_p_mm
    alpha = math.radians(tool.alpha_p_deg)
    tan_a, cos_a = math.tan(alpha), math.cos(alpha)
    shoulder = (r_s ** 3 - (r_p + tan_a * l_p) ** 3) / 3.0
    flank = l_p * (r_p ** 2 + r_p * l_p * tan_a + l_p ** 2 * tan_a ** 2 / 3.0) / cos_a
    tip = r_p ** 3 / 3.0
    return shoulder + flank + tip


def torque_per_stress_nm_per_mpa(tool: Tool) -> float:
    """Prefactor of eq. (2): 2π·G/1000, the process torque per unit contact shear stress.

    The 1/1000 turns MPa·mm³ = N·mm into N·m.

    Parameters
    ----------
    tool
        Tool geometry, see :func:`geometry_factor_mm3`.

    Returns
    -------
    2π·G/1000. [N·m/MPa]
    """
    return _TWO_PI * geometry_factor_mm3(tool) / 1000.0


# --- per-sample equations (floats in, floats out; inlined by the compiled kernel) -----------


@scalar
def theta_at(T_c: float, T_inf_c: float, T_m_c: float) -> float:
    """Homologous temperature θ of the Johnson–Cook softening term, eq. (6) (spec §3 step 1).

    θ = clip((T − T_∞)/(T_m − T_∞), 0, 1): 0 at room temperature, 1 at the melting point.

    Parameters
    ----------
    T_c
        Shear-zone temperature T. [°C]
    T_inf_c, T_m_c
        Ambient temperature T_∞ and melting temperature T_m. [°C]

    Returns
    -------
    θ in [0, 1] (NaN for a NaN T). [-]
    """
    u = (T_c - T_inf_c) / (T_m_c - T_inf_c)
    return 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)


@scalar
def strain_rate_at(n_rpm: float, rate_coef: float, eps0_per_s: float) -> float:
    """Mean shear rate of the shear zone, eq. (8) (spec §3 step 3).

    ε̇ = max((2π·|n|/(8·w))·(3·r_p + r_s)/60, ε̇₀), evaluated as c·|n| with the per-run
    factor c of :func:`strain_rate_coefficient` (within an ulp of the printed order).
    The floor at ε̇₀ is the spec's [choice]: it keeps ln(ε̇/ε̇₀) ≥ 0 at standstill.

    Parameters
    ----------
    n_rpm
        Spindle speed n. [1/min]
    rate_coef
        c = 2π·(3·r_p + r_s)/(8·w·60). [1/s per 1/min]
    eps0_per_s
        Reference strain rate ε̇₀. [1/s]

    Returns
    -------
    ε̇ ≥ ε̇₀. [1/s]
    """
    rate = rate_coef * abs(n_rpm)
    return eps0_per_s if rate < eps0_per_s else rate


@scalar
def rate_hardened_stress_at(eps_dot_per_s: float, strength_mpa: float, C: float,
                            eps0_per_s: float) -> float:
    """The first two factors of eq. (6): (A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀)).

    Parameters
    ----------
    eps_dot_per_s
        Strain rate ε̇. [1/s]
    strength_mpa
        A + B·ε^k (:func:`strain_hardening_stress_mpa`). [MPa]
    C
        Strain-rate coefficient. [-]
    eps0_per_s
        Reference strain rate ε̇₀. [1/s]

    Returns
    -------
    Yield stress before thermal softening. [MPa]
    """
    return strength_mpa * (1.0 + C * math.log(eps_dot_per_s / eps0_per_s))


@scalar
def yield_stress_at(hardened_mpa: float, theta_m: float) -> float:
    """Johnson–Cook yield stress, eq. (6) (spec §3 step 4):
    σ_y = (A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀))·(1 − θ^m).

    Parameters
    ----------
    hardened_mpa
        (A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀)) from :func:`rate_hardened_stress_at`. [MPa]
    theta_m
        θ^m. [-]

    Returns
    -------
    σ_y (zero at θ = 1). [MPa]
    """
    return hardened_mpa * (1.0 - theta_m)


@scalar
def shear_flow_stress_at(sigma_y_mpa: float) -> float:
    """Shear flow stress from the von Mises criterion, eq. (5) (spec §3 step 5):
    τ_s = σ_y/√3, evaluated as σ_y·(1/√3).

    Parameters
    ----------
    sigma_y_mpa
        Yield stress σ_y. [MPa]

    Returns
    -------
    τ_s. [MPa]
    """
    return sigma_y_mpa * _INV_SQRT3


@scalar
def friction_shear_stress_at(F_z_n: float, friction_coef: float) -> float:
    """Frictional shear stress τ_f, eq. (4) (spec §3 step 6): τ_f = (μ/D/S)·F_z, with the
    per-run factor of :func:`friction_coefficient_mpa_per_n` (``seed``: eq. 4 as printed,
    in SI base units; ``coulomb``: μ·F_z/(π·r_s²)).

    Parameters
    ----------
    F_z_n
        Axial force F_z (magnitude). [N]
    friction_coef
        μ/D/S. [MPa/N]

    Returns
    -------
    τ_f. [MPa]
    """
    return friction_coef * F_z_n


@scalar
def contact_shear_stress_at(tau_s_mpa: float, tau_f_mpa: float, j: float,
                            q_sat: float) -> tuple[float, float]:
    """Contact shear stress from Shaw's friction law, eq. (3) (spec §3 step 7), and its
    slope ∂τ_c/∂τ_s at constant τ_f.

    τ_c = τ_s·(tanh((τ_f/τ_s)^j))^(1/j) if τ_s > 0 and τ_f > 0, else 0. With p = (τ_f/τ_s)^j,
    t = tanh(p) and h = t^(1/j): ∂τ_c/∂τ_s = h·(1 − p·(1 − t)·(1 + t)/t), 1 in full
    sticking and → 0 in pure sliding. Exact shortcuts: τ_f/τ_s ≥ q_sat gives t = 1.0
    (τ_c = τ_s, slope 1); p below the smallest normal double gives the sliding limit
    τ_c = τ_f, slope 0 (:data:`SLIDING_LIMIT_ARG`).

    Parameters
    ----------
    tau_s_mpa
        Shear flow stress τ_s. [MPa]
    tau_f_mpa
        Frictional shear stress τ_f. [MPa]
    j
        Contact-condition exponent. [-]
    q_sat
        :func:`sticking_ratio` of j. [-]

    Returns
    -------
    (τ_c [MPa], ∂τ_c/∂τ_s [-])
    """
    if not (tau_s_mpa > 0.0 and tau_f_mpa > 0.0):
        return 0.0, 0.0
    if tau_f_mpa >= q_sat * tau_s_mpa:
        return tau_s_mpa, 1.0
    p = (tau_f_mpa / tau_s_mpa) ** j
    if p < SLIDING_LIMIT_ARG:
        return tau_f_mpa, 0.0
    t = math.tanh(p)
    h = t ** (1.0 / j)
    if t >= 1.0:
        slope = 1.0
    elif t <= 0.0:
        slope = 0.0
    else:
        slope = h * (1.0 - p * ((1.0 - t) * (1.0 + t)) / t)
    return tau_s_mpa * h, slope


@scalar
def contact_torque_at(tau_c_mpa: float, torque_per_stress: float) -> float:
    """Process torque from the contact shear stress, eq. (2) (spec §3 step 9):
    M_p = 2π·τ_c·G/1000, evaluated as (2π·G/1000)·τ_c.

    Parameters
    ----------
    tau_c_mpa
        Contact shear stress τ_c. [MPa]
    torque_per_stress
        2π·G/1000 (:func:`torque_per_stress_nm_per_mpa`). [N·m/MPa]

    Returns
    -------
    M_p. [N·m]
    """
    return torque_per_stress * tau_c_mpa


@scalar
def torque_sensitivity_at(theta: float, theta_m: float, hardened_mpa: float,
                          dtau_c: float, m: float, T_inf_c: float, T_m_c: float,
                          torque_per_stress: float) -> float:
    """Sensitivity |∂M_p/∂T| of the process torque (chain rule through eqs. 2, 3, 5, 6).

    ∂M_p/∂T = (2π·G/1000)·∂τ_c/∂τ_s·(1/√3)·∂σ_y/∂T with
    ∂σ_y/∂T = −(A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀))·m·θ^(m−1)/(T_m − T_∞), θ^(m−1) evaluated as
    θ^m/θ. Zero where θ is clipped (T ≤ T_∞ or T ≥ T_m; the clamped side is reported).

    Parameters
    ----------
    theta, theta_m
        θ and θ^m. [-]
    hardened_mpa
        (A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀)). [MPa]
    dtau_c
        ∂τ_c/∂τ_s from :func:`contact_shear_stress_at`. [-]
    m
        Thermal-softening exponent. [-]
    T_inf_c, T_m_c
        T_∞ and T_m. [°C]
    torque_per_stress
        2π·G/1000. [N·m/MPa]

    Returns
    -------
    |∂M_p/∂T| ≥ 0. [N·m/K]
    """
    if not (0.0 < theta < 1.0):
        return 0.0
    dsigma = -hardened_mpa * m * (theta_m / theta) * (1.0 / (T_m_c - T_inf_c))
    return abs(torque_per_stress * dtau_c * (dsigma * _INV_SQRT3))


@scalar
def process_torque_at(T_c: float, n_rpm: float, F_z_n: float, T_inf_c: float, T_m_c: float,
                      m: float, strength_mpa: float, C: float, eps0_per_s: float,
                      rate_coef: float, friction_coef: float, j: float, q_sat: float,
                      torque_per_stress: float) -> tuple[float, float]:
    """Process torque M_p(T, n, F_z), eqs. (1)–(8) (spec §3 steps 1–9), and |∂M_p/∂T|.

    Parameters
    ----------
    T_c
        Shear-zone temperature T. [°C]
    n_rpm
        Spindle speed n. [1/min]
    F_z_n
        Axial force F_z. [N]
    T_inf_c, T_m_c, m, strength_mpa, C, eps0_per_s, rate_coef, friction_coef, j, q_sat
        Per-run constants (:class:`fswlog.model.parameters.ReplayParameters`).
    torque_per_stress
        2π·G/1000. [N·m/MPa]

    Returns
    -------
    (M_p [N·m], |∂M_p/∂T| [N·m/K])
    """
    th = theta_at(T_c, T_inf_c, T_m_c)
    rate = strain_rate_at(n_rpm, rate_coef, eps0_per_s)
    hardened = rate_hardened_stress_at(rate, strength_mpa, C, eps0_per_s)
    th_m = th ** m
    tau_s = shear_flow_stress_at(yield_stress_at(hardened, th_m))
    tau_f = friction_shear_stress_at(F_z_n, friction_coef)
    tau_c, dtau_c = contact_shear_stress_at(tau_s, tau_f, j, q_sat)
    return (contact_torque_at(tau_c, torque_per_stress),
            torque_sensitivity_at(th, th_m, hardened, dtau_c, m, T_inf_c, T_m_c,
                                  torque_per_stress))


# --- the record API: scalars or arrays -------------------------------------------------------


def _is_scalar(*values: Any) -> bool:
    return all(isinstance(v, (int, float)) for v in values)


def _elementwise(func: Callable[..., float], *args: Any) -> Any:
    """*func* on Python floats, or looped over the broadcast of array-like *args*."""
    if _is_scalar(*args):
        return func(*(float(a) for a in args))
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    flat = [a.ravel().tolist() for a in arrays]
    out = np.array([func(*vals) for vals in zip(*flat, strict=True)], dtype=np.float64)
    return out.reshape(arrays[0].shape)


def theta(T_c: ArrayLike, material: Material) -> ArrayLike:
    """θ of eq. (6) (:func:`theta_at`) for a :class:`Material`. [-]"""
    return _elementwise(lambda T: theta_at(T, material.T_inf_c, material.T_m_c), T_c)


def strain_rate_per_s(n_rpm: ArrayLike, material: Material, tool: Tool) -> ArrayLike:
    """ε̇ of eq. (8) (:func:`strain_rate_at`) for a :class:`Material` and :class:`Tool`. [1/s]"""
    c = strain_rate_coefficient(material, tool)
    return _elementwise(lambda n: strain_rate_at(n, c, material.eps0_per_s), n_rpm)


def yield_stress_mpa(theta: ArrayLike, eps_dot_per_s: ArrayLike, material: Material) -> ArrayLike:
    """σ_y of eq. (6) (:func:`yield_stress_at`) at θ [-] and ε̇ [1/s]. [MPa]"""
    strength, C, eps0, m = (strain_hardening_stress_mpa(material), material.C,
                            material.eps0_per_s, material.m)
    return _elementwise(lambda th, rate: yield_stress_at(
        rate_hardened_stress_at(rate, strength, C, eps0), th ** m), theta, eps_dot_per_s)


def shear_flow_stress_mpa(sigma_y_mpa: ArrayLike) -> ArrayLike:
    """τ_s of eq. (5) (:func:`shear_flow_stress_at`). [MPa]"""
    return _elementwise(shear_flow_stress_at, sigma_y_mpa)


def friction_shear_stress_mpa(F_z_n: ArrayLike, material: Material, tool: Tool,
                              friction: str = "seed") -> ArrayLike:
    """τ_f of eq. (4) (:func:`friction_shear_stress_at`) for F_z [N]. [MPa]

    ``seed`` (default): τ_f = μ·F_z/(π·(r_s/1000)³)/10⁶ — eq. (4) exactly as printed, in
    SI base units (≈ 1000 MPa at 8 kN: full sticking). ``coulomb``: μ·F_z/(π·r_s²).
    See docs/model.md for why ``seed`` is the default.
    """
    c = friction_coefficient_mpa_per_n(material, tool, friction)
    return _elementwise(lambda F: friction_shear_stress_at(F, c), F_z_n)


def contact_shear_stress_mpa(tau_s_mpa: ArrayLike, tau_f_mpa: ArrayLike, j: float) -> ArrayLike:
    """τ_c of eq. (3) (:func:`contact_shear_stress_at`) for τ_s, τ_f [MPa]. [MPa]"""
    q = sticking_ratio(j)
    return _elementwise(lambda ts, tf: contact_shear_stress_at(ts, tf, j, q)[0],
                        tau_s_mpa, tau_f_mpa)


def contact_stress_derivative(tau_s_mpa: ArrayLike, tau_f_mpa: ArrayLike, j: float) -> ArrayLike:
    """∂τ_c/∂τ_s of eq. (3) at constant τ_f (:func:`contact_shear_stress_at`). [-]"""
    q = sticking_ratio(j)
    return _elementwise(lambda ts, tf: contact_shear_stress_at(ts, tf, j, q)[1],
                        tau_s_mpa, tau_f_mpa)


def contact_torque_nm(tau_c_mpa: ArrayLike, tool: Tool) -> ArrayLike:
    """M_p of eq. (2) (:func:`contact_torque_at`) for τ_c [MPa]. [N·m]"""
    c = torque_per_stress_nm_per_mpa(tool)
    return _elementwise(lambda tc: contact_torque_at(tc, c), tau_c_mpa)


def _process_torque(material: Material, tool: Tool,
                    friction: str) -> Callable[[float, float, float], tuple[float, float]]:
    consts = (material.T_inf_c, material.T_m_c, material.m,
              strain_hardening_stress_mpa(material), material.C, material.eps0_per_s,
              strain_rate_coefficient(material, tool),
              friction_coefficient_mpa_per_n(material, tool, friction), material.j,
              sticking_ratio(material.j), torque_per_stress_nm_per_mpa(tool))
    return lambda T, n, F: process_torque_at(T, n, F, *consts)


def process_torque_nm(T_c: ArrayLike, n_rpm: ArrayLike, F_z_n: ArrayLike, material: Material,
                      tool: Tool, friction: str = "seed") -> ArrayLike:
    """Process torque M_p(T, n, F_z) of the torque model, eqs. (1)–(8) (spec §3;
    :func:`process_torque_at`).

    Parameters
    ----------
    T_c
        Shear-zone temperature T. [°C]
    n_rpm
        Spindle speed n. [1/min]
    F_z_n
        Axial force F_z. [N]
    material
        Table A1 parameters of the alloy.
    tool
        Tool geometry.
    friction
        Friction model variant of eq. (4): ``"seed"`` (default) or ``"coulomb"``.

    Returns
    -------
    M_p ≥ 0, non-increasing in T (a float for scalar inputs, else an array). [N·m]
    """
    f = _process_torque(material, tool, friction)
    return _elementwise(lambda T, n, F: f(T, n, F)[0], T_c, n_rpm, F_z_n)


def process_torque_sensitivity_nm_per_k(T_c: ArrayLike, n_rpm: ArrayLike, F_z_n: ArrayLike,
                                        material: Material, tool: Tool,
                                        friction: str = "seed") -> ArrayLike:
    """Sensitivity |∂M_p/∂T| of the process torque (:func:`torque_sensitivity_at`).

    The soft sensor can only resolve T where this is well above zero: T̂ moves by
    e/sensitivity for a torque error e. Zero for T ≤ T_∞, T ≥ T_m and F_z = 0.

    Parameters
    ----------
    T_c
        Temperature T. [°C]
    n_rpm
        Spindle speed n. [1/min]
    F_z_n
        Axial force F_z. [N]
    material, tool, friction
        As for :func:`process_torque_nm`.

    Returns
    -------
    |∂M_p/∂T| ≥ 0. [N·m/K]
    """
    f = _process_torque(material, tool, friction)
    return _elementwise(lambda T, n, F: f(T, n, F)[1], T_c, n_rpm, F_z_n)


__all__ = [
    "TANH_SATURATION_ARG",
    "SLIDING_LIMIT_ARG",
    "strain",
    "strain_hardening_stress_mpa",
    "strain_rate_coefficient",
    "friction_terms",
    "friction_coefficient_mpa_per_n",
    "sticking_ratio",
    "geometry_factor_mm3",
    "torque_per_stress_nm_per_mpa",
    "theta_at",
    "strain_rate_at",
    "rate_hardened_stress_at",
    "yield_stress_at",
    "shear_flow_stress_at",
    "friction_shear_stress_at",
    "contact_shear_stress_at",
    "contact_torque_at",
    "torque_sensitivity_at",
    "process_torque_at",
    "theta",
    "strain_rate_per_s",
    "yield_stress_mpa",
    "shear_flow_stress_mpa",
    "friction_shear_stress_mpa",
    "contact_shear_stress_mpa",
    "contact_stress_derivative",
    "contact_torque_nm",
    "process_torque_nm",
    "process_torque_sensitivity_nm_per_k",
]
