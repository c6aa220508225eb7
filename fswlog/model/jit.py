"""numba compilation of the model's plain-Python functions (numba imported on first use).

The equations of spec §3–§5 are written once, as plain scalar Python functions marked
with :func:`scalar`. The reference engine calls them as they are. :func:`compiled` turns
a loop that composes them (the replay kernel, the plant) into one numba function: every
marked function it reaches is compiled with ``njit(inline="always")`` from the *same*
source, in a copy of its module's namespace where its own callees are compiled too (the
way pvlib's ``spa.py`` compiles its equations). No fastmath: the compiled and the
plain-Python evaluation perform the same IEEE operations and call the same C library.

The loop itself is compiled with ``cache=True``. numba keys a cache to the file of the
loop only, so the name the loop is compiled under carries a digest of the sources of
:mod:`fswlog.model`, :mod:`fswlog.signals` and the loop's own module: editing any
equation compiles afresh instead of loading a stale cache.

Start-up (docs/architecture.md, "Start-up cost"). numba loads its whole implementation
registry before the first call of any dispatcher, cached or not. One module of it,
``numba.np.arraymath``, checks at import whether a BLAS is available by importing
``scipy.linalg.cython_blas``, which imports all of :mod:`scipy.linalg` (about 0.4 s, half
the first call of a cached kernel). The model's loops use no linear algebra, so
:func:`numba_module` imports that registry module once with :mod:`scipy.linalg` hidden
(a ``None`` entry in :data:`sys.modules`, Python's documented way to make an import fail),
unless something imported scipy.linalg already. numba then records "no BLAS", which only
changes how it would compile ``np.dot``/``np.vdot`` of float vectors (its own loop instead
of BLAS); its ``np.linalg`` functions import scipy themselves when compiled. scipy.linalg
imports normally afterwards (``calibrate``).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import sys
import threading
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_MARK = "__fswlog_scalar__"
_inline: dict[Callable[..., Any], Any] = {}
_loops: dict[Callable[..., Any], Any] = {}
_numba: Any = None
_numba_lock = threading.Lock()

#: The module that imports scipy.linalg for numba's BLAS check (see the module docstring).
_BLAS_CHECK_MODULE = "numba.np.arraymath"
_HIDDEN = "scipy.linalg"


@contextlib.contextmanager
def _hidden(module: str) -> Any:
    """Within the block, ``import module`` (and its submodules) raises
    ModuleNotFoundError, unless *module* is imported already."""
    if module in sys.modules:
        yield
        return
    sys.modules[module] = None  # type: ignore[assignment]  # the import system's "absent"
    try:
        yield
    finally:
        if module in sys.modules and sys.modules[module] is None:
            del sys.modules[module]


def numba_module() -> Any:
    """numba, imported on first use with the registry module that checks for BLAS loaded
    while :mod:`scipy.linalg` is hidden (module docstring)."""
    global _numba
    if _numba is None:
        with _numba_lock:  # two threads' first compiled calls: one loads, one waits
            if _numba is None:
                import numba

                if _BLAS_CHECK_MODULE not in sys.modules:
                    with _hidden(_HIDDEN):
                        importlib.import_module(_BLAS_CHECK_MODULE)
                _numba = numba
    return _numba


def scalar(func: F) -> F:
    """Mark *func* as a scalar model function that :func:`compiled` inlines (no-op in
    plain Python)."""
    setattr(func, _MARK, True)
    return func


def _namespace(func: Callable[..., Any]) -> dict[str, Any]:
    """A copy of *func*'s module globals with every marked function swapped for its
    inlined numba version."""
    ns = dict(func.__globals__)
    for name, value in ns.items():
        if callable(value) and getattr(value, _MARK, False):
            ns[name] = _inlined(value)
    return ns


def _clone(func: Callable[..., Any], ns: dict[str, Any], qualname: str) -> types.FunctionType:
    code = func.__code__
    clone = types.FunctionType(code, ns, func.__name__, func.__defaults__)
    clone.__qualname__ = qualname
    clone.__module__ = func.__module__
    return clone


def _inlined(func: Callable[..., Any]) -> Any:
    if func not in _inline:
        numba = numba_module()
        # registered before its namespace is built, so recursive lookups terminate
        _inline[func] = None
        ns: dict[str, Any] = {}
        dispatcher = numba.njit(inline="always")(_clone(func, ns, func.__qualname__))
        _inline[func] = dispatcher
        ns.update(_namespace(func))
    return _inline[func]


def source_digest(*modules: str) -> str:
    """SHA-256 (first 12 hex digits) of the sources of :mod:`fswlog.model`,
    :mod:`fswlog.signals` and the named modules."""
    model = Path(__file__).resolve().parent
    files = sorted(model.glob("*.py")) + [model.parent / "signals.py"]
    files += [Path(sys.modules[m].__file__ or "") for m in modules]
    h = hashlib.sha256()
    for path in files:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def compiled(loop: Callable[..., Any]) -> Any:
    """*loop* compiled with ``njit(cache=True, nogil=True)``, its marked callees inlined.

    Parameters
    ----------
    loop
        A plain-Python function over arrays (e.g. :func:`fswlog.model.kernel.replay`).

    Returns
    -------
    The numba dispatcher (created once per process).
    """
    if loop not in _loops:
        numba = numba_module()
        digest = source_digest(loop.__module__)
        clone = _clone(loop, _namespace(loop), f"{loop.__qualname__}_{digest}")
        _loops[loop] = numba.njit(cache=True, nogil=True)(clone)
    return _loops[loop]


def dispatchers() -> dict[str, Any]:
    """The loops compiled so far in this process, by qualified name (for cache probes)."""
    return {f"{loop.__module__}.{loop.__qualname__}": d for loop, d in _loops.items()}


__all__ = ["scalar", "compiled", "source_digest", "dispatchers", "numba_module"]
