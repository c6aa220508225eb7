"""Replay of a weld log: clock checks, controller modes, verify, outputs and metadata."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import dataset, mcap, params, replay
from fswlog.errors import InputError, VerificationError
from fswlog.mcap.validate import validate


def make_log(n=2000, ts=0.001, *, jitter=None, closed=False, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * ts
    if jitter is not None:
        t = t + jitter
    log = dataset.WeldLog(time_s=t, path="mem.mcap")
    log.signals["spindle_torque_nm"] = rng.normal(110, 1, n)
    log.signals["spindle_speed_rpm"] = rng.normal(1000, 1, n)
    log.signals["axial_force_n"] = rng.normal(8300, 10, n)
    log.signals["spindle_speed_set_rpm"] = np.full(n, 1000.0)
    exp = params.Experiment()
    if closed:
        log.signals["controller_active"] = (np.arange(n) >= n // 2).astype(float)
        exp = params.with_overrides(exp, ["controller.T_set_c=530"])
    log.experiment = exp
    return log


def test_uniform_clock_passes_with_jitter():
    log = make_log(jitter=np.random.default_rng(0).uniform(-1e-4, 1e-4, 2000))
    _, tb = replay.check_timebase(log)
    assert tb.source == "mean step" and not tb.resampled
    assert tb.sample_period_s == pytest.approx(0.001, rel=1e-4)  # ±0.1 ms jitter at the ends


def test_gap_is_refused_with_the_worst_step():
    log = make_log()
    log.time_s = np.concatenate([log.time_s[:1000], log.time_s[1000:] + 0.0305])
    with pytest.raises(InputError, match=r"mem\.mcap: timestamps are not uniform at the "
                       r"sample period 0\.001 s \(median step\): worst step 0\.0315 s at "
                       r"t = 0\.999 s \(row 1000 → 1001\); use --resample"):
        replay.check_timebase(log)


def test_resample_by_zero_order_hold():
    log = make_log(n=100)
    keep = np.r_[0:50, 60:100]  # ten samples missing
    log.time_s = log.time_s[keep]
    for k in list(log.signals):
        log.signals[k] = log.signals[k][keep]
    out, tb = replay.check_timebase(log, resample=True)
    assert tb.resampled and tb.resampled_rows == 100 and out.n_rows == 100
    tq = out.signals["spindle_torque_nm"]
    assert np.all(tq[50:60] == tq[49])  # held through the gap
    assert np.array_equal(tq[60:], log.signals["spindle_torque_nm"][50:])


def test_modes():
    exp = params.Experiment()
    assert replay.controller_mode(make_log(), exp) == "off"
    assert replay.controller_mode(make_log(closed=True), exp) == "closed_loop"
    shadow = params.with_overrides(exp, ["controller.T_set_c=520"])
    assert replay.controller_mode(make_log(), shadow) == "shadow"
    enabled = params.with_overrides(exp, ["controller.enabled=true"])
    assert replay.controller_mode(make_log(), enabled) == "closed_loop"


def test_twin_replay_outputs_and_record():
    log, rep = replay.replay_log(make_log())
    assert rep.mode == "off" and rep.n_steps == 2000
    assert "spindle_speed_set_replay_rpm" not in log.replay
    assert log.replay["temperature_hat_replay_c"].shape == (2000,)
    rec = rep.record()
    assert rec["spec"] == "twin-and-controller v1.2"
    assert rec["spec_sections"] == "1,2,3,4,7"
    assert rec["controller_applied"] == "false"
    assert all(isinstance(v, str) for v in rec.values())


def test_shadow_mode_is_labelled_not_applied(tmp_path):
    log = make_log()
    log.experiment = params.with_overrides(log.experiment, ["controller.T_set_c=520"])
    log, rep = replay.replay_log(log)
    assert rep.mode == "shadow"
    out = tmp_path / "s.mcap"
    replay.write_replay(log, rep, str(out))
    c = mcap.read(out)
    ch = next(ch for ch in c.channels.values() if ch.topic == "/replay")
    assert ch.metadata["controller_applied"] == "false"
    assert "NOT applied" in ch.metadata["note"]
    assert c.metadata["replay"]["mode"] == "shadow"


def test_verify_detects_a_changed_command():
    log, _ = replay.replay_log(make_log(closed=True))
    # the log's command after activation is the operator's 1000, not what the controller says
    with pytest.raises(VerificationError) as info:
        replay.verify(log)
    assert info.value.exit_code == 3
    assert "first at step 1000" in str(info.value)
    res = replay.compare(log)
    assert not res.ok and str(res.error()) == str(info.value)
    assert res.signals["spindle_speed_set_rpm"].first_step == 1000
    # writing the replayed command into the log makes it verify bit-exact
    log.signals["spindle_speed_set_rpm"] = log.replay["spindle_speed_set_replay_rpm"].copy()
    assert replay.verify(log).ok


def test_verify_tolerance():
    log, _ = replay.replay_log(make_log())
    log.signals["temperature_hat_c"] = log.replay["temperature_hat_replay_c"] + 1e-6
    with pytest.raises(VerificationError):
        replay.verify(log, 0.0)
    assert replay.verify(log, 1e-5).ok


def test_missing_required_signal():
    log = make_log()
    del log.signals["axial_force_n"]
    with pytest.raises(InputError, match="missing signal.*axial_force_n"):
        replay.replay_log(log)


def test_replay_output_is_deterministic(tmp_path):
    for name in ("a.mcap", "b.mcap"):
        log, rep = replay.replay_log(make_log(closed=True))
        replay.write_replay(log, rep, str(tmp_path / name))
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_overrides_are_recorded(tmp_path):
    log = make_log()
    log.experiment = params.with_overrides(log.experiment, ["twin.K_i=800"])
    log, rep = replay.replay_log(log)
    replay.write_replay(log, rep, str(tmp_path / "o.mcap"))
    back = dataset.read_mcap(tmp_path / "o.mcap")
    assert back.experiment.twin.K_i == 800.0
    assert back.metadata["replay"]["engine"] == "compiled"


# --- the output selection (--outputs) ---------------------------------------------------


def test_output_selection_by_set_and_by_name():
    from fswlog.errors import ParameterError
    from fswlog.signals import MAIN_REPLAY_OUTPUTS, REPLAY_SIGNALS

    main = replay.select_outputs()
    assert main == replay.select_outputs("main")
    assert main.label == "main" and set(main.names) == set(MAIN_REPLAY_OUTPUTS)
    every = replay.select_outputs("all")
    assert every.names == tuple(s.name for s in REPLAY_SIGNALS[1:]) and every.label == "all"
    # names come back in schema order; the sets by name are labelled as the sets
    picked = replay.select_outputs("torque_error_nm, temperature_hat_replay_c,time_s")
    assert picked.names == ("temperature_hat_replay_c", "torque_error_nm")
    assert picked.label == "temperature_hat_replay_c,torque_error_nm"
    assert replay.select_outputs(list(reversed(MAIN_REPLAY_OUTPUTS))).label == "main"
    # a twin-only replay has no controller outputs
    assert "controller_active_replay" not in main.for_mode("off")
    assert "controller_active_replay" in main.for_mode("shadow")
    assert replay.full_outputs("off") == every.for_mode("off")
    with pytest.raises(ParameterError, match="unknown replay output.*nothing_c"):
        replay.select_outputs("temperature_hat_replay_c,nothing_c")
    with pytest.raises(ParameterError, match="no replay output named"):
        replay.select_outputs(" , ")


@pytest.mark.parametrize("outputs", [None, "all", "temperature_hat_replay_c,l1_predictor_c"])
def test_write_replay_writes_the_selected_outputs_and_names_them(tmp_path, outputs):
    log, rep = replay.replay_log(make_log(closed=True))
    every = dict(log.replay)
    out = tmp_path / "o.mcap"
    replay.write_replay(log, rep, str(out), outputs=outputs)
    assert log.replay == every  # the log keeps every output
    sel = replay.select_outputs(outputs)
    back = dataset.read_mcap(out)
    assert sorted(back.replay) == sorted(sel.names)
    for k, v in back.replay.items():
        assert v.view(np.uint64).tolist() == every[k].view(np.uint64).tolist(), k
    c = mcap.read(out)
    ch = next(ch for ch in c.channels.values() if ch.topic == "/replay")
    assert ch.metadata["outputs"] == sel.label
    assert ch.metadata["fields"] == ",".join(["time_s", *sel.names])


def test_a_file_of_the_previous_layout_reads_as_before(tmp_path):
    """Every output and message indexes, as fswlog wrote replays before ``--outputs``:
    it reads with all its outputs, and a consumer that needs them all uses it as it is."""
    from fswlog.analysis import ReplayPolicy, ensure_replay

    log, rep = replay.replay_log(make_log(closed=True))
    log.metadata["replay"] = rep.record()
    old = tmp_path / "old.mcap"
    with open(old, "wb") as f:
        dataset.write_mcap(log, f)  # the writer's defaults: the previous layout
    with open(old, "rb") as f:
        from mcap.reader import make_reader

        summ = make_reader(f).get_summary()
    assert all(ci.message_index_offsets for ci in summ.chunk_indexes)
    back = dataset.read_mcap(old)
    assert sorted(back.replay) == sorted(log.replay) and len(back.replay) == 16
    got, info = ensure_replay(back, ReplayPolicy(complete=True))
    assert got is back and info.source == "stored"
    validate(old)
