"""Observer stability and sub-steps (spec §9 "Observer stability and the log rate").

Step 8 of spec §4 is a forward-Euler integrator of the torque error. Linearised around
the estimate (e ≈ −s·ΔT̂ with s = |∂M_p/∂T|), one integration step of length h moves
the estimate by −K_i·h·s times its error, so the *loop gain* of a step is

    g = K_i · h · |∂M_p/∂T|,   h = T_s / N

with N observer sub-steps per logged sample. The iteration converges without ringing
for g ≤ 1, rings for 1 < g < 2 and diverges (to the clamps) for g ≥ 2; the proportional
path lowers that limit to 2 − 2·K_p·s (Jury's test of the two-step recursion), about
1.7 with the paper's K_p and s. ``substeps = "auto"`` picks the smallest N with
g ≤ :data:`AUTO_TARGET` = 1 for the largest sensitivity the model can reach in the weld
range (:func:`sensitivity_bound`): a margin of two to the K_p = 0 limit, still below the
K_p limit while K_p·s ≤ 0.5. At 1 kHz with the paper's gains that is N = 1 (g ≤ 0.97
for EN AW-6082-T6, 0.43 for EN AW-5083-H111), so §4 is unchanged bit for bit.
docs/model.md has the argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import Experiment
from . import torque

#: Loop gain ``auto`` aims at (no ringing; half the limit).
AUTO_TARGET = 1.0
#: Loop gain from which a replay warns that the observer is near instability.
WARN_GAIN = 1.5
#: Loop gain at and above which the linearised observer diverges.
LIMIT_GAIN = 2.0
#: Largest N ``auto`` chooses (10 Hz logs need about 100).
MAX_SUBSTEPS = 10_000
#: Lower end of the temperature range the bound is taken over, as θ (below it the tool
#: is not welding; for m < 1 the sensitivity grows without bound towards T_∞).
THETA_MIN = 0.1
_GRID = 181


def sensitivity_bound(exp: Experiment) -> float:
    """Largest |∂M_p/∂T| [N·m/K] over θ ∈ [:data:`THETA_MIN`, 1), at the top speed of the
    idle-torque table (the strain rate raises M_p) and full sticking (an upper bound for
    any force: ∂τ_c/∂τ_s ≤ 1)."""
    mat, tool = exp.material, exp.tool
    strength = torque.strain_hardening_stress_mpa(mat)
    rate = torque.strain_rate_coefficient(mat, tool)
    friction = torque.friction_coefficient_mpa_per_n(mat, tool, exp.twin.friction)
    q_sat = torque.sticking_ratio(mat.j)
    per_stress = torque.torque_per_stress_nm_per_mpa(tool)
    n_top = max(r[0] for r in exp.twin.idle_torque_table)
    F_stick = 1.0e12
    best = 0.0
    for i in range(_GRID):
        theta = THETA_MIN + (1.0 - THETA_MIN) * i / _GRID
        T = mat.T_inf_c + theta * (mat.T_m_c - mat.T_inf_c)
        _, s = torque.process_torque_at(T, n_top, F_stick, mat.T_inf_c, mat.T_m_c, mat.m,
                                        strength, mat.C, mat.eps0_per_s, rate, friction,
                                        mat.j, q_sat, per_stress)
        best = max(best, s)
    return best


def loop_gain(K_i: float, step_s: float, sensitivity_nm_per_k: float) -> float:
    """g = K_i·h·|∂M_p/∂T| of one integration step of length *h* [s] (K_i in
    K/(N·m·s), sensitivity in N·m/K). [-]"""
    return K_i * step_s * sensitivity_nm_per_k


def resolve_substeps(exp: Experiment, sample_period_s: float) -> int:
    """N of ``exp.twin.substeps`` at sample period T_s [s]: the integer as given, or for
    ``"auto"`` the smallest N ≥ 1 with K_i·(T_s/N)·:func:`sensitivity_bound` ≤
    :data:`AUTO_TARGET` (at most :data:`MAX_SUBSTEPS`)."""
    sub = exp.twin.substeps
    if sub != "auto":
        return int(sub)
    g1 = loop_gain(exp.twin.K_i, sample_period_s, _cached_bound(exp))
    return int(min(max(1, math.ceil(g1 / AUTO_TARGET)), MAX_SUBSTEPS))


_bounds: list[tuple[Experiment, float]] = []


def _cached_bound(exp: Experiment) -> float:
    for e, b in _bounds:
        if e is exp:
            return b
    b = sensitivity_bound(exp)
    _bounds.insert(0, (exp, b))
    del _bounds[8:]
    return b


@dataclass(frozen=True, slots=True)
class LoopGain:
    """The observer's loop gain over a window of a replay.

    Attributes
    ----------
    max_gain
        Largest g = K_i·(T_s/N)·|∂M_p/∂T| over the window (NaN: no finite sensitivity). [-]
    sample_period_s
        Logged sample period T_s. [s]
    substeps
        N used.
    warning
        :func:`stability_warning` text, or None.
    """

    max_gain: float
    sample_period_s: float
    substeps: int
    warning: str | None


def replay_loop_gain(exp: Experiment, sample_period_s: float, sensitivity_nm_per_k: Any,
                     window: Any = None, saturated: Any = None) -> LoopGain:
    """Largest loop gain of a replay over the rows *window* selects (a bool mask; None:
    every row), from its ``torque_sensitivity_nm_per_k`` output [N·m/K].

    At a clamp (T̂ = T_∞ or T_m) the model's sensitivity is 0 although the estimate got
    there by diverging: rows flagged *saturated* count with :func:`sensitivity_bound`,
    the sensitivity just inside the clamp.

    Parameters
    ----------
    exp
        Parameters of the replay (``twin.K_i``, ``twin.substeps``).
    sample_period_s
        Logged sample period T_s. [s]
    sensitivity_nm_per_k
        |∂M_p/∂T| per row (NaN on skipped steps). [N·m/K]
    window
        Rows to take the maximum over (e.g. the weld phase).
    saturated
        The replay's ``observer_saturated`` flag per row (1.0 at a clamp), or None.
    """
    s = np.asarray(sensitivity_nm_per_k, dtype=np.float64)
    rows = np.ones(s.shape, dtype=bool) if window is None else np.asarray(window, dtype=bool)
    s = s[rows]
    s = s[np.isfinite(s)]
    sat = saturated is not None and bool(np.any(np.asarray(saturated)[rows] == 1.0))
    return loop_gain_of(exp, sample_period_s, float(s.max()) if s.size else math.nan, sat)


def loop_gain_of(exp: Experiment, sample_period_s: float, max_sensitivity_nm_per_k: float,
                 saturated: bool = False) -> LoopGain:
    """The :class:`LoopGain` of a replay whose largest finite |∂M_p/∂T| was
    *max_sensitivity_nm_per_k* [N·m/K] (NaN: none) and whose estimate reached a clamp
    (*saturated*: counts with :func:`sensitivity_bound`)."""
    n_sub = resolve_substeps(exp, sample_period_s)
    top = max_sensitivity_nm_per_k
    if saturated:
        top = max(_cached_bound(exp), 0.0 if math.isnan(top) else top)
    g = loop_gain(exp.twin.K_i, sample_period_s / n_sub, top) if math.isfinite(top) else math.nan
    return LoopGain(g, float(sample_period_s), n_sub,
                    stability_warning(g, sample_period_s, n_sub))


def stability_warning(max_gain: float, sample_period_s: float, substeps: int) -> str | None:
    """The warning for a replay whose largest loop gain over the weld phase is
    *max_gain*, or None below :data:`WARN_GAIN`."""
    if not math.isfinite(max_gain) or max_gain < WARN_GAIN:
        return None
    state = "past the stability limit 2" if max_gain >= LIMIT_GAIN else "near instability"
    return (f"observer loop gain K_i·T_s/N·|∂M_p/∂T| reaches {max_gain:.2f} in the weld "
            f"phase ({state}) at the sample period {sample_period_s:g} s with {substeps} "
            "sub-step(s): set twin.substeps (\"auto\" or larger) or lower twin.K_i")


__all__ = ["LoopGain", "replay_loop_gain", "loop_gain_of", "AUTO_TARGET", "WARN_GAIN", "LIMIT_GAIN",
           "MAX_SUBSTEPS", "THETA_MIN", "sensitivity_bound", "loop_gain", "resolve_substeps",
           "stability_warning"]
