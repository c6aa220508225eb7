"""fswlog.analysis: the shared analysis step — phases of a loaded log, and the one rule
for using a stored replay or replaying (`ensure_replay` with each fallback)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fswlog.analysis import ReplayInfo, ReplayPolicy, ReplayRun, ensure_replay, phases
from fswlog.dataset import load
from fswlog.errors import FswlogWarning, InputError, ParameterError
from fswlog.phases import PhaseSettings
from tests.report.builders import hand_log


@pytest.fixture(scope="module")
def open_loop(tmp_path_factory):
    """A short simulated open-loop weld (exp. 1, 8 s), loaded from its raw CSV: it has
    no stored replay and no controller set point."""
    from fswlog.simulate import simulate, write_raw

    d = tmp_path_factory.mktemp("weld")
    write_raw(simulate(1, duration_s=8.0), d, stem="exp01")
    return load(str(d / "exp01.csv.gz"))


def test_phases_of_a_log_use_its_experiment_window():
    p = phases(hand_log())  # no phase signal logged: the experiment's 0.5–2.5 s
    assert (p.method, p.weld) == ("experiment", (0.5, 2.5))
    assert phases(hand_log(), PhaseSettings(settle_s=1.0)) == p


def test_a_stored_replay_with_what_is_needed_is_used_as_it_is():
    log = hand_log()
    got, info = ensure_replay(log, ReplayPolicy(need=("temperature_hat_replay_c",)))
    assert got is log
    assert info == ReplayInfo("stored", None, "T̂ from the stored replay")
    assert info.as_dict() == {"source": "stored", "mode": None,
                              "text": "T̂ from the stored replay"}


def test_a_stored_replay_without_one_value_per_row_is_an_error():
    log = hand_log()
    log.replay["input_held"] = log.replay["input_held"][:-1]
    with pytest.raises(InputError, match="input_held do not have one value per row"):
        ensure_replay(log, ReplayPolicy())


def test_replayed_when_nothing_is_stored(open_loop):
    got, info = ensure_replay(open_loop, ReplayPolicy(need=("temperature_hat_replay_c",)))
    assert open_loop.replay is None  # the log passed in is not changed
    assert (info.source, info.mode, info.text) == ("replayed", "off", "replayed on the fly")
    assert info.run == ReplayRun("compiled", 0.001, 0, 0)
    assert list(info.as_dict()) == ["source", "mode", "text", "engine", "sample_period_s",
                                    "held_input_steps", "skipped_steps"]
    assert np.isfinite(got.replay["temperature_hat_replay_c"]).any()
    # with --set the stored replay is recomputed and the text names the overrides
    _, again = ensure_replay(got, ReplayPolicy(overrides=("twin.K_i=800",)))
    assert (again.source, again.text) == ("recomputed",
                                          "stored replay recomputed with --set twin.K_i=800")
    # a stored replay that lacks an output is replayed, and the text says so
    _, lacks = ensure_replay(got, ReplayPolicy(need=("temperature_hat_replay_c", "nothing_c")))
    assert lacks.text == "stored replay lacks nothing_c: replayed on the fly"


def test_fallbacks_when_the_controller_cannot_be_replayed(open_loop):
    closed = ReplayPolicy(mode="closed_loop")
    with pytest.raises(InputError, match="cannot replay the controller"):
        ensure_replay(open_loop, closed)
    with pytest.warns(FswlogWarning, match="controller not replayed, showing the twin only"):
        got, info = ensure_replay(open_loop, dataclasses.replace(closed, fallback="twin"))
    assert (info.source, info.mode) == ("replayed", "off")
    assert info.notes and info.notes[0].startswith("controller not replayed (")
    assert "temperature_hat_replay_c" in got.replay


def test_fallback_to_the_stored_replay_when_even_the_twin_fails():
    log = hand_log()  # has a stored replay but none of the twin's inputs
    with pytest.raises(InputError, match="missing signal"):
        ensure_replay(log, ReplayPolicy(recompute=True, fallback="twin"))
    with pytest.warns(FswlogWarning, match="not replayed, showing the logged signals only"):
        got, info = ensure_replay(log, ReplayPolicy(recompute=True,
                                                    fallback="twin_or_stored"))
    assert got is log and info.source == "stored" and info.run is None
    assert info.notes[0].startswith("not replayed: cannot replay: missing signal")


def test_unknown_fallback():
    with pytest.raises(ParameterError, match="unknown replay fallback"):
        ReplayPolicy(fallback="retry")  # type: ignore[arg-type]


# --- a stored replay of the main outputs only (fswlog replay's default) ------------------


@pytest.fixture(scope="module")
def lean_and_full(tmp_path_factory):
    """A short closed-loop weld replayed twice: the default outputs and --outputs all."""
    from fswlog import replay, simulate
    from fswlog.ingest import ingest

    d = tmp_path_factory.mktemp("lean")
    csv, toml = simulate.write_raw(simulate.simulate(11, duration_s=4.0), d, stem="w")
    ingest(str(csv), str(d / "w.mcap"), meta=str(toml))
    replay.replay_file(str(d / "w.mcap"), str(d / "main.mcap"))
    replay.replay_file(str(d / "w.mcap"), str(d / "all.mcap"), outputs="all")
    return load(str(d / "main.mcap")), load(str(d / "all.mcap"))


def test_a_complete_replay_is_asked_for_and_a_lean_one_is_replayed_bit_for_bit(
        lean_and_full):
    lean, full = lean_and_full
    assert len(lean.replay) < len(full.replay) == 16
    # what the lean file holds is enough for a consumer that needs only those
    got, info = ensure_replay(lean, ReplayPolicy(need=("temperature_hat_replay_c",)))
    assert got is lean and info.source == "stored"
    # a consumer that shows every output (view) gets them: replayed here, in the stored
    # replay's mode, to the bit what --outputs all stores
    got, info = ensure_replay(lean, ReplayPolicy(complete=True))
    assert info.source == "replayed" and info.mode == "closed_loop"
    assert "main outputs only" in info.text and "--outputs all" in info.text
    assert sorted(got.replay) == sorted(full.replay)
    for k, v in full.replay.items():
        assert got.replay[k].tobytes() == v.tobytes(), k
    # a complete stored replay is used as it is
    same, info = ensure_replay(full, ReplayPolicy(complete=True))
    assert same is full and info.source == "stored"


def test_a_twin_only_stored_replay_is_complete_without_controller_outputs(lean_and_full):
    lean, _full = lean_and_full
    from fswlog.replay import full_outputs

    twin = dataclasses.replace(lean, replay={k: v for k, v in lean.replay.items()}
                               | {k: lean.replay["temperature_hat_replay_c"]
                                  for k in full_outputs("off") if k not in lean.replay},
                               metadata={**lean.metadata, "replay": {"mode": "off"}})
    got, info = ensure_replay(twin, ReplayPolicy(complete=True))
    assert got is twin and info.source == "stored"
