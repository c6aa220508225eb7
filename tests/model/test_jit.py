"""numba compilation of the plain-Python model functions (fswlog.model.jit)."""

from __future__ import annotations

import importlib
import math
import os
import subprocess
import sys

import pytest

from fswlog.model import jit, kernel, observer, torque


def test_scalar_marks_without_changing_the_function():
    assert getattr(torque.theta_at, "__fswlog_scalar__", False)
    assert getattr(observer.observer_step, "__fswlog_scalar__", False)
    assert torque.theta_at(306.5, 25.0, 588.0) == 0.5


def test_compiled_is_created_once_and_cached_under_a_source_digest():
    d = jit.compiled(kernel.replay)
    assert jit.compiled(kernel.replay) is d
    digest = jit.source_digest("fswlog.model.kernel")
    assert len(digest) == 12 and d.py_func.__qualname__ == f"replay_{digest}"
    assert type(d._cache).__name__ != "NullCache"  # cache=True
    assert jit.dispatchers()["fswlog.model.kernel.replay"] is d


def test_inlined_functions_are_the_same_source():
    f = jit._inlined(torque.contact_shear_stress_at)
    assert f.py_func.__code__ is torque.contact_shear_stress_at.__code__
    for args in [(100.0, 1000.0, 2.0, torque.sticking_ratio(2.0)),
                 (50.0, 50.0, 2.0, torque.sticking_ratio(2.0)), (0.0, 1.0, 2.0, 1.0)]:
        assert f(*args) == torque.contact_shear_stress_at(*args)
    assert math.isnan(jit._inlined(torque.theta_at)(math.nan, 25.0, 588.0))


def test_hidden_makes_an_import_fail_only_inside_the_block():
    name = "fswlog_no_such_module_for_the_test"
    with jit._hidden(name):
        assert name in sys.modules and sys.modules[name] is None
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(f"{name}.child")
    assert name not in sys.modules
    with jit._hidden("math"):  # imported already: left alone
        assert importlib.import_module("math") is math
    assert sys.modules["math"] is math


def test_numba_loads_without_scipy_linalg_and_scipy_still_imports(tmp_path):
    """In a fresh process with an empty numba cache: the kernel compiles from scratch
    and gives the reference engine's bits, scipy.linalg was not imported for it, and
    imports and works afterwards, also inside numba (np.linalg, np.dot)."""
    code = """
import sys
import numpy as np
from fswlog import engine, params
from fswlog.model import jit
n = 300
k = np.arange(n)
exp = params.with_overrides(params.Experiment(), ["controller.T_set_c=500"])
inputs = engine.ReplayInputs(40.0 + np.sin(k / 50.0), np.full(n, 600.0), np.full(n, 8e3),
                             spindle_speed_set_rpm=np.full(n, 600.0),
                             controller_active=k >= n // 2)
a = engine.run(inputs, exp, 1e-3, controller=True)
b = engine.run(inputs, exp, 1e-3, controller=True, engine="reference")
assert all(a.outputs[x].tobytes() == b.outputs[x].tobytes() for x in a.outputs)
(d,) = jit.dispatchers().values()
assert sum(d.stats.cache_misses.values()) == 1, d.stats  # compiled, not loaded
assert "scipy.linalg" not in sys.modules
import scipy.linalg
m = np.array([[2.0, 1.0], [1.0, 3.0]])
assert np.allclose(scipy.linalg.solve(m, [1.0, 2.0]), np.linalg.solve(m, [1.0, 2.0]))
numba = jit.numba_module()
solve = numba.njit(lambda a, y: np.linalg.solve(a, y))
assert np.allclose(solve(m, np.array([1.0, 2.0])), np.linalg.solve(m, [1.0, 2.0]))
dot = numba.njit(lambda x, y: np.dot(x, y))
assert dot(np.arange(3.0), np.arange(3.0)) == 5.0
"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
