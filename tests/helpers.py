"""Helpers shared by the tests (import them: ``from tests.helpers import cli_ok``)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from fswlog.errors import FswlogWarning, InputError

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data"


def rerun_check(path) -> subprocess.CompletedProcess:
    """`rerun mcap check FILE` with the rerun CLI shipped in rerun-sdk."""
    exe = Path(sys.executable).parent / "rerun"
    return subprocess.run([str(exe), "mcap", "check", str(path)], capture_output=True,
                          text=True, timeout=120)


def cli(*args):
    """Run ``fswlog ARGS...`` in-process (click's CliRunner); returns the result."""
    from click.testing import CliRunner

    from fswlog.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def one_error_line(result) -> str:
    """The single ``error: …`` line of a failed command (no traceback)."""
    assert result.exit_code != 0
    errors = [ln for ln in result.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return errors[0]


def cli_ok(*args):
    """``cli(...)`` that must succeed (exit 0)."""
    r = cli(*args)
    assert r.exit_code == 0, r.output
    return r


# --- raw logs written in tmp_path (the io tests) ------------------------------------------------

#: The header of a CSV with the signals a twin replay needs.
TWIN_HEADER = "time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n"


def write_log(tmp_path: Path, text: str | bytes, name: str = "log.csv") -> Path:
    """Write *text* (UTF-8) or bytes to ``tmp_path / name``."""
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return p


def twin_rows(n: int = 5, start: float = 0.0) -> str:
    """*n* CSV rows under :data:`TWIN_HEADER`, 10 ms apart from *start* [s]."""
    return "".join(f"{start + k / 100!r},{20 + k},1000,8300\n" for k in range(n))


def read_raises(path, match, **kw) -> InputError:
    """``read_table(path, **kw)`` must raise an InputError matching *match* that names a
    file; returns it."""
    from fswlog.io import read_table

    with pytest.raises(InputError, match=match) as info:
        read_table(path, **kw)
    assert info.value.path is not None
    return info.value


def strict_warnings() -> Iterator[None]:
    """Fixture body: FswlogWarning and RuntimeWarning are errors unless a test expects
    them (``pytest.warns``). Use as ``_strict = pytest.fixture(autouse=True)(strict_warnings)``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)
        warnings.simplefilter("error", RuntimeWarning)
        yield


# --- canonical logs (the dataset, ingest and export tests) ------------------------------------


def write_canonical_csv(path, n=500, seed=0, *, all_signals=True) -> dict[str, np.ndarray]:
    """Write a CSV with canonical headers (every signal, or the twin's four) of *n* rows
    of seeded noise, each value as ``repr``; returns the columns written."""
    rng = np.random.default_rng(seed)
    cols = {
        "time_s": np.arange(n) * 0.001,
        "spindle_torque_nm": rng.normal(110, 2, n),
        "spindle_speed_rpm": rng.normal(1000, 3, n),
        "axial_force_n": rng.normal(8300, 20, n),
    }
    if all_signals:
        cols.update({
            "spindle_speed_set_rpm": np.full(n, 1000.0),
            "axial_force_set_n": np.full(n, 8300.0),
            "temperature_c": rng.normal(450, 5, n),
            "temperature_hat_c": rng.normal(450, 5, n),
            "temperature_set_c": np.full(n, 530.0),
            "controller_active": (np.arange(n) > n // 2).astype(float),
            "welding_speed_mm_min": np.full(n, 200.0),
            "tool_position_mm": np.arange(n) * 0.01,
        })
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(c[i])) for c in cols.values()) + "\n")
    return cols


# --- short simulated welds (calibration and sweep tests) ------------------------------------

#: Plant settings of a short step weld: one n_set level, 4 s of weld phase.
SHORT_WELD = ("plant.first_level_s=4.0", "plant.pyramid=false", "plant.plunge_s=3.0",
              "plant.dwell_s=2.0")


def short_welds(out_dir: Path, numbers=(1, 2, 9), mismatch: str = "smooth") -> list[str]:
    """Short Table-1 welds simulated with the *mismatch* plant into *out_dir* (raw CSV +
    TOML); returns the CSV paths in the order of *numbers*."""
    from fswlog import params, simulate

    paths = []
    for n in numbers:
        exp = simulate.paper_experiment(n, mismatch)
        one_level = f"plant.n_last_rpm={exp.plant['n_first_rpm']}"
        exp = params.with_overrides(exp, [*SHORT_WELD, one_level])
        res = simulate.simulate(exp)
        csv, _toml = simulate.write_raw(res, out_dir, stem=f"exp{n:02d}", force=True)
        paths.append(str(csv))
    return paths
