"""fswlog.view.layout: the blueprint, read back as the .rrd file's blueprint store."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from rerun.chunk import RrdReader

from fswlog import view
from fswlog.errors import FswlogWarning
from tests.view.helpers import CANONICAL, FORCE_PLATEAU_WARNING, blueprint_rows, scalars, views

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def test_blueprint_is_stored_in_the_file(saved):
    r = RrdReader(str(saved["rrd"]))
    assert [e.application_id for e in r.recordings()] == ["fswlog"]
    assert [e.application_id for e in r.blueprints()] == ["fswlog"]
    rows = dict(blueprint_rows(saved["rrd"]))
    assert rows["/time_panel"]["TimePanelBlueprint:timeline"] == ["weld_time"]
    v = views(saved["rrd"])
    temp = v["Temperature T, T̂ [°C]"]
    assert temp["class"] == "TimeSeries"
    assert {"/exp01/temperature/measured", "/exp01/temperature/twin",
            "/exp01/temperature/set"} <= set(temp["contents"])
    lo, hi = temp["range"]
    T = saved["log"].sparse["temperature_c"][1]
    assert lo <= np.nanmin(T) and hi >= np.nanmax(T)
    assert set(v["Error T̂ − T [K]"]["contents"]) == {"/exp01/temperature/error"}
    assert set(v["Spindle speed n, n_set [1/min]"]["contents"]) == {
        "/exp01/speed/actual", "/exp01/speed/set", "/exp01/speed/replay_set"}
    assert {"/exp01/torque/measured", "/exp01/torque/model"} <= set(
        v["Spindle torque: measured vs model [N·m]"]["contents"])
    assert "Axial force F_z [N]" in v
    assert v["Soft-sensor and controller flags [0/1]"]["range"] == [-0.05, 1.05]
    assert v["Experiment"]["class"] == "TextDocument"
    assert v["Phases and controller"]["class"] == "TextLog"

def test_campaign_is_one_recording_with_a_tab_per_experiment(files, tmp_path):
    out = tmp_path / "campaign.rrd"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        prepared = view.save([files["replay"], files["mcap"], CANONICAL], out)
    assert [p.root for p in prepared] == ["exp01", "exp01_2", "canonical"]
    r = RrdReader(str(out))
    assert len(r.recordings()) == 1 and len(r.blueprints()) == 1
    got = scalars(out)
    for root in ("exp01", "exp01_2", "canonical"):
        assert f"/{root}/torque/measured" in got
    rows = dict(blueprint_rows(out))
    root_id = bytes(rows["/viewport"]["ViewportBlueprint:root_container"][0]).hex()
    containers = {ent.split("/")[-1].replace("-", ""): c for ent, c in rows.items()
                  if ent.startswith("/container/")}
    root = containers[root_id]
    assert root["ContainerBlueprint:container_kind"] == [1]  # tabs
    tab_names = [containers[c.split("/")[-1].replace("-", "")]
                 ["ContainerBlueprint:display_name"][0]
                 for c in root["ContainerBlueprint:contents"]]
    assert tab_names == ["exp01", "exp01", "canonical"]
