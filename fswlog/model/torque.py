"""Process torque model M_p(T, n, F_z): spec §3, eqs. (1)–(8) of the paper.

One function per equation. Every function takes Python/NumPy scalars or array-likes:

* scalars (``int``, ``float``, ``numpy.float64``) are evaluated with :mod:`math`
  (the platform's C library), exactly as the compiled kernel evaluates them, so the
  reference engine and the numba kernel agree bit for bit;
* anything else is converted to a ``float64`` array and evaluated with NumPy ufuncs,
  which may differ from the scalar path in the last bit (NumPy ships its own
  vectorised ``log``/``tanh``/``pow``), far inside the spec's 1e-9 tolerance.

Where a per-run constant can be factored out of a formula without leaving the spec's
tolerance, the function is written in that factored order (e.g.
M_p = (2π·G/1000)·τ_c), so that :mod:`fswlog.model.kernel` can precompute the constant
and still produce the same bits.

References
----------
M. E. Sigl, A. Bachmann, T. Mair, M. F. Zaeh, "Torque-Based Temperature Control in
Friction Stir Welding by Using a Digital Twin", Metals 10(7):914, 2020,
doi:10.3390/met10070914 — eqs. (1)–(8), Table A1.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..params import FRICTION_VARIANTS, Material, Tool

#: Shortcut threshold of the contact condition: for (τ_f/τ_s)^j ≥ 20, tanh rounds to
#: exactly 1.0 in double precision (1 − tanh(20) ≈ 8.5e-18 < 2⁻⁵⁴), so τ_c = τ_s exactly.
#: The compiled kernel skips tanh and pow there; the reference path does not need to.
TANH_SATURATION_ARG = 20.0

#: Sliding limit of the contact condition: where (τ_f/τ_s)^j is below the smallest normal
#: double it has lost its precision or underflowed to 0, and tanh(·)^(1/j) would give
#: τ_c = 0 where eq. (3) tends to τ_f. There τ_c = τ_f (and ∂τ_c/∂τ_s = 0) is taken, so
#: M_p stays non-increasing in T for every j > 0. (For j = 2 this only happens at
#: τ_f/τ_s < 1.5e-154, never for a measured force.)
SLIDING_LIMIT_ARG = 2.2250738585072014e-308  # sys.float_info.min


def _pow(q: float, j: float) -> float:
    """q^j for q > 0 as C's pow computes it: inf where it overflows (CPython raises)."""
    try:
        return q ** j
    except OverflowError:
        return math.inf

_INV_SQRT3 = 1.0 / math.sqrt(3.0)
_TWO_PI = 2.0 * math.pi

ArrayLike = Any  # float or array-like of floats


def _is_scalar(*values: Any) -> bool:
    return all(isinstance(v, (int, float)) for v in values)


def _arr(value: Any) -> Any:
    """Scalars pass through; everything else becomes a float64 array."""
    return value if isinstance(value, (int, float)) else np.asarray(value, dtype=np.float64)


def _clip(u: Any, lo: float, hi: float) -> Any:
    if isinstance(u, np.ndarray):
        return np.clip(u, lo, hi)
    return lo if u < lo else hi if u > hi else u


# --- eq. (6), temperature term -----------------------------------------------------------


def theta(T_c: ArrayLike, material: Material) -> ArrayLike:
    """Homologous temperature θ of the Johnson–Cook softening term, eq. (6) (spec §3 step 1).

    θ = clip((T − T_∞)/(T_m − T_∞), 0, 1): 0 at room temperature, 1 at the melting point,
    held at 0 below T_∞ and at 1 above T_m.

    Parameters
    ----------
    T_c
        Shear-zone temperature T. [°C]
    material
        Material parameters; uses ``T_inf_c`` (T_∞) [°C] and ``T_m_c`` (T_m) [°C].

    Returns
    -------
    θ in [0, 1]. [-]
    """
    T = _arr(T_c)
    u = (T - material.T_inf_c) / (material.T_m_c - material.T_inf_c)
    return _clip(u, 0.0, 1.0)


# --- eq. (7) -------------------------------------------------------------------------------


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


# --- eq. (8) -------------------------------------------------------------------------------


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


