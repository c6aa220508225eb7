"""The one parameter record of a replay: every per-run constant of spec §3–§5.

:class:`ReplayParameters` is computed once per run from an
:class:`~fswlog.params.Experiment` and a sample period by the per-run functions of
:mod:`~fswlog.model.torque`, :mod:`~fswlog.model.spindle` and :func:`l1_coefficients`
(spec §5 constants). It is a :class:`~typing.NamedTuple` rather than a dataclass because
numba reads a named tuple by field name and by value: the replay loop, the step
functions and the plant use ``p.T_inf_c`` in plain Python and compiled alike, and the
compiled loop keeps every constant in a register instead of reloading it from memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..params import Controller, Experiment
from . import spindle, torque
from .correction import torque_correction_nm
from .stability import resolve_substeps


@dataclass(frozen=True, slots=True)
class L1Coefficients:
    """Per-run constants of spec §5 (closed form).

    Attributes
    ----------
    a
        Predictor pole exp(−T_s/τ_m). [-]
    K, D
        Bilinear-transform terms tan(ω_c·T_s/2) and 1 + √2·K + K². [-]
    b0, b1, b2, a1, a2
        Butterworth filter coefficients (unit DC gain: b0 + b1 + b2 = 1 + a1 + a2). [-]
    """

    a: float
    K: float
    D: float
    b0: float
    b1: float
    b2: float
    a1: float
    a2: float


def l1_coefficients(params: Controller, sample_period_s: float) -> L1Coefficients:
    """Constants of spec §5 for sample period T_s.

    a = exp(−T_s/τ_m); bilinear transform of C(s) = ω_c²/(s² + √2·ω_c·s + ω_c²) with
    prewarping at ω_c: K = tan(ω_c·T_s/2), D = 1 + √2·K + K², b0 = K²/D, b1 = 2·b0,
    b2 = b0, a1 = 2·(K² − 1)/D, a2 = (1 − √2·K + K²)/D.

    Parameters
    ----------
    params
        ``[controller]`` section: uses ``tau_m_s`` (τ_m) [s] and ``omega_c_rad_s``
        (ω_c) [rad/s].
    sample_period_s
        Sample period T_s. [s]
    """
    a = math.exp(-sample_period_s / params.tau_m_s)
    K = math.tan(params.omega_c_rad_s * sample_period_s / 2.0)
    sqrt2 = math.sqrt(2.0)
    D = 1.0 + sqrt2 * K + K ** 2
    b0 = K ** 2 / D
    return L1Coefficients(
        a=a, K=K, D=D, b0=b0, b1=2.0 * b0, b2=b0,
        a1=2.0 * (K ** 2 - 1.0) / D,
        a2=(1.0 - sqrt2 * K + K ** 2) / D,
    )


class ReplayParameters(NamedTuple):
    """Per-run constants of one replay (spec §3–§5), in the units of their sources.

    Attributes
    ----------
    T_inf_c, T_m_c
        T_∞ and T_m. [°C]
    m
        Thermal-softening exponent. [-]
    strength_mpa
        A + B·ε^k (:func:`torque.strain_hardening_stress_mpa`). [MPa]
    C
        Strain-rate coefficient. [-]
    eps0_per_s
        Reference strain rate ε̇₀. [1/s]
    rate_coef
        Strain rate per speed (:func:`torque.strain_rate_coefficient`). [1/s per 1/min]
    friction_coef
        τ_f per axial force (:func:`torque.friction_coefficient_mpa_per_n`). [MPa/N]
    j
        Contact-condition exponent. [-]
    q_sat
        Sticking shortcut threshold of τ_f/τ_s (:func:`torque.sticking_ratio`). [-]
    torque_per_stress
        2π·G/1000 (:func:`torque.torque_per_stress_nm_per_mpa`). [N·m/MPa]
    gain
        Speed-filter gain h/(τ_d + h) of one integration step h. [-]
    T_s
        Integration step h = T_s/N: the sample period divided by the sub-steps. [s]
    accel_coef
        I·2π/60 (:func:`spindle.acceleration_torque_coefficient`). [N·m per 1/(min·s)]
    K_i, K_p
        Observer gains. [K/(N·m·s)], [K/(N·m)]
    threshold
        Ill-conditioning threshold of the sensitivity. [N·m/K]
    a, b0, b1, b2, a1, a2
        L1 constants (:func:`l1_coefficients`). [-]
    K_m
        Reference-model gain. [K·min]
    n_min, n_max
        Command limits. [1/min]
    T_corr
        Offset added to T̂. [K]
    substeps
        Observer sub-steps N per logged sample (:func:`stability.resolve_substeps`), as
        a float (the record is a tuple of floats). [-]
    M_corr_nm
        Torque correction ΔM of a calibration (:func:`correction.torque_correction_nm`;
        0 without one). [N·m]
    """

    T_inf_c: float
    T_m_c: float
    m: float
    strength_mpa: float
    C: float
    eps0_per_s: float
    rate_coef: float
    friction_coef: float
    j: float
    q_sat: float
    torque_per_stress: float
    gain: float
    T_s: float
    accel_coef: float
    K_i: float
    K_p: float
    threshold: float
    a: float
    K_m: float
    b0: float
    b1: float
    b2: float
    a1: float
    a2: float
    n_min: float
    n_max: float
    T_corr: float
    substeps: float = 1.0
    M_corr_nm: float = 0.0

    @classmethod
    def from_experiment(cls, exp: Experiment, sample_period_s: float) -> ReplayParameters:
        """The constants of a replay of *exp* at sample period T_s [s]."""
        mat, tool, tw, ctl = exp.material, exp.tool, exp.twin, exp.controller
        c = l1_coefficients(ctl, sample_period_s)
        n_sub = resolve_substeps(exp, sample_period_s)
        h = sample_period_s / n_sub
        return cls(
            T_inf_c=mat.T_inf_c, T_m_c=mat.T_m_c, m=mat.m,
            strength_mpa=torque.strain_hardening_stress_mpa(mat), C=mat.C,
            eps0_per_s=mat.eps0_per_s, rate_coef=torque.strain_rate_coefficient(mat, tool),
            friction_coef=torque.friction_coefficient_mpa_per_n(mat, tool, tw.friction),
            j=mat.j, q_sat=torque.sticking_ratio(mat.j),
            torque_per_stress=torque.torque_per_stress_nm_per_mpa(tool),
            gain=spindle.speed_filter_gain(h, tw.tau_d_s), T_s=h,
            accel_coef=spindle.acceleration_torque_coefficient(tw.inertia_kg_m2),
            K_i=tw.K_i, K_p=tw.K_p, threshold=tw.sensitivity_threshold_nm_per_k,
            a=c.a, K_m=ctl.K_m, b0=c.b0, b1=c.b1, b2=c.b2, a1=c.a1, a2=c.a2,
            n_min=ctl.n_min_rpm, n_max=ctl.n_max_rpm, T_corr=ctl.T_corr_k,
            substeps=float(n_sub), M_corr_nm=torque_correction_nm(exp),
        )


__all__ = ["L1Coefficients", "l1_coefficients", "ReplayParameters"]
