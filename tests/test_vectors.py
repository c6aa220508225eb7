"""Every case of the spec's test vectors (twin-and-controller v1.2, vectors.json), for
both engines, at the tolerance stated in the file (relative or absolute, whichever is
looser).

The file lives outside the repository, beside the spec: ../shared/spec/vectors.json
relative to the repository root (override with FSWLOG_VECTORS=/path/to/vectors.json).
If it cannot be found the tests FAIL: a missing conformance file must not pass silently.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from fswlog import engine
from fswlog.model import spindle, torque
from fswlog.params import ALLOY_TABLE, Controller, Experiment, ExperimentInfo, Material, Twin

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "spec" / "vectors.json"
#: A byte-identical gzip copy kept in the repository, so a clone away from shared/ runs
#: the conformance tests too; test_repo_copy_matches_spec keeps it in sync.
REPO_COPY = REPO / "tests" / "data" / "spec" / "vectors.json.gz"
VECTORS = Path(os.environ.get("FSWLOG_VECTORS", SHARED if SHARED.is_file() else REPO_COPY))
ENGINES = ("compiled", "reference")


@functools.lru_cache(maxsize=1)
def _load() -> dict | None:
    if not VECTORS.is_file():
        return None
    if VECTORS.suffix == ".gz":
        import gzip

        with gzip.open(VECTORS, "rt", encoding="utf-8") as f:
            return json.load(f)
    with open(VECTORS, encoding="utf-8") as f:
        return json.load(f)


def test_repo_copy_matches_spec():
    """The repository's copy of the vectors is the spec's file, byte for byte."""
    import gzip

    assert REPO_COPY.is_file(), f"missing {REPO_COPY}"
    if SHARED.is_file():
        assert gzip.decompress(REPO_COPY.read_bytes()) == SHARED.read_bytes(), (
            f"{REPO_COPY} is out of date: regenerate it from {SHARED}")


@pytest.fixture
def vectors() -> dict:
    """The parsed vectors; a missing file fails the requesting test (not an error or a
    skip)."""
    return _Lazy()


class _Lazy(dict):
    def __init__(self) -> None:
        data = _load()
        if data is not None:
            super().__init__(data)

    def __missing__(self, key: str):
        pytest.fail(f"spec test vectors not found at {VECTORS} (expected beside the spec, "
                    "../shared/spec/vectors.json from the repository root; set "
                    "FSWLOG_VECTORS to its path)", pytrace=False)


def _tolerance(vectors: dict) -> tuple[float, float]:
    tol = vectors["tolerance"]
    return float(tol["relative"]), float(tol["absolute"])


def assert_close(actual, expected, vectors: dict, what: str) -> None:
    """|a − e| ≤ max(rel·|e|, abs) element-wise; NaN must match NaN."""
    rel, abs_ = _tolerance(vectors)
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != {e.shape}"
    nan_a, nan_e = np.isnan(a), np.isnan(e)
    assert np.array_equal(nan_a, nan_e), f"{what}: NaN at different steps"
    err = np.abs(a - e)
    limit = np.maximum(rel * np.abs(e), abs_)
    bad = ~nan_e & ~(err <= limit)
    if bad.any():
        k = int(np.argmax(bad))
        raise AssertionError(f"{what}: {int(bad.sum())} values out of tolerance, first at "
                             f"index {k}: {a[k]!r} vs {e[k]!r} (error {err[k]:.3g})")


def experiment(case: dict) -> Experiment:
    alloy = case.get("alloy", "EN AW-6082-T6")
    exp = Experiment(
        experiment=ExperimentInfo(alloy=alloy),
        material=Material(**ALLOY_TABLE[alloy]),
        twin=Twin(friction=case.get("friction", "seed"), T_init_c=case.get("T_init_c")),
    )
    if case.get("kind") == "closed_loop":
        exp = dataclasses.replace(
            exp, controller=Controller(T_set_c=case["T_set_c"], **case["controller"]))
    return exp


def test_tolerance_is_the_spec_s(vectors):
    assert _tolerance(vectors) == (1e-9, 1e-9)


def test_geometry_factor(vectors):
    assert_close(torque.geometry_factor_mm3(Experiment().tool), vectors["geometry_mm3"],
                 vectors, "G")


def test_idle_torque(vectors):
    table = Experiment().twin.idle_torque_table
    cases = vectors["idle_torque"]
    assert len(cases) >= 9
    for c in cases:
        assert_close(spindle.idle_torque_nm(float(c["n_rpm"]), table), c["M_I_nm"], vectors,
                     f"M_I({c['n_rpm']})")
    n = np.array([c["n_rpm"] for c in cases], dtype=float)
    assert_close(spindle.idle_torque_nm(n, table), [c["M_I_nm"] for c in cases], vectors,
                 "M_I array")


def test_process_torque_points(vectors):
    cases = vectors["process_torque"]
    assert len(cases) >= 40
    tool = Experiment().tool
    for i, c in enumerate(cases):
        mat = Material(**ALLOY_TABLE[c["alloy"]])
        scalar = torque.process_torque_nm(c["T_c"], c["n_rpm"], c["F_z_n"], mat, tool,
                                          c["friction"])
        array = torque.process_torque_nm(np.array([c["T_c"]]), np.array([c["n_rpm"]]),
                                         np.array([c["F_z_n"]]), mat, tool, c["friction"])
        assert_close(scalar, c["M_p_nm"], vectors, f"M_p case {i}")
        assert_close(array, [c["M_p_nm"]], vectors, f"M_p case {i} (array)")


def _sequence_ids() -> list[str]:
    data = _load()
    if data is None:
        return ["missing"]
    seqs = data["sequences"]
    return [f"{i}-{s['kind']}-{s['alloy']}-{s['friction']}" for i, s in enumerate(seqs)]


@pytest.mark.parametrize("engine_name", ENGINES)
@pytest.mark.parametrize("index", range(len(_sequence_ids())), ids=_sequence_ids())
def test_sequence(vectors, index, engine_name):
    seqs = vectors["sequences"]
    assert len(seqs) >= 4
    case = seqs[index]
    exp = experiment(case)
    inp = case["inputs"]
    n_steps = len(inp["M_s_nm"])
    expected = case["expected"]
    if case["kind"] == "observer":
        inputs = engine.ReplayInputs(inp["M_s_nm"], inp["n_rpm"], inp["F_z_n"])
        res = engine.run(inputs, exp, case["sample_period_s"], engine=engine_name)
        out = res.outputs
        assert_close(out["temperature_hat_replay_c"], expected["T_hat_c"], vectors, "T_hat")
        assert_close(out["torque_error_nm"], expected["e_nm"], vectors, "e")
        assert_close(out["acceleration_torque_nm"], expected["M_a_nm"], vectors, "M_a")
        n_bad = sum(not math.isfinite(v) for key in ("M_s_nm", "n_rpm", "F_z_n")
                    for v in inp[key])
        assert res.held_steps + res.skipped_steps <= n_bad
        assert res.held_steps == int(out["input_held"].sum())
        assert res.skipped_steps == int(out["step_skipped"].sum())
    else:
        assert case["kind"] == "closed_loop"
        k_on = case["first_active_step"]
        active = np.arange(n_steps) >= k_on
        # a closed-loop log: the operator's command before k_on, the controller's after
        n_set = np.where(active, expected["n_set_rpm"], case["n_set_before_rpm"])
        inputs = engine.ReplayInputs(inp["M_s_nm"], inp["n_rpm"], inp["F_z_n"],
                                     spindle_speed_set_rpm=n_set, controller_active=active)
        res = engine.run(inputs, exp, case["sample_period_s"], controller=True,
                         engine=engine_name)
        out = res.outputs
        assert_close(out["temperature_hat_replay_c"], expected["T_hat_c"], vectors, "T_hat")
        assert_close(out["spindle_speed_set_replay_rpm"], expected["n_set_rpm"], vectors,
                     "n_set")
        assert np.array_equal(out["controller_active_replay"], active.astype(float))
        # the start is bumpless: the first active command stays near the last operator one
        assert abs(out["spindle_speed_set_replay_rpm"][k_on] - case["n_set_before_rpm"]) < 1.0


def test_sequences_with_held_inputs_exist(vectors):
    """The vectors exercise the hold rules (otherwise the test above proves less)."""
    seqs = [s for s in vectors["sequences"] if s["kind"] == "observer"]
    assert any(any(not math.isfinite(v) for v in s["inputs"]["M_s_nm"]) for s in seqs)