def strain_rate_per_s(n_rpm: ArrayLike, material: Material, tool: Tool) -> ArrayLike:
    """Mean shear rate of the shear zone, eq. (8) (spec §3 step 3).

    ε̇ = max((2π·|n|/(8·w))·(3·r_p + r_s)/60, ε̇₀). The factor 1/60 turns the spindle
    speed from 1/min into 1/s; lengths stay in mm (they cancel). The floor at ε̇₀ is the
    spec's [choice]: it keeps ln(ε̇/ε̇₀) ≥ 0 when the spindle stands. Evaluated as
    :func:`strain_rate_coefficient`·|n| (within an ulp of the printed order).

    Parameters
    ----------
    n_rpm
        Spindle speed n. [1/min]
    material
        Uses ``w_mm`` (shear-layer width w) [mm] and ``eps0_per_s`` (ε̇₀) [1/s].
    tool
        Uses ``r_p_mm`` (probe tip radius r_p) [mm] and ``r_s_mm`` (shoulder radius
        r_s) [mm].

    Returns
    -------
    ε̇ ≥ ε̇₀. [1/s]
    """
    n = _arr(n_rpm)
    rate = strain_rate_coefficient(material, tool) * abs(n)
    if isinstance(rate, np.ndarray):
        return np.maximum(rate, material.eps0_per_s)
    return max(rate, material.eps0_per_s)


# --- eq. (6) -------------------------------------------------------------------------------


def yield_stress_mpa(theta: ArrayLike, eps_dot_per_s: ArrayLike, material: Material) -> ArrayLike:
    """Johnson–Cook yield stress, eq. (6) (spec §3 step 4).

    σ_y = (A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀))·(1 − θ^m), with ε = A/E from eq. (7).

    Parameters
    ----------
    theta
        Homologous temperature θ from :func:`theta`. [-]
    eps_dot_per_s
        Strain rate ε̇ from :func:`strain_rate_per_s`. [1/s]
    material
        Uses ``A_mpa``, ``B_mpa`` [MPa], ``k``, ``C``, ``m`` [-], ``eps0_per_s`` [1/s],
        ``E_mpa`` [MPa].

    Returns
    -------
    σ_y ≥ 0 (zero at θ = 1). [MPa]
    """
    th, rate = _arr(theta), _arr(eps_dot_per_s)
    log = math.log if _is_scalar(rate) else np.log
    return (strain_hardening_stress_mpa(material)
            * (1.0 + material.C * log(rate / material.eps0_per_s))
            * (1.0 - th ** material.m))


# --- eq. (5) -------------------------------------------------------------------------------


def shear_flow_stress_mpa(sigma_y_mpa: ArrayLike) -> ArrayLike:
    """Shear flow stress from the von Mises criterion, eq. (5) (spec §3 step 5): τ_s = σ_y/√3,
    evaluated as σ_y·(1/√3) (a multiplication: this sits on the observer's critical path).

    Parameters
    ----------
    sigma_y_mpa
        Yield stress σ_y. [MPa]

    Returns
    -------
    τ_s. [MPa]
    """
    return _arr(sigma_y_mpa) * _INV_SQRT3


# --- eq. (4) -------------------------------------------------------------------------------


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


def friction_shear_stress_mpa(F_z_n: ArrayLike, material: Material, tool: Tool,
                              friction: str = "seed") -> ArrayLike:
    """Frictional shear stress τ_f (Coulomb's law on the shoulder), eq. (4) (spec §3 step 6).

    ``seed`` (default): τ_f = μ·F_z/(π·(r_s/1000)³)/10⁶ — eq. (4) exactly as printed,
    evaluated in SI base units. It is not dimensionally a stress; its size (≈ 1000 MPa
    at 8 kN) puts the contact into full sticking, τ_c ≈ τ_s.
    ``coulomb``: τ_f = μ·F_z/(π·r_s²), the shoulder pressure times μ. See docs/model.md
    for why ``seed`` is the default. Evaluated as
    :func:`friction_coefficient_mpa_per_n`·F_z.

    Parameters
    ----------
    F_z_n
        Axial force F_z (magnitude). [N]
    material
        Uses ``mu`` (friction coefficient μ). [-]
    tool
        Uses ``r_s_mm`` (shoulder radius r_s). [mm]
    friction
        ``"seed"`` or ``"coulomb"``.

    Returns
    -------
    τ_f. [MPa]
    """
    return friction_coefficient_mpa_per_n(material, tool, friction) * _arr(F_z_n)


