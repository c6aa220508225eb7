"""The one state record of a replay (spec §4 and §5): what every step carries to the next.

:class:`ReplayState` is the record the engine hands out and takes back; the compiled
kernel and the reference loop read and write it as a float64 array in the order of its
fields (:meth:`ReplayState.to_array`, :meth:`ReplayState.from_array`), addressed through
:data:`Slot`, an :class:`~enum.IntEnum` generated from those fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import Any

import numpy as np

from ..params import Experiment

_NAN = math.nan


@dataclass(frozen=True, slots=True)
class ReplayState:
    """Everything a replay carries from one step to the next (immutable; copy freely).

    Passing the state of one call into the next makes a chunked replay give the same
    bits as one pass. NaN marks "not yet": a hold memory that has seen no finite value,
    a filtered speed before the first step that was not skipped, controller values
    before the first active step.

    Attributes
    ----------
    step
        Steps replayed so far (k of the next step; drives the t_on/t_off schedule).
    x_c
        Observer integrator x. [°C]
    T_hat_c
        Estimate T̂ after the last step. [°C]
    n_f_rpm
        Filtered speed n_f (NaN before the first step that was not skipped). [1/min]
    M_s_hold_nm, n_hold_rpm, F_z_hold_n
        Hold memories: last finite M_s [N·m], n [1/min], F_z [N] (NaN: none seen yet).
    l1_active_prev
        The controller was active at the last step.
    l1_y_hat_c
        Predictor value for the next step, ŷ_{k+1}. [°C]
    l1_sigma_hat_rpm
        Last σ̂. [1/min]
    l1_s1, l1_s2
        Butterworth filter states (TDF-II). [1/min]
    n_set_hold_rpm
        Last finite logged speed command (u_prev of the next first active step). [1/min]
    """

    step: int
    x_c: float
    T_hat_c: float
    n_f_rpm: float = _NAN
    M_s_hold_nm: float = _NAN
    n_hold_rpm: float = _NAN
    F_z_hold_n: float = _NAN
    l1_active_prev: bool = False
    l1_y_hat_c: float = _NAN
    l1_sigma_hat_rpm: float = _NAN
    l1_s1: float = _NAN
    l1_s2: float = _NAN
    n_set_hold_rpm: float = _NAN

    @classmethod
    def start(cls, T_init_c: float) -> ReplayState:
        """Fresh start (spec §4 "Start"): x = T̂ = T_init [°C], nothing seen, controller off."""
        t0 = float(T_init_c)
        return cls(step=0, x_c=t0, T_hat_c=t0)

    @classmethod
    def initial(cls, exp: Experiment) -> ReplayState:
        """Fresh start for an experiment: x = T̂ = ``exp.T_init_c``."""
        return cls.start(exp.T_init_c)

    @property
    def M_s_seen(self) -> bool:
        """A finite spindle torque has been seen (its hold memory is valid)."""
        return math.isfinite(self.M_s_hold_nm)

    @property
    def n_seen(self) -> bool:
        """A finite spindle speed has been seen."""
        return math.isfinite(self.n_hold_rpm)

    @property
    def F_z_seen(self) -> bool:
        """A finite axial force has been seen."""
        return math.isfinite(self.F_z_hold_n)

    @property
    def started(self) -> bool:
        """At least one step was not skipped (n_f is initialised)."""
        return math.isfinite(self.n_f_rpm)

    def copy(self) -> ReplayState:
        """A copy (the state is immutable, so this is the object itself)."""
        return self

    def to_list(self) -> list[float]:
        """The fields after ``step`` as floats, in :data:`Slot` order (flags as 0.0/1.0)."""
        return [float(getattr(self, name)) for name in _ARRAY_FIELDS]

    def to_array(self) -> np.ndarray:
        """The fields after ``step`` as a float64 array, in :data:`Slot` order."""
        return np.array(self.to_list(), dtype=np.float64)

    @classmethod
    def from_array(cls, step: int, values: np.ndarray | list[float]) -> ReplayState:
        """The inverse of :meth:`to_array`: a state at *step* from its array of values."""
        vals: list[float | bool] = list(values.tolist() if isinstance(values, np.ndarray)
                                        else values)
        for i in _FLAG_SLOTS:
            vals[i] = vals[i] != 0.0
        return cls(step, *vals)  # type: ignore[arg-type]

    def bits(self) -> tuple[int, ...]:
        """The state as integers of its IEEE bit patterns: equal bits ⇔ equal tuples
        (NaN included), for comparing replays."""
        vals = [float(getattr(self, f.name)) for f in fields(self)]
        return tuple(np.array(vals, dtype=np.float64).view(np.int64).tolist())


def index_enum(name: str, members: tuple[str, ...], module: str) -> Any:
    """An :class:`~enum.IntEnum` *name* whose members are *members* numbered from 0 (numba
    folds them to constants). Typed Any: its members are not known before run time."""
    return IntEnum(name, [(member, i) for i, member in enumerate(members)], module=module)


_ARRAY_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(ReplayState))[1:]
_FLAG_SLOTS: tuple[int, ...] = tuple(i for i, f in enumerate(fields(ReplayState)[1:])
                                     if f.type in ("bool", bool))

#: Index of each :class:`ReplayState` field (after ``step``) in the state array. Its
#: members are generated from the fields, so a type checker cannot know them (Any).
Slot: Any = index_enum("Slot", _ARRAY_FIELDS, __name__)

__all__ = ["ReplayState", "Slot", "index_enum"]
