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
from dataclasses import dataclass, field

import numpy as np

from ..signals import MAGNITUDE_SIGNALS
from .checks import Locate, check_flag, check_time, warn_implausible
from .resolve import Resolution
from .timestamps import Clock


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
        ``"csv"``, ``"parquet"``, ``"mat"``, ``"mf4"`` or ``"tdms"``.
    metadata
        Key/value provenance found in the file (a CSV's metadata block before the header,
        TDMS file properties); a line without a key is kept under ``"line N"``.
    clock
        The absolute clock when ``time_s`` was written as date-times (``time_s`` is then
        the seconds since its first sample), else None.
    sources
        Canonical name -> the source header it was read from.
    detected
        What the reader found out about the file (CSV: ``encoding``, ``delimiter``,
        ``decimal``, ``header_line``), for ``fswlog inspect``.
    """

    path: str
    n_rows: int
    columns: dict[str, np.ndarray]
    present: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    units: dict[str, str]
    notes: list[str]
    source_format: str
    metadata: dict[str, str] = field(default_factory=dict)
    clock: Clock | None = None
    sources: dict[str, str] = field(default_factory=dict)
    detected: dict[str, str] = field(default_factory=dict)

    @property
    def start_time(self) -> str | None:
        """The first sample's date-time (ISO 8601), or None for a clock in seconds."""
        return self.clock.start_iso() if self.clock is not None else None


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
    metadata: dict[str, str] | None = None,
    clock: Clock | None = None,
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
    metadata
        Key/value provenance found in the file.
    clock
        The absolute clock of a date-time ``time_s`` column; ``time_s`` becomes the
        seconds since its first sample (``data["time_s"]`` is then not used).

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
    if clock is not None:
        seconds = clock.seconds_since(clock.start_ns) if clock.present[0] else np.full(
            n_rows, np.nan)
        data = {**data, "time_s": (seconds, clock.present)}
        all_notes.append(f"time_s: {clock.format} date-times from {clock.start_iso()}, as "
                         f"seconds since the first sample")
    for name, res in resolution.signals.items():
        raw, pres = data[name]
        raw = np.asarray(raw, dtype=np.float64)
        pres = np.asarray(pres, dtype=bool)
        if name == "controller_active":
            check_flag(path, name, raw, pres, locate, f"column {res.header!r}")
        conv_ok = not (name == "time_s" and clock is not None)
        y = res.conversion.apply(raw) if conv_ok else raw
        if conv_ok and not res.conversion.is_identity:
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
        units[name] = clock.format if name == "time_s" and clock is not None else res.unit

    check_time(path, columns["time_s"], present["time_s"], data["time_s"][0], locate,
               resolution.where("time_s"))
    warn_implausible(path, columns, resolution)
    return RawTable(path=path, n_rows=n_rows, columns=columns, present=present, extra=extra,
                    units=units, notes=all_notes, source_format=source_format,
                    metadata=dict(metadata or {}), clock=clock,
                    sources={n: r.header for n, r in resolution.signals.items()})


__all__ = ["RawTable", "assemble"]
