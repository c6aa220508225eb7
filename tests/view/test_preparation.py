"""fswlog.view.preparation: replays stored, on the fly, recomputed and compared; events."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fswlog import view
from fswlog.dataset import load
from fswlog.errors import FswlogWarning
from fswlog.replay import replay_log
from tests.view.helpers import (
    CANONICAL,
    FORCE_PLATEAU_WARNING,
    hand_log,
    same,
    scalars,
    staircase,
    static_components,
    views,
)

pytestmark = pytest.mark.filterwarnings(FORCE_PLATEAU_WARNING)


def test_raw_log_replayed_on_the_fly_twin_only(tmp_path):
    with pytest.warns(FswlogWarning, match="controller not replayed"):
        p = view.prepare(load(CANONICAL))
    assert (p.replay_source, p.replay_mode) == ("replayed", "off")
    assert p.root == "canonical"
    leaves = set(p.leaves())
    assert "temperature/twin" in leaves and "speed/replay_set" not in leaves
    out = tmp_path / "c.rrd"
    rec = view.build_recording([p])
    view.write_rrd(rec, out)
    ref, _ = replay_log(load(CANONICAL), mode="off")
    got = scalars(out)
    assert same(got["/canonical/temperature/twin"]["values"],
                ref.replay["temperature_hat_replay_c"])

def test_set_point_override_replays_the_controller():
    log = load(CANONICAL)
    p = view.prepare(log, overrides=["controller.T_set_c=500"])
    assert (p.replay_source, p.replay_mode) == ("replayed", "closed_loop")
    by = {s.leaf: s for s in p.series}
    assert np.all(by["temperature/set"].values == 500.0)
    ref, _ = replay_log(load(CANONICAL, overrides=["controller.T_set_c=500"]))
    n_set = by["speed/replay_set"]  # a step series: recorded at its changes
    assert same(staircase(n_set.rows, n_set.values, log.n_rows),
                ref.replay["spindle_speed_set_replay_rpm"])
    assert log.replay is None  # the caller's log is untouched

def test_overrides_recompute_a_stored_replay(files):
    log = load(files["replay"])
    p = view.prepare(log, overrides=["twin.K_i=800"])
    assert p.replay_source == "recomputed"
    ref, _ = replay_log(load(files["mcap"], overrides=["twin.K_i=800"]))
    twin = next(s for s in p.series if s.leaf == "temperature/twin")
    assert same(twin.values, ref.replay["temperature_hat_replay_c"])
    assert not same(twin.values, log.replay["temperature_hat_replay_c"])

def test_compare_overlays_replays(files, tmp_path):
    out = tmp_path / "cmp.rrd"
    view.save([files["replay"]], out, compare="twin.K_i=800,1200")
    got = scalars(out)
    for k in (800, 1200):
        ref, _ = replay_log(load(files["mcap"], overrides=[f"twin.K_i={k}"]))
        e = got[f"/exp01/temperature/twin_K_i_{k}"]
        assert same(e["values"], ref.replay["temperature_hat_replay_c"])
        assert f"/exp01/torque/model_K_i_{k}" in got
        assert f"/exp01/temperature/error_K_i_{k}" in got
    assert same(got["/exp01/temperature/twin"]["values"],
                load(files["replay"]).replay["temperature_hat_replay_c"])  # stored kept
    temp = views(out)["Temperature T, T̂ [°C]"]["contents"]
    assert {"/exp01/temperature/twin_K_i_800", "/exp01/temperature/twin_K_i_1200"} <= set(temp)
    st = static_components(out)
    assert st["/exp01/temperature/twin_K_i_800"]["SeriesLines:names"] == [
        "T̂ (replay) [twin.K_i=800]"]


def test_controller_switches_are_events():
    log = hand_log()
    flag = np.zeros(log.n_rows)
    flag[10:20] = 1.0
    flag[30:] = 1.0  # still on at the end: no "off"
    flag[25] = np.nan  # not a switch
    log = dataclasses.replace(log, signals={**log.signals, "controller_active": flag})
    p = view.prepare(log)
    control = [(e.row, e.text) for e in p.events if e.level == "CONTROL"]
    assert control == [(10, "controller on (logged)"), (20, "controller off (logged)"),
                       (30, "controller on (logged)")]
    assert [e.time_s for e in p.events] == sorted(e.time_s for e in p.events)


def test_prepare_file_reads_a_raw_log_with_the_given_mapping(tmp_path):
    from fswlog.errors import InputError
    from tests.helpers import write_mapped_weld

    src, args = write_mapped_weld(tmp_path / "in", "option")
    p = view.prepare_file(src, mapping=args[1], mode="off")
    assert p.root == "weld"
    with pytest.raises(InputError, match="missing required signals"):
        view.prepare_file(src, mode="off")


def test_a_stored_replay_of_the_main_outputs_is_completed_by_a_replay(files, tmp_path):
    """``fswlog replay`` stores the main outputs by default; the view shows every output,
    so it replays such a file (in the stored mode, to the bit what --outputs all stores)
    and says so, instead of leaving the other entities out."""
    from fswlog.replay import write_replay
    from fswlog.signals import REPLAY_SIGNALS

    log, rep = replay_log(load(files["mcap"]))
    lean = tmp_path / "exp01.replay.mcap"
    write_replay(log, rep, str(lean))
    assert len(load(lean).replay) < len(load(files["replay"]).replay)
    p_lean = view.prepare(load(lean))
    p_full = view.prepare(load(files["replay"]))
    assert (p_full.replay_source, p_lean.replay_source) == ("stored", "replayed")
    assert p_lean.replay_mode == "closed_loop"
    assert "replayed on the fly, controller mode closed_loop" in p_lean.info_md
    leaves = set(p_lean.leaves())
    assert leaves == set(p_full.leaves())
    assert {f"{s.group}/{s.label}" for s in REPLAY_SIGNALS[1:]} <= leaves
    a, b = tmp_path / "lean.rrd", tmp_path / "full.rrd"
    view.write_rrd(view.build_recording([p_lean]), a)
    view.write_rrd(view.build_recording([p_full]), b)
    got, want = scalars(a), scalars(b)
    for s in REPLAY_SIGNALS[1:]:
        ent = f"/exp01/{s.group}/{s.label}"
        assert same(got[ent]["values"], want[ent]["values"]), ent
