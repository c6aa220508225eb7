"""fswlog.view.records: prepared logs are plain, picklable records."""

from __future__ import annotations

import pickle

import pytest

from fswlog import view
from tests.view.helpers import FORCE_PLATEAU_WARNING, hand_log, same

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def test_prepared_log_pickles():
    p = view.prepare(hand_log())
    q = pickle.loads(pickle.dumps(p))
    assert q.root == "hand" and q.leaves() == p.leaves()
    assert same(q.series[0].values, p.series[0].values)


def test_describe_is_one_line():
    p = view.PreparedLog(root="exp01", title="exp01", path="a.mcap", n_rows=20,
                         replay_source="replayed", replay_mode="off",
                         variants=view.parse_compare("twin.K_i=800,1200"))
    assert p.describe() == ("/exp01: 20 rows, 0 series, replayed on the fly (off), "
                            "2 compared replay(s) [a.mcap]")
    with pytest.raises(AttributeError):
        p.root = "x"  # type: ignore[misc]
