"""The package-wide error and warning hierarchy.

Every failure fswlog can diagnose is raised as a :class:`FswlogError` (or a subclass)
that carries the file and the place in it (line, column, key, byte offset) where that
applies. The command layer turns these into one line on stderr and an exit code; the
library never prints.

Implausible but possible data (a standing spindle, a lifted tool, a gap in the
thermocouple) is reported with :class:`FswlogWarning` through :func:`warnings.warn`,
so notebooks see it and the CLI can print it as one line.
"""

from __future__ import annotations

import os
from typing import Any


def display_path(path: str | bytes | os.PathLike[str] | os.PathLike[bytes]) -> str:
    """*path* as text for a message: bytes that are not UTF-8 are written ``\\xff``."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def _location(path: str | os.PathLike[str] | None, where: str | None) -> str:
    parts = []
    if path is not None:
        parts.append(display_path(path))
    if where:
        parts.append(str(where))
    return ": ".join(parts)


class FswlogError(Exception):
    """Base class of every error fswlog raises on purpose.

    Parameters
    ----------
    message
        What is wrong, in one sentence, without the location.
    path
        The file the problem was found in, if any.
    where
        The place inside the file: ``"line 12, column 'axial_force_n'"``,
        ``"[twin] K_i"``, ``"byte 4096"``.
    """

    exit_code = 1

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike[str] | None = None,
        where: str | None = None,
    ) -> None:
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        self.where = where
        super().__init__(self.__str__())

    def __str__(self) -> str:
        loc = _location(self.path, self.where)
        return f"{loc}: {self.message}" if loc else self.message

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across process pools
        return (_rebuild, (type(self), self.message, self.path, self.where))


def _rebuild(cls: type[FswlogError], message: str, path: str | None,
             where: str | None) -> FswlogError:
    return cls(message, path=path, where=where)


class InputError(FswlogError):
    """A data file cannot be read: wrong type, unparsable value, missing signal, bad clock."""


class McapError(InputError):
    """An MCAP file is truncated, corrupt (CRC), or not laid out as fswlog expects."""


class ParameterError(FswlogError):
    """An experiment file or a ``--set`` override has an unknown key, a wrong type or an
    out-of-range value."""


class OutputExistsError(FswlogError):
    """The output file exists and overwriting was not asked for (``--force``)."""


class VerificationError(FswlogError):
    """A replay does not reproduce the logged online outputs within the tolerance."""

    exit_code = 3


class FswlogWarning(UserWarning):
    """Implausible but possible data, or a conversion the user should know about."""

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike[str] | None = None,
        where: str | None = None,
    ) -> None:
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        self.where = where
        super().__init__(self.__str__())

    def __str__(self) -> str:
        loc = _location(self.path, self.where)
        return f"{loc}: {self.message}" if loc else self.message


def warn(message: str, *, path: str | os.PathLike[str] | None = None,
         where: str | None = None) -> None:
    """Emit a :class:`FswlogWarning` (shown once per distinct text)."""
    import warnings

    warnings.warn(FswlogWarning(message, path=path, where=where), stacklevel=2)


__all__ = [
    "FswlogError",
    "InputError",
    "McapError",
    "ParameterError",
    "OutputExistsError",
    "VerificationError",
    "FswlogWarning",
    "warn",
]
