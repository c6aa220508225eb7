"""numba compilation of the plain-Python model functions (fswlog.model.jit)."""

from __future__ import annotations

import math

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
