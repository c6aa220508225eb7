"""Spindle torque model: idle torque (Table A2), the speed-derivative filter and the
acceleration torque, eq. (10) — spec §4 steps 1–4. Eq. (9) itself (M̂_s = M_p + M_a + M_I)
is one addition in :func:`fswlog.model.observer.step`.

The per-sample equations (marked with :func:`fswlog.model.jit.scalar`) take plain floats;
the reference engine calls them as Python, the compiled kernel and the plant inline the
same source through numba. :func:`idle_torque_nm` is the record API for scalars and arrays.

References
----------
M. E. Sigl et al., Metals 10(7):914, 2020, doi:10.3390/met10070914 — eqs. (9), (10),
Table A2.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from .jit import scalar

_TWO_PI = 2.0 * math.pi


@lru_cache(maxsize=16)
def idle_table_arrays(table: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """The idle-torque table as two read-only float64 arrays (speeds [1/min], torques [N·m]).

    Parameters
    ----------
    table
        Pairs (n [1/min], M_I [N·m]) with strictly increasing speeds, e.g.
        ``exp.twin.idle_torque_table``.
    """
    xs = np.array([float(r[0]) for r in table], dtype=np.float64)
    ys = np.array([float(r[1]) for r in table], dtype=np.float64)
    xs.setflags(write=False)
    ys.setflags(write=False)
    return xs, ys


@lru_cache(maxsize=16)
def idle_table_slopes(table: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Slopes (M_{i+1} − M_i)/(n_{i+1} − n_i) of the table's segments, read-only
    (length one less than the table; empty for a one-point table). [N·m·min]"""
    xs, ys = idle_table_arrays(table)
    slopes = np.diff(ys) / np.diff(xs)
    slopes.setflags(write=False)
    return slopes


@scalar
def idle_torque_at(n_rpm: float, xs: Any, ys: Any, slopes: Any, seg: int) -> tuple[float, int]:
    """Idle (no-load) torque M_I(|n|) of the spindle, Table A2 (spec §4 step 4).

    Linear interpolation between the table points, M_I = M_i + s_i·(|n| − n_i) for
    n_i ≤ |n| < n_{i+1}, with the segment slope s_i = (M_{i+1} − M_i)/(n_{i+1} − n_i);
    below the first and above the last point the end values are held. The segment is
    searched from *seg* (the one found for the previous sample), which gives the same
    segment as a bisection from any start.

    Parameters
    ----------
    n_rpm
        Spindle speed n (its magnitude is used). [1/min]
    xs, ys
        Table speeds [1/min] (strictly increasing) and torques [N·m]
        (:func:`idle_table_arrays`; arrays or lists).
    slopes
        Segment slopes (:func:`idle_table_slopes`). [N·m·min]
    seg
        Segment index to start the search from (0 if unknown).

    Returns
    -------
    (M_I [N·m], NaN for a NaN speed; the segment index for the next call)
    """
    n = abs(n_rpm)
    last = len(xs) - 1
    if n != n:
        return math.nan, seg
    if n <= xs[0]:
        return ys[0], seg
    if n >= xs[last]:
        return ys[last], seg
    while seg > 0 and xs[seg] > n:
        seg -= 1
    while seg < last - 1 and xs[seg + 1] <= n:
        seg += 1
    return ys[seg] + slopes[seg] * (n - xs[seg]), seg


@lru_cache(maxsize=16)
def _table_lists(
        table: tuple[tuple[float, float], ...]) -> tuple[list[float], list[float], list[float]]:
    xs, ys = idle_table_arrays(table)
    return xs.tolist(), ys.tolist(), idle_table_slopes(table).tolist()


def idle_torque_nm(n_rpm: Any, table: tuple[tuple[float, float], ...]) -> Any:
    """Idle torque M_I(|n|) of Table A2 (:func:`idle_torque_at`) for a scalar or an array.

    Parameters
    ----------
    n_rpm
        Spindle speed n (its magnitude is used). [1/min]
    table
        Pairs (n [1/min], M_I [N·m]) with strictly increasing speeds, e.g.
        ``exp.twin.idle_torque_table``.

    Returns
    -------
    M_I (NaN for a NaN speed). [N·m]
    """
    xs, ys, slopes = _table_lists(table)
    if isinstance(n_rpm, (int, float)):
        return idle_torque_at(float(n_rpm), xs, ys, slopes, 0)[0]
    n = np.asarray(n_rpm, dtype=np.float64)
    out = np.empty(n.size)
    seg = 0
    for i, v in enumerate(n.ravel().tolist()):
        out[i], seg = idle_torque_at(v, xs, ys, slopes, seg)
    return out.reshape(n.shape)


