"""First-call cost of the compiled replay kernel in a fresh process, and whether numba
compiled anything or loaded it from its cache.

    NUMBA_CACHE_DIR=/tmp/x NUMBA_DEBUG_CACHE=1 python benchmarks/cache_probe.py OUT.json

Run twice with the same (fresh) ``NUMBA_CACHE_DIR``: the first process compiles and
saves, the second should load everything from the cache (``cache_misses`` empty, no
"[cache] data saved" line from ``NUMBA_DEBUG_CACHE``). Only the public API is used
(:func:`fswlog.engine.run`); the dispatcher statistics are read afterwards from the
kernel module's numba dispatchers. ``scipy_linalg_imported`` says whether loading the
kernel imported scipy.linalg (it should not: docs/architecture.md, "Start-up cost").
"""

from __future__ import annotations

import json
import sys
import time

T0 = time.perf_counter()


def main() -> int:
    out_path = sys.argv[1]
    import numpy as np

    from fswlog import engine, params

    t_import = time.perf_counter() - T0
    t = time.perf_counter()
    import numba  # noqa: F401  (what the first compiled run imports lazily)

    t_numba = time.perf_counter() - t
    n = 2000
    k = np.arange(n)
    exp = params.with_overrides(params.Experiment(), ["controller.T_set_c=500",
                                                      "experiment.sample_period_s=0.001"])
    inputs = engine.ReplayInputs(
        spindle_torque_nm=40.0 + np.sin(k / 50.0), spindle_speed_rpm=np.full(n, 600.0),
        axial_force_n=np.full(n, 8000.0), spindle_speed_set_rpm=np.full(n, 600.0),
        controller_active=k >= n // 2, temperature_set_c=np.full(n, 500.0))
    t = time.perf_counter()
    engine.run(inputs, exp, 0.001)  # twin only: first call (kernel import + compile/load)
    first = time.perf_counter() - t
    t = time.perf_counter()
    engine.run(inputs, exp, 0.001, controller=True)  # same signature, controller on
    second = time.perf_counter() - t
    t = time.perf_counter()
    engine.run(inputs, exp, 0.001, controller=True)
    third = time.perf_counter() - t

    from fswlog.model import jit

    dispatchers = {}
    for name, obj in jit.dispatchers().items():
        st = obj.stats
        dispatchers[name] = {
            "cache_path": st.cache_path,
            "cache_hits": int(sum(st.cache_hits.values())),
            "cache_misses": int(sum(st.cache_misses.values())),
            "signatures": len(obj.signatures),
        }
    doc = {
        "import_s": t_import,
        "numba_import_s": t_numba,
        "first_call_s": first,
        "second_call_s": second,
        "third_call_s": third,
        "process_s": time.perf_counter() - T0,
        "dispatchers": dispatchers,
        "cache_hits": sum(d["cache_hits"] for d in dispatchers.values()),
        "cache_misses": sum(d["cache_misses"] for d in dispatchers.values()),
        # numba's BLAS check would import all of scipy.linalg (fswlog.model.jit hides it)
        "scipy_linalg_imported": "scipy.linalg" in sys.modules,
    }
    with open(out_path, "w", encoding="utf-8") as f:
        json.dump(doc, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
