"""Heavy required dependencies imported on first use: the one place that defers them.

Every command is its own process, so an import that a command does not need is paid on
every run of it: pyarrow (with its compute, csv, parquet and ipc modules, ≈ 0.3 s) is
needed to read a raw log, not to replay or report an MCAP file; tqdm (≈ 0.15 s, it looks
its own version up in the installed distributions) only when a bar is drawn. A module
that uses one of them binds the name to :func:`deferred` instead of importing it::

    from typing import TYPE_CHECKING

    from fswlog.lazy import deferred

    if TYPE_CHECKING:
        import pyarrow as pa
    else:
        pa = deferred("pyarrow")

and uses ``pa`` as before; the real import happens at the first attribute access (the
``TYPE_CHECKING`` branch is what the type checker reads). Optional dependencies (rerun,
matplotlib, asammdf, npTDMS, distributed, numba) keep their function-level imports: a
missing one raises where it is needed, with a message naming the extra.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any

#: The modules :func:`deferred` defers (others are imported as usual).
DEFERRED = ("pyarrow", "pyarrow.compute", "pyarrow.csv", "pyarrow.parquet", "pyarrow.ipc",
            "tqdm")


class LazyModule(types.ModuleType):
    """Stands for module *name*; imports it on the first attribute access and then
    forwards every attribute to it."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.__dict__["_fswlog_loaded"] = None

    def _load(self) -> types.ModuleType:
        loaded = self.__dict__["_fswlog_loaded"]
        if loaded is None:
            loaded = importlib.import_module(self.__name__)
            self.__dict__["_fswlog_loaded"] = loaded
        return loaded

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._load(), attr)

    def __dir__(self) -> list[str]:
        return dir(self._load())

    def __repr__(self) -> str:
        state = "loaded" if self.__dict__["_fswlog_loaded"] is not None else "not loaded"
        return f"<lazy module {self.__name__!r} ({state})>"


def deferred(name: str) -> Any:
    """Module *name* (one of :data:`DEFERRED`): the module itself if it is imported
    already, else a :class:`LazyModule` that imports it on first use."""
    if name not in DEFERRED:
        raise ValueError(f"{name!r} is not a deferred module (fswlog.lazy.DEFERRED)")
    return sys.modules.get(name) or LazyModule(name)


__all__ = ["DEFERRED", "LazyModule", "deferred"]