def speed_filter_gain(sample_period_s: float, tau_d_s: float) -> float:
    """Gain T_s/(τ_d + T_s) of the first-order speed filter (spec §4 step 1). [-]

    Parameters
    ----------
    sample_period_s
        Sample period T_s. [s]
    tau_d_s
        Filter time constant τ_d (``exp.twin.tau_d_s``). [s]
    """
    return sample_period_s / (tau_d_s + sample_period_s)


@scalar
def filtered_speed_rpm(n_f_prev_rpm: float, n_rpm: float, gain: float) -> float:
    """One step of the speed filter (spec §4 step 1): n_f,k = n_f,k−1 + g·(n_k − n_f,k−1).

    Parameters
    ----------
    n_f_prev_rpm
        Filtered speed of the previous step, n_f,k−1. [1/min]
    n_rpm
        Measured speed n_k. [1/min]
    gain
        g from :func:`speed_filter_gain`. [-]

    Returns
    -------
    n_f,k. [1/min]
    """
    return n_f_prev_rpm + gain * (n_rpm - n_f_prev_rpm)


@scalar
def speed_derivative_rpm_per_s(n_f_rpm: float, n_f_prev_rpm: float,
                               sample_period_s: float) -> float:
    """Speed derivative by backward difference of the filtered speed (spec §4 step 2):
    ṅ_k = (n_f,k − n_f,k−1)/T_s.

    Parameters
    ----------
    n_f_rpm, n_f_prev_rpm
        Filtered speed at steps k and k−1. [1/min]
    sample_period_s
        Sample period T_s. [s]

    Returns
    -------
    ṅ_k. [1/(min·s)]
    """
    return (n_f_rpm - n_f_prev_rpm) / sample_period_s


def acceleration_torque_nm(n_dot_rpm_per_s: float, inertia_kg_m2: float) -> float:
    """Acceleration torque of the spindle, eq. (10) (spec §4 step 3): M_a = I·ṅ·2π/60.

    The factor 2π/60 turns 1/(min·s) into rad/s². Evaluated as (I·2π/60)·ṅ, with the
    per-run factor from :func:`acceleration_torque_coefficient`.

    Parameters
    ----------
    n_dot_rpm_per_s
        Speed derivative ṅ. [1/(min·s)]
    inertia_kg_m2
        Moment of inertia I of the spindle. [kg·m²]

    Returns
    -------
    M_a (negative while the spindle slows down). [N·m]
    """
    return acceleration_torque_at(n_dot_rpm_per_s,
                                  acceleration_torque_coefficient(inertia_kg_m2))


@scalar
def acceleration_torque_at(n_dot_rpm_per_s: float, accel_coef: float) -> float:
    """Acceleration torque of eq. (10), M_a = (I·2π/60)·ṅ, with the per-run factor.

    Parameters
    ----------
    n_dot_rpm_per_s
        Speed derivative ṅ. [1/(min·s)]
    accel_coef
        I·2π/60 (:func:`acceleration_torque_coefficient`). [N·m per 1/(min·s)]

    Returns
    -------
    M_a. [N·m]
    """
    return accel_coef * n_dot_rpm_per_s


def acceleration_torque_coefficient(inertia_kg_m2: float) -> float:
    """Per-run factor I·2π/60 of eq. (10). [N·m per 1/(min·s)]

    Parameters
    ----------
    inertia_kg_m2
        Moment of inertia I. [kg·m²]
    """
    return inertia_kg_m2 * _TWO_PI / 60.0


def speed_derivative_series(n_rpm: Any, sample_period_s: float,
                            tau_d_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Run the speed filter and the derivative (spec §4 steps 1–2) over a series of
    finite speeds, starting at rest on the first sample (ṅ_0 = 0).

    Parameters
    ----------
    n_rpm
        Measured speeds n_0 … n_{N−1} (finite). [1/min]
    sample_period_s
        Sample period T_s. [s]
    tau_d_s
        Filter time constant τ_d. [s]

    Returns
    -------
    (n_f, ṅ): filtered speed [1/min] and its derivative [1/(min·s)].
    """
    n = np.asarray(n_rpm, dtype=np.float64).tolist()
    gain = speed_filter_gain(sample_period_s, tau_d_s)
    n_f = np.empty(len(n))
    n_dot = np.empty(len(n))
    prev = n[0] if n else 0.0
    for k, nk in enumerate(n):
        cur = filtered_speed_rpm(prev, nk, gain)
        n_f[k] = cur
        n_dot[k] = speed_derivative_rpm_per_s(cur, prev, sample_period_s)
        prev = cur
    return n_f, n_dot


__all__ = [
    "idle_table_arrays",
    "idle_table_slopes",
    "idle_torque_at",
    "idle_torque_nm",
    "speed_filter_gain",
    "filtered_speed_rpm",
    "speed_derivative_rpm_per_s",
    "acceleration_torque_nm",
    "acceleration_torque_at",
    "acceleration_torque_coefficient",
    "speed_derivative_series",
]
