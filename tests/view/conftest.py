"""Fixtures of the fswlog.view tests: canonical.csv ingested, replayed and saved once."""

from __future__ import annotations

import pytest

from fswlog import view
from fswlog.dataset import load
from fswlog.ingest import ingest
from fswlog.replay import replay_log, write_replay
from tests.view.helpers import CANONICAL


@pytest.fixture(scope="package")
def files(tmp_path_factory):
    """canonical.csv ingested as exp01 (controller set point 500 °C), and its replay with
    every output (``--outputs all``: the view shows the stored replay as it is)."""
    d = tmp_path_factory.mktemp("view")
    mcap = d / "exp01.mcap"
    ingest(str(CANONICAL), str(mcap),
           overrides=["experiment.id=exp01", "controller.T_set_c=500"])
    log, rep = replay_log(load(mcap))
    assert rep.mode == "closed_loop"
    replayed = d / "exp01.replay.mcap"
    write_replay(log, rep, str(replayed), outputs="all")
    return {"dir": d, "mcap": mcap, "replay": replayed}


@pytest.fixture(scope="package")
def saved(files):
    """The replayed exp01 saved as exp01.rrd: the file, the prepared logs, the log."""
    out = files["dir"] / "exp01.rrd"
    prepared = view.save([files["replay"]], out)
    return {"rrd": out, "prepared": prepared, "log": load(files["replay"])}
