"""Torque correction ΔM(v, F_z) of a calibration (spec §9: an extension outside §1–§8).

The twin's spindle-torque model (eq. 9) becomes M̂_s = M_p + M_a + M_I + ΔM with one
ΔM per weld, evaluated at the weld's nominal welding speed and axial force
(``[experiment] welding_speed_mm_min``, ``axial_force_n``). Without a ``[calibration]``
ΔM = 0 and the arithmetic is exactly §4. The submodels and their fit are in
docs/calibration.md (:mod:`fswlog.calibrate`).
"""

from __future__ import annotations

from ..errors import ParameterError
from ..params import Calibration, Experiment


def correction_row(cal: Calibration, alloy: str) -> tuple[float, ...]:
    """The coefficients of *cal* for *alloy* (its own row, else the ``"*"`` row).

    Raises
    ------
    ParameterError
        If *cal* has neither a row for *alloy* nor a ``"*"`` row.
    """
    for name in (alloy, "*"):
        if name in cal.alloys:
            return cal.coefficients_nm[cal.alloys.index(name)]
    raise ParameterError(f"has no torque correction for alloy {alloy!r} (it has "
                         f"{', '.join(repr(a) for a in cal.alloys)})", where="[calibration] alloys")


def torque_correction_at(coefficients: tuple[float, ...], v_mm_min: float, F_z_n: float,
                         v_ref_mm_min: float, F_ref_n: float) -> float:
    """ΔM(v, F_z) of one coefficient row [N·m].

    ``constant``: ΔM = c0; ``linear``: ΔM = c0 + c_v·(v − v_ref) + c_F·(F_z − F_ref).

    Parameters
    ----------
    coefficients
        ``(c0,)`` [N·m] or ``(c0, c_v, c_F)`` [N·m, N·m/(mm/min), N·m/N].
    v_mm_min, F_z_n
        Welding speed [mm/min] and axial force [N] of the weld.
    v_ref_mm_min, F_ref_n
        Reference point of the fit [mm/min], [N].
    """
    if len(coefficients) == 1:
        return coefficients[0]
    c0, c_v, c_F = coefficients
    return c0 + c_v * (v_mm_min - v_ref_mm_min) + c_F * (F_z_n - F_ref_n)


def process_point(exp: Experiment) -> tuple[float, float]:
    """The weld's nominal (v [mm/min], F_z [N]) from ``[experiment]``.

    Raises
    ------
    ParameterError
        If either is not set (a linear correction needs both).
    """
    e = exp.experiment
    for key in ("welding_speed_mm_min", "axial_force_n"):
        if getattr(e, key) is None:
            raise ParameterError("a linear torque correction needs the weld's nominal "
                                 "welding speed and axial force", where=f"[experiment] {key}")
    return float(e.welding_speed_mm_min or 0.0), float(e.axial_force_n or 0.0)


def torque_correction_nm(exp: Experiment) -> float:
    """ΔM of *exp*'s ``[calibration]`` for this weld (0.0 without one). [N·m]"""
    cal = exp.calibration
    if cal is None:
        return 0.0
    row = correction_row(cal, exp.experiment.alloy)
    if len(row) == 1:
        return row[0]
    v, F = process_point(exp)
    return torque_correction_at(row, v, F, cal.v_ref_mm_min, cal.F_ref_n)


__all__ = ["correction_row", "torque_correction_at", "process_point", "torque_correction_nm"]
