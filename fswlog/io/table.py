"""The table model: :class:`RawTable`, what every reader returns, and :func:`assemble`,
the one path from parsed source columns to it.

:func:`assemble` applies the data model of :mod:`fswlog.signals` to the columns a reader
parsed and :func:`~fswlog.io.resolve.resolve_columns` matched: units are converted to
the canonical unit (:mod:`fswlog.units`), signed magnitudes are folded (spec §1), and the
checks of :mod:`fswlog.io.checks` run (clock and flags refused, implausible data warned
about).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..signals import MAGNITUDE_SIGNALS
from .checks import Locate, check_flag, check_time, warn_implausible
from .resolve import Resolution


@dataclass(slots=True)
class RawTable:
    """One raw log, in the canonical data model, before resampling.

    Attributes
    ----------
    path
        Source file.
    n_rows
        Number of data rows.
    columns
        Canonical name -> float64 per row in the canonical unit; magnitudes for
        :data:`~fswlog.signals.MAGNITUDE_SIGNALS`; NaN where the cell was empty or the
        value is not finite.
    present
        Canonical name -> bool per row: True where the source had a value in that row
        (a literal nan/inf counts as present, an empty cell does not).
    extra
        Columns that map to no canonical signal, keyed by their source header: float64
        (NaN for empty) if every non-empty cell is numeric, else an object array of str
        (``''`` for empty).
    units
        Canonical name -> the unit as found in the source (the canonical unit if none
        was written).
    notes
        One human-readable line per conversion applied, and the file's leading comment
        lines as ``"comment: ..."``.
    source_format
        ``"csv"``, ``"parquet"``, ``"mat"`` or ``"mf4"``.
    """

    path: str
    n_rows: int
    columns: dict[str, np.ndarray]
    present: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    units: dict[str, str]
    notes: list[str]
    source_format: str


def assemble(
    *,
    path: str,
    source_format: str,
    n_rows: int,
    resolution: Resolution,
    data: dict[str, tuple[np.ndarray, np.ndarray]],
    extra: dict[str, np.ndarray],
    notes: Sequence[str],
    locate: Locate,
) -> RawTable:
    """Turn parsed source columns into a :class:`RawTable`.

    Parameters
    ----------
    data
        Canonical name -> (float64 values in the source unit, bool present mask).
    extra
        Unmapped columns, already typed.
    notes
        Notes gathered by the reader (comments, dialect); conversion notes are appended.
    locate
        Row index -> place in the file (``"line 12"``, ``"row index 11"``).

    Raises
    ------
    InputError
        On an empty or non-finite time, a clock that is not strictly increasing, or a
        ``controller_active`` value other than 0/1 (an empty cell or a literal NaN is
        allowed there, as in every signal).
    """
    all_notes = list(notes) + list(resolution.notes)
    columns: dict[str, np.ndarray] = {}
    present: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, res in resolution.signals.items():
        raw, pres = data[name]
        raw = np.asarray(raw, dtype=np.float64)
        pres = np.asarray(pres, dtype=bool)
        if name == "controller_active":
            check_flag(path, name, raw, pres, locate, f"column {res.header!r}")
        y = res.conversion.apply(raw)
        if not res.conversion.is_identity:
            all_notes.append(f"{name}: {res.conversion.describe()}")
        finite = np.isfinite(y)
        if not finite.all():
            y = np.where(finite, y, np.nan)
        if name in MAGNITUDE_SIGNALS and np.signbit(y[finite]).any():
            n_neg = int(np.count_nonzero(y < 0))
            y = np.abs(y)
            if n_neg:
                all_notes.append(f"{name}: negative sign convention folded to magnitude "
                                 f"({n_neg} of {int(finite.sum())} values negative)")
        if not y.flags.writeable:
            y = y.copy()
        if not pres.flags.writeable:
            pres = pres.copy()
        columns[name] = y
        present[name] = pres
        units[name] = res.unit

    check_time(path, columns["time_s"], present["time_s"], data["time_s"][0], locate,
               resolution.where("time_s"))
    warn_implausible(path, columns, resolution)
    return RawTable(path=path, n_rows=n_rows, columns=columns, present=present, extra=extra,
                    units=units, notes=all_notes, source_format=source_format)


__all__ = ["RawTable", "assemble"]
