"""fswlog.lazy: deferred imports of heavy required dependencies, and what each command
does not import any more because of them."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fswlog import lazy


def _fresh(code: str) -> None:
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_lazy_module_imports_on_first_attribute_access():
    _fresh("""
import sys
from fswlog import lazy
pc = lazy.deferred("pyarrow.compute")
assert "pyarrow" not in sys.modules and "not loaded" in repr(pc)
assert pc.sum([1, 2, 3]).as_py() == 6
assert "pyarrow.compute" in sys.modules and "loaded" in repr(pc)
import pyarrow.compute
assert pc.sum is pyarrow.compute.sum and "sum" in dir(pc)
""")


def test_an_imported_module_is_returned_itself():
    import numpy  # noqa: F401  (imported by the suite anyway)
    import pyarrow

    assert lazy.deferred("pyarrow") is pyarrow


def test_only_the_listed_modules_are_deferred():
    with pytest.raises(ValueError, match="not a deferred module"):
        lazy.deferred("numpy")


def test_a_missing_attribute_raises_attribute_error():
    with pytest.raises(AttributeError):
        lazy.LazyModule("pyarrow").no_such_attribute_of_pyarrow  # noqa: B018


@pytest.mark.parametrize("module, absent", [
    # replay, report and info of an MCAP file read no raw log and draw no bar here
    ("fswlog.replay", ("pyarrow", "tqdm", "pandas", "numba", "scipy")),
    ("fswlog.report", ("pyarrow", "tqdm", "pandas", "numba", "scipy")),
    ("fswlog.info", ("pyarrow", "tqdm", "pandas", "numba", "scipy")),
    ("fswlog.cli._common", ("pyarrow", "tqdm", "pandas", "numba", "scipy")),
])
def test_importing_a_command_module_does_not_import_what_it_defers(module, absent):
    _fresh(f"""
import sys, importlib
importlib.import_module({module!r})
loaded = [m for m in {absent!r} if m in sys.modules]
assert not loaded, loaded
""")
