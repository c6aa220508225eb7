"""Which source column feeds which canonical signal, and in which unit.

:func:`resolve_columns` is the "units" stage every reader shares: source headers are
matched to canonical signals (canonical headers, or a MAP file, see
:mod:`fswlog.io.mapping`), and the unit of each (written in the header, given by the
format's metadata or by the MAP file) is turned into a :class:`~fswlog.units.Conversion`
to the canonical unit. Columns that match no signal are extras, kept under their header.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from ..errors import InputError
from ..signals import LOG_BY_NAME, LOG_SIGNALS
from ..units import Conversion, conversion, normalize_unit, parse_header
from .mapping import Mapping


@dataclass(frozen=True)
class Resolved:
    """A source column matched to a canonical signal."""

    name: str  #: canonical name
    index: int  #: position among the source columns
    header: str  #: the source header, stripped
    unit: str  #: the unit as found in the source (canonical if none written)
    conversion: Conversion


@dataclass(frozen=True)
class Resolution:
    """Which source column feeds which signal; the rest are extras.

    Attributes
    ----------
    signals
        Canonical name -> its source column, in data-model order.
    extras
        (position, header) of each named column that feeds no signal.
    unnamed
        Positions of columns without a header.
    notes
        One line per unit taken from the MAP file over the header's.
    """

    signals: dict[str, Resolved]
    extras: list[tuple[int, str]]
    unnamed: list[int]
    notes: list[str] = field(default_factory=list)

    def where(self, name: str) -> str:
        """``"column 'header'"`` of signal *name*, as named in messages."""
        return f"column {self.signals[name].header!r}"


def _clean(header: str) -> str:
    return header.replace("\ufeff", "").strip()


def resolve_columns(
    headers: Sequence[str],
    *,
    path: str,
    mapping: Mapping | None,
    required: Sequence[str],
    header_units: Sequence[str | None] | None = None,
    time_index: int | None = None,
) -> Resolution:
    """Match source headers to canonical signals and work out each unit conversion.

    Parameters
    ----------
    headers
        Source column names, in order.
    mapping
        Explicit ``canonical = "source header"`` pairs and unit overrides.
    required
        Signals that must be found.
    header_units
        Units known from the format's metadata (MF4 channel units, Parquet field
        metadata), per column; they win over a unit written in the header.
    time_index
        Column to take as ``time_s`` if nothing else provides it (the MF4 master).

    Raises
    ------
    InputError
        On duplicate headers, a mapped header that is missing, a signal fed by two
        columns, an unknown unit, a canonical header with a contradicting unit, or a
        missing required signal.
    """
    cleaned = [_clean(h) for h in headers]
    parsed = [parse_header(h) for h in cleaned]
    by_header: dict[str, int] = {}
    for i, h in enumerate(cleaned):
        if not h:
            continue
        if h in by_header:
            raise InputError(f"duplicate column header {h!r} (columns {by_header[h] + 1} "
                             f"and {i + 1})", path=path)
        by_header[h] = i
    found = ", ".join(repr(h) for h in cleaned if h) or "(none)"

    assigned: dict[str, tuple[int, str]] = {}
    used: set[int] = set()
    absent: list[str] = []  # mapped, optional, not in this file
    if mapping is not None:
        map_path = mapping.path or path
        for name in mapping.columns:
            idx = None
            for source in mapping.sources(name):
                idx = by_header.get(source)
                if idx is None:
                    cands = [i for i, (n, _) in enumerate(parsed) if n == source and cleaned[i]]
                    if len(cands) > 1:
                        raise InputError(
                            f"source header {source!r} matches several columns of {path}: "
                            f"{', '.join(repr(cleaned[i]) for i in cands)}; write the whole "
                            f"header", path=map_path, where=f"[columns] {name}")
                    idx = cands[0] if cands else None
                if idx is not None:
                    break
            if idx is None:
                if name not in required or (name == "time_s" and time_index is not None):
                    absent.append(name)
                    continue
                alts = mapping.sources(name)
                what = (f"source header {alts[0]!r} is not" if len(alts) == 1 else
                        f"none of the source headers {', '.join(map(repr, alts))} is")
                raise InputError(f"{what} a column of {path}; columns found: {found}",
                                 path=map_path, where=f"[columns] {name}")
            if idx in used:
                other = next(n for n, (j, _) in assigned.items() if j == idx)
                raise InputError(f"column {cleaned[idx]!r} is already mapped to {other}",
                                 path=map_path, where=f"[columns] {name}")
            assigned[name] = (idx, "map")
            used.add(idx)
    for i, h in enumerate(cleaned):
        if i in used or not h:
            continue
        canon = h if h in LOG_BY_NAME else parsed[i][0] if parsed[i][0] in LOG_BY_NAME else None
        if canon is None:
            continue
        if canon in assigned:
            j, origin = assigned[canon]
            via = " (mapped in [columns])" if origin == "map" else ""
            raise InputError(f"{canon} is given by two columns: {cleaned[j]!r}{via} and {h!r}",
                             path=path)
        assigned[canon] = (i, "canonical")
        used.add(i)
    if "time_s" not in assigned and time_index is not None and time_index not in used:
        assigned["time_s"] = (time_index, "master")
        used.add(time_index)

    missing = [r for r in dict.fromkeys(required) if r not in assigned]
    if missing:
        hint = (f"add them to [columns] in {mapping.path}" if mapping is not None and mapping.path
                else "map them in a MAP.toml [columns] section")
        raise InputError(f"missing required signal{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)}; columns found: {found}; {hint}", path=path)

    notes: list[str] = [f"{name}: mapped but not in this file" for name in absent
                        if name not in assigned]
    signals: dict[str, Resolved] = {}
    for sig in LOG_SIGNALS:
        if sig.name not in assigned:
            continue
        idx, origin = assigned[sig.name]
        header = cleaned[idx]
        where = f"column {header!r}"
        meta_unit = header_units[idx] if header_units is not None else None
        head_unit = meta_unit if meta_unit not in (None, "") else parsed[idx][1]
        map_unit = mapping.units.get(sig.name) if mapping is not None else None
        from_map = map_unit is not None
        unit = map_unit if map_unit is not None else head_unit
        if map_unit is not None and head_unit and (
                normalize_unit(head_unit) != normalize_unit(map_unit)):
            notes.append(f"{sig.name}: unit {unit!r} from the MAP file overrides "
                         f"{head_unit!r} of column {header!r}")
        try:
            conv = conversion(sig.quantity, unit, path=path, where=where)
        except InputError as err:
            hint = "" if from_map else f"; set [units] {sig.name} in a MAP file"
            raise InputError(f"{err.message} for {sig.name}{hint}", path=path,
                             where=where) from err
        if origin == "canonical" and not from_map and not conv.is_identity:
            raise InputError(
                f"unit {unit!r} contradicts the unit of the canonical signal {sig.name} "
                f"({sig.unit}); write the values in {sig.unit}, or rename the column and "
                f"map it in a MAP file", path=path, where=where)
        found_unit = unit.strip() if unit is not None and unit.strip() else sig.unit
        signals[sig.name] = Resolved(sig.name, idx, header, found_unit, conv)
    extras = [(i, cleaned[i]) for i in range(len(cleaned)) if i not in used and cleaned[i]]
    unnamed = [i for i in range(len(cleaned)) if i not in used and not cleaned[i]]
    return Resolution(signals, extras, unnamed, notes)


__all__ = ["Resolved", "Resolution", "resolve_columns"]