# --- eq. (3) -------------------------------------------------------------------------------


def contact_shear_stress_mpa(tau_s_mpa: ArrayLike, tau_f_mpa: ArrayLike, j: float) -> ArrayLike:
    """Contact shear stress from Shaw's friction law, eq. (3) (spec §3 step 7).

    τ_c = τ_s·(tanh((τ_f/τ_s)^j))^(1/j) if τ_s > 0 and τ_f > 0, else 0. It tends to τ_f
    for τ_f ≪ τ_s (sliding) and to τ_s for τ_f ≫ τ_s (sticking).

    Parameters
    ----------
    tau_s_mpa
        Shear flow stress τ_s. [MPa]
    tau_f_mpa
        Frictional shear stress τ_f. [MPa]
    j
        Contact-condition exponent (sliding/sticking transition). [-]

    Returns
    -------
    τ_c. [MPa]
    """
    ts, tf = _arr(tau_s_mpa), _arr(tau_f_mpa)
    if _is_scalar(ts, tf):
        if ts > 0.0 and tf > 0.0:
            p = _pow(tf / ts, j)
            if p < SLIDING_LIMIT_ARG:
                return tf
            return ts * math.tanh(p) ** (1.0 / j)
        return 0.0
    ts, tf = np.broadcast_arrays(np.asarray(ts, float), np.asarray(tf, float))
    out = np.zeros(ts.shape)
    ok = (ts > 0.0) & (tf > 0.0)
    s, f = ts[ok], tf[ok]
    with np.errstate(over="ignore"):
        p = (f / s) ** j
    out[ok] = np.where(p < SLIDING_LIMIT_ARG, f, s * np.tanh(p) ** (1.0 / j))
    return out


# --- eq. (2) -------------------------------------------------------------------------------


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


def contact_torque_nm(tau_c_mpa: ArrayLike, tool: Tool) -> ArrayLike:
    """Process torque from the contact shear stress, eq. (2) (spec §3 step 9).

    M_p = 2π·τ_c·G/1000, evaluated as (2π·G/1000)·τ_c (one rounding apart from the
    left-to-right order, so that the per-run prefactor can be precomputed).

    Parameters
    ----------
    tau_c_mpa
        Contact shear stress τ_c. [MPa]
    tool
        Tool geometry, see :func:`geometry_factor_mm3`.

    Returns
    -------
    M_p. [N·m]
    """
    return torque_per_stress_nm_per_mpa(tool) * _arr(tau_c_mpa)


# --- eqs. (1)–(8) combined -------------------------------------------------------------------


def process_torque_nm(T_c: ArrayLike, n_rpm: ArrayLike, F_z_n: ArrayLike, material: Material,
                      tool: Tool, friction: str = "seed") -> ArrayLike:
    """Process torque M_p(T, n, F_z) of the torque model, eqs. (1)–(8) (spec §3).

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
    M_p ≥ 0, non-increasing in T. [N·m]
    """
    th = theta(T_c, material)
    sigma_y = yield_stress_mpa(th, strain_rate_per_s(n_rpm, material, tool), material)
    tau_s = shear_flow_stress_mpa(sigma_y)
    tau_f = friction_shear_stress_mpa(F_z_n, material, tool, friction)
    return contact_torque_nm(contact_shear_stress_mpa(tau_s, tau_f, material.j), tool)


def contact_stress_derivative(tau_s_mpa: ArrayLike, tau_f_mpa: ArrayLike, j: float) -> ArrayLike:
    """∂τ_c/∂τ_s of eq. (3) at constant τ_f. [-]

    With q = τ_f/τ_s, p = q^j, t = tanh(p) and h = t^(1/j):
    ∂τ_c/∂τ_s = h·(1 − p·(1 − t)·(1 + t)/t), which is 1 in full sticking (t = 1) and
    tends to 0 in pure sliding. Zero where τ_c is identically zero (τ_s ≤ 0 or τ_f ≤ 0).
    """
    ts, tf = _arr(tau_s_mpa), _arr(tau_f_mpa)
    if _is_scalar(ts, tf):
        if not (ts > 0.0 and tf > 0.0):
            return 0.0
        p = _pow(tf / ts, j)
        if p < SLIDING_LIMIT_ARG:
            return 0.0
        t = math.tanh(p)
        if t >= 1.0:
            return 1.0
        if t <= 0.0:
            return 0.0
        return t ** (1.0 / j) * (1.0 - p * ((1.0 - t) * (1.0 + t)) / t)
    ts, tf = np.broadcast_arrays(np.asarray(ts, float), np.asarray(tf, float))
    out = np.zeros(ts.shape)
    ok = (ts > 0.0) & (tf > 0.0)
    with np.errstate(over="ignore"):
        p = (tf[ok] / ts[ok]) ** j
    t = np.tanh(p)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = t ** (1.0 / j) * (1.0 - p * ((1.0 - t) * (1.0 + t)) / t)
    out[ok] = np.where((t >= 1.0) & (p >= SLIDING_LIMIT_ARG), 1.0,
                       np.where((t <= 0.0) | (p < SLIDING_LIMIT_ARG), 0.0, d))
    return out


