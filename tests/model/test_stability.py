"""Sub-steps and the observer's loop gain (spec §9)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fswlog import engine, params
from fswlog.model import stability
from fswlog.params import Experiment, Twin
from fswlog.report.compute import report_file
from fswlog.report.records import ReportOptions
from tests.helpers import decimated_exp01

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs"


@pytest.mark.parametrize("alloy", list(params.ALLOY_TABLE))
def test_auto_is_one_substep_at_1_khz_with_the_papers_gains(alloy):
    exp = params.with_overrides(Experiment(), [f'experiment.alloy="{alloy}"'])
    assert stability.resolve_substeps(exp, 0.001) == 1


def test_auto_keeps_the_loop_gain_at_the_target():
    exp = Experiment()
    bound = stability.sensitivity_bound(exp)
    for T_s in (0.01, 0.1):
        n = stability.resolve_substeps(exp, T_s)
        assert stability.loop_gain(1000.0, T_s / n, bound) <= stability.AUTO_TARGET
        assert stability.loop_gain(1000.0, T_s / (n - 1), bound) > stability.AUTO_TARGET


def test_warning_names_the_sample_period():
    text = stability.stability_warning(14.0, 0.01, 1)
    assert "0.01 s" in text and "past the stability limit" in text
    assert stability.stability_warning(0.9, 0.001, 1) is None


def test_held_speed_step_gives_no_acceleration_spike():
    """A speed step held over a slow sample: with sub-steps the filter runs at T_s/N, so
    M_a peaks like the continuous filter's, not N times higher."""
    n = np.r_[np.full(20, 1000.0), np.full(40, 1100.0)]
    inputs = engine.ReplayInputs(np.full(60, 30.0), n, np.full(60, 8000.0))
    out = {}
    for T_s, sub in ((0.001, 1), (0.1, 100)):
        exp = Experiment(twin=Twin(substeps=sub))
        out[T_s] = engine.run(inputs, exp, T_s).outputs["acceleration_torque_nm"]
    peak_fast = out[0.001].max()
    # the slow log's step sample reports the last sub-step; its peak is the filter's
    assert out[0.1].max() <= peak_fast * 1.001
    assert np.all(np.isfinite(out[0.1]))


def test_decimated_exp01_replays_like_1_khz(tmp_path):
    full = report_file(str(SAMPLE / "exp01_simulated.csv.gz"), ReportOptions())
    ref = full.error_stats.rmspe_percent
    for every in (10, 100):
        path = decimated_exp01(tmp_path, every)
        r = report_file(path, ReportOptions())
        assert r.error_stats.rmspe_percent < 8.0
        assert abs(r.error_stats.rmspe_percent - ref) < 1.5
        one = report_file(path, ReportOptions(overrides=("twin.substeps=1",)))
        assert any("loop gain" in n and f"{0.001 * every:g} s" in n for n in one.notes)


def test_replay_reports_substeps_and_loop_gain(tmp_path):
    from fswlog.dataset import load
    from fswlog.replay import replay_log

    path = decimated_exp01(tmp_path, 100)
    _, rep = replay_log(load(path))
    assert rep.substeps > 1 and rep.loop_gain_max <= stability.AUTO_TARGET
    assert rep.record()["observer_substeps"] == str(rep.substeps)
    _, rep1 = replay_log(load(path, overrides=("twin.substeps=1",)))
    assert rep1.loop_gain_max > stability.LIMIT_GAIN
    assert any("0.1 s" in w and "loop gain" in w for w in rep1.warnings)
    full, rep_k = replay_log(load(str(SAMPLE / "exp01_simulated.csv.gz")))
    assert rep_k.substeps == 1 and "observer_substeps" not in rep_k.record()
