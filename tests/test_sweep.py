"""fswlog.sweep: every value equals report rmspe with the same --set alone."""

from __future__ import annotations

import pytest

from fswlog import sweep
from fswlog.errors import ParameterError
from fswlog.report.compute import report_file
from fswlog.report.records import ReportOptions
from tests.helpers import short_welds


@pytest.fixture(scope="module")
def welds(tmp_path_factory):
    return short_welds(tmp_path_factory.mktemp("sweep"), (1, 5))


def test_each_value_equals_report_with_set(welds):
    res = sweep.sweep(welds, ["twin.K_i=600,1000", "twin.K_p=0.1,0.15"], jobs=2)
    assert len(res.rows) == 4 * len(welds)
    assert res.rows[0].overrides == {"twin.K_i": 600, "twin.K_p": 0.1}
    for row in res.rows:
        sets = sweep.assignments(row.overrides)
        r = report_file(row.path, ReportOptions(overrides=sets))
        assert r.error_stats.rmspe_percent == row.rmspe_percent
        assert r.error_stats.bias_k == row.bias_k
    assert len(res.summaries) == 4
    assert res.best is not None
    assert res.best.mean_rmspe_percent == min(s.mean_rmspe_percent for s in res.summaries)


def test_bad_grid_is_a_parameter_error():
    with pytest.raises(ParameterError, match="unknown key"):
        sweep.parse_grid(["twin.nope=1,2"])
    with pytest.raises(ParameterError, match="expected"):
        sweep.parse_grid(["twin.K_i"])