def process_torque_sensitivity_nm_per_k(T_c: ArrayLike, n_rpm: ArrayLike, F_z_n: ArrayLike,
                                        material: Material, tool: Tool,
                                        friction: str = "seed") -> ArrayLike:
    """Sensitivity |∂M_p/∂T| of the process torque to the temperature (analytic).

    By the chain rule through eqs. (2), (3), (5) and (6):

    ∂M_p/∂T = (2π·G/1000) · ∂τ_c/∂τ_s · (1/√3) · ∂σ_y/∂T, with
    ∂σ_y/∂T = −(A + B·ε^k)·(1 + C·ln(ε̇/ε̇₀))·m·θ^(m−1)/(T_m − T_∞)

    and ∂τ_c/∂τ_s from :func:`contact_stress_derivative`. θ^(m−1) is evaluated as θ^m/θ
    (reusing θ^m of the torque), the divisions by T_m − T_∞ and √3 as multiplications.
    The result is zero where θ is clipped, i.e. for T ≤ T_∞ or T ≥ T_m (at the clamps
    themselves the one-sided derivatives differ; the clamped side is reported), and
    where τ_c is identically zero (F_z = 0). The soft sensor can only resolve T where
    this is well above zero: T̂ moves by e/sensitivity for a torque error e.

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
    T = _arr(T_c)
    dT = material.T_m_c - material.T_inf_c
    u = (T - material.T_inf_c) / dT
    th = _clip(u, 0.0, 1.0)
    th_m = th ** material.m
    rate = strain_rate_per_s(n_rpm, material, tool)
    scalar = _is_scalar(T, rate)
    log = math.log if _is_scalar(rate) else np.log
    strength = strain_hardening_stress_mpa(material) * (1.0 + material.C * log(
        rate / material.eps0_per_s))
    tau_s = strength * (1.0 - th_m) * _INV_SQRT3
    tau_f = friction_shear_stress_mpa(F_z_n, material, tool, friction)
    dtau_c = contact_stress_derivative(tau_s, tau_f, material.j)
    if scalar and _is_scalar(dtau_c):
        if not (0.0 < u < 1.0):
            return 0.0
        dsigma = -strength * material.m * (th_m / th) * (1.0 / dT)
        return abs(torque_per_stress_nm_per_mpa(tool) * dtau_c * (dsigma * _INV_SQRT3))
    u, th, th_m, strength, dtau_c = np.broadcast_arrays(
        *(np.asarray(v, float) for v in (u, th, th_m, strength, dtau_c)))
    interior = (u > 0.0) & (u < 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        dsigma = -strength * material.m * (th_m / th) * (1.0 / dT)
        sens = np.abs(torque_per_stress_nm_per_mpa(tool) * dtau_c * (dsigma * _INV_SQRT3))
    return np.where(interior, sens, 0.0)


__all__ = [
    "TANH_SATURATION_ARG",
    "SLIDING_LIMIT_ARG",
    "theta",
    "strain",
    "strain_hardening_stress_mpa",
    "strain_rate_coefficient",
    "strain_rate_per_s",
    "yield_stress_mpa",
    "shear_flow_stress_mpa",
    "friction_terms",
    "friction_coefficient_mpa_per_n",
    "friction_shear_stress_mpa",
    "contact_shear_stress_mpa",
    "geometry_factor_mm3",
    "torque_per_stress_nm_per_mpa",
    "contact_torque_nm",
    "process_torque_nm",
    "contact_stress_derivative",
    "process_torque_sensitivity_nm_per_k",
]
