"""The simulator (fswlog.simulate): the paper's experiments as data, determinism,
quantisation, closed-loop bit-exactness and the writers. Everything here is SIMULATED."""

from __future__ import annotations

import gzip
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fswlog import engine, params
from fswlog import plant as pl
from fswlog import simulate as sim
from fswlog.errors import OutputExistsError, ParameterError
from fswlog.signals import LOG_BY_NAME

# short runs keep the suite fast: 16 s covers approach, plunge, dwell, the weld start
# and (closed loop) the first second with the controller on
SHORT_S = 16.5


@pytest.fixture(scope="module")
def open_loop():
    return sim.simulate(3, duration_s=SHORT_S)


@pytest.fixture(scope="module")
def closed_loop():
    return sim.simulate(11, duration_s=SHORT_S)


def read_csv(path):
    """A plain reader: '#' lines, a header row, empty cell = NaN, Python float()."""
    with gzip.open(path, "rt", encoding="utf-8") as f:
        lines = f.read().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if not ln.startswith("#")]
    names = body[0].split(",")
    cells = [row.split(",") for row in body[1:]]
    cols = {name: np.array([float(r[j]) if r[j] else math.nan for r in cells])
            for j, name in enumerate(names)}
    return comments, cols


def same(a, b):
    return np.array_equal(a, b, equal_nan=True)


# --- the paper's experiments --------------------------------------------------------------


@pytest.mark.parametrize("number", range(1, 15))
def test_paper_experiment_has_the_tables_values(number):
    exp = sim.paper_experiment(number)
    info = exp.experiment
    assert info.simulated is True
    assert "SIMULATED" in info.notes
    assert info.sample_period_s == 0.001
    assert info.weld_end_s > info.weld_start_s
    if number <= 10:
        alloy, v, n0, n1, dn, fz = sim.TABLE_1[number]
        assert (info.alloy, info.welding_speed_mm_min, info.axial_force_n) == (
            alloy, v, fz * 1000)
        assert (exp.plant["n_first_rpm"], exp.plant["n_last_rpm"],
                exp.plant["n_step_rpm"]) == (n0, n1, dn)
        assert exp.plant["n_plunge_rpm"] == (1000.0 if number in sim.LOW_RPM_PLUNGE else n0)
        assert not exp.controller.enabled
    else:
        v, fz, t_set, t_corr, joint = sim.TABLE_2[number]
        c = exp.controller
        assert c.enabled and (c.T_set_c, c.T_corr_k) == (t_set, t_corr)
        assert c.t_on_s == pytest.approx(info.weld_start_s + 3.0)
        assert (info.welding_speed_mm_min, info.axial_force_n, info.joint_type) == (
            v, fz * 1000, joint)
    # the experiment file round-trips through TOML, [plant] included
    back = params.from_dict(tomllib.loads(params.to_toml(exp)))
    assert back == exp


def test_exp14_timing():
    exp = sim.paper_experiment(14)
    assert exp.experiment.weld_start_s == 18.0  # the welding motion starts at 18 s
    assert exp.plant["narrow_until_s"] == 89.0  # leaves the narrow strip at 89 s


@pytest.mark.parametrize("bad", [0, 15, -1, 2.5, True, "3"])
def test_paper_experiment_rejects_other_numbers(bad):
    with pytest.raises(ParameterError, match="experiments 1 to 14"):
        sim.paper_experiment(bad)


# --- determinism ------------------------------------------------------------------------


def test_same_seed_same_arrays_and_bytes(open_loop, tmp_path):
    again = sim.simulate(3, duration_s=SHORT_S)
    assert open_loop.columns.keys() == again.columns.keys()
    for name in open_loop.columns:
        assert same(open_loop.columns[name], again.columns[name]), name
    a = sim.write_raw(open_loop, tmp_path / "a")
    b = sim.write_raw(again, tmp_path / "b")
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
    other = sim.simulate(3, duration_s=SHORT_S, seed=99)
    assert not same(open_loop.columns["spindle_torque_nm"], other.columns["spindle_torque_nm"])
    assert other.experiment.plant["seed"] == 99


def test_write_raw_refuses_to_overwrite_without_force(open_loop, tmp_path):
    sim.write_raw(open_loop, tmp_path, stem="x")
    with pytest.raises(OutputExistsError, match=r"x\.csv\.gz: exists"):
        sim.write_raw(open_loop, tmp_path, stem="x", force=False)
    assert len(sim.write_raw(open_loop, tmp_path, stem="x")) == 2  # default: overwrite


def test_gzip_header_is_deterministic(open_loop, tmp_path):
    csv_path, _ = sim.write_raw(open_loop, tmp_path)
    raw = csv_path.read_bytes()
    assert raw[:2] == b"\x1f\x8b"
    assert raw[4:8] == b"\x00\x00\x00\x00"  # mtime 0
    assert raw[3] & 0x08 == 0  # no file name stored
    assert not list(tmp_path.glob(".*tmp"))  # atomic write left no temp file


# --- the log ----------------------------------------------------------------------------


def test_written_values_are_the_values_the_loop_used(open_loop, closed_loop, tmp_path):
    for result in (open_loop, closed_loop):
        csv_path, toml_path = sim.write_raw(result, tmp_path, stem=f"w{result.number}")
        comments, cols = read_csv(csv_path)
        assert list(cols) == [n for n in LOG_BY_NAME if n in result.columns]
        for name, values in result.columns.items():
            assert same(cols[name], values), name
        exp = params.load(toml_path)
        assert exp == result.experiment
        assert exp.experiment.simulated is True
        assert any("SIMULATED" in c for c in comments)
        assert any(f"seed {result.seed}" in c for c in comments)
        assert any(f"experiment {result.number}" in c for c in comments)


def test_measurements_are_quantised(open_loop):
    c = open_loop.columns
    for name, decimals in [("spindle_torque_nm", 2), ("spindle_speed_rpm", 1),
                           ("axial_force_n", 0), ("temperature_c", 1),
                           ("welding_speed_mm_min", 1), ("tool_position_mm", 2)]:
        x = c[name][np.isfinite(c[name])]
        np.testing.assert_array_equal(x, np.array([float(f"{v:.{decimals}f}") for v in x]))
    for name in ("spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"):
        assert np.all(c[name] >= 0)  # magnitudes: nothing for the reader to fold


def test_open_loop_columns_and_phases():
    r = sim.simulate(1, duration_s=40.0)
    c, info = r.columns, r.experiment.experiment
    assert "temperature_hat_c" not in c and "controller_active" not in c
    t, v, x = c["time_s"], c["welding_speed_mm_min"], c["tool_position_mm"]
    w0 = info.weld_start_s
    assert set(r.phases) == {"approach", "plunge", "dwell", "weld", "retract", "air"}
    assert np.all(v[t < w0] == 0.0)
    assert np.median(v[(t > w0 + 1) & (t < 40)]) == pytest.approx(100.0, abs=0.5)
    assert np.all(np.abs(x[t < w0]) <= 0.03)
    assert x[-1] == pytest.approx(100.0 * (40.0 - w0 - 0.25) / 60.0, abs=0.1)
    F_set = c["axial_force_set_n"]
    assert F_set[0] == 0.0 and F_set[int(w0 * 1000)] == 8300.0
    n_set = c["spindle_speed_set_rpm"]
    assert np.all(n_set[t < w0] == 1000.0)  # low-RPM experiment: plunge at 1000 1/min
    assert set(np.unique(n_set[t >= w0])) <= {400.0, 500.0, 600.0}
    # the thermocouple: empty cells between the 10 Hz samples and in dropouts
    T = c["temperature_c"]
    idx = np.flatnonzero(np.isfinite(T))
    assert np.all(np.diff(idx) % 100 == 0)
    assert idx.size < len(T) // 100
    # the temperature recovers within 10-15 s after the drop from 1000 to 400 1/min
    Tt = r.truth["temperature_true_c"]
    k = int((w0 + 14.0) * 1000)
    assert abs(Tt[k] - Tt[k + 1000]) < 1.5


def test_staircase_covers_the_table_range():
    exp = sim.paper_experiment(2)
    sch = sim.schedule(exp, sim.pl.plant_params(exp.plant), 0.001)
    w = (sch.time_s >= exp.experiment.weld_start_s) & (sch.time_s < exp.experiment.weld_end_s)
    levels = np.unique(sch.n_set_operator_rpm[w])
    np.testing.assert_array_equal(levels, [600.0, 700.0, 800.0, 900.0, 1000.0])


def test_fast_weld_cools_when_the_motion_starts():
    r = sim.simulate(4, duration_s=20.0)
    T = r.truth["temperature_true_c"]
    k = int(r.experiment.experiment.weld_start_s * 1000)
    assert T[k + 5000] < T[k] - 15


# --- closed loop ------------------------------------------------------------------------


def test_closed_loop_replay_is_bit_exact(closed_loop, tmp_path):
    csv_path, toml_path = sim.write_raw(closed_loop, tmp_path)
    _, cols = read_csv(csv_path)
    exp = params.load(toml_path)
    active = cols["controller_active"]
    assert active.any() and not active[0]
    inputs = engine.ReplayInputs(
        spindle_torque_nm=cols["spindle_torque_nm"], spindle_speed_rpm=cols["spindle_speed_rpm"],
        axial_force_n=cols["axial_force_n"], spindle_speed_set_rpm=cols["spindle_speed_set_rpm"],
        controller_active=active, temperature_set_c=cols["temperature_set_c"])
    out = engine.run(inputs, exp, exp.experiment.sample_period_s, controller=True,
                     engine="compiled").outputs
    assert np.array_equal(out["spindle_speed_set_replay_rpm"], cols["spindle_speed_set_rpm"])
    assert np.array_equal(out["temperature_hat_replay_c"], cols["temperature_hat_c"])
    # before the switch-on the command is the operator's 1000 1/min
    k_on = int(np.argmax(active))
    assert np.all(cols["spindle_speed_set_rpm"][:k_on] == 1000.0)
    assert cols["spindle_speed_set_rpm"][k_on + 500] != 1000.0


def test_closed_loop_spindle_follows_the_previous_command(closed_loop):
    c = closed_loop.columns
    k_on = int(np.argmax(c["controller_active"]))
    n_true = closed_loop.truth["spindle_speed_true_rpm"]
    p = sim.pl.plant_params(closed_loop.experiment.plant)
    a = 0.001 / (p.tau_spindle_s + 0.001)
    k = k_on + 200
    expected = n_true[k - 1] + a * (c["spindle_speed_set_rpm"][k - 1] - n_true[k - 1])
    assert n_true[k] == expected


def test_closed_loop_columns(closed_loop):
    c = closed_loop.columns
    assert np.all(c["temperature_set_c"] == 500.0)
    assert set(np.unique(c["controller_active"])) == {0.0, 1.0}
    t_on = closed_loop.experiment.controller.t_on_s
    assert c["time_s"][int(np.argmax(c["controller_active"]))] == pytest.approx(t_on)
    assert np.all(np.isfinite(c["temperature_hat_c"]))


def test_evaluate(closed_loop):
    ev = sim.evaluate(closed_loop)
    assert ev["replay_bit_exact"] is True
    assert ev["n_samples"] > 20
    assert abs(ev["mean_error_k"]) < 30
    assert ev["n_set_start_rpm"] == 1000.0


def test_simulate_an_experiment_object():
    exp = params.from_dict({
        "experiment": {"welding_speed_mm_min": 300.0, "axial_force_n": 8000.0},
        "plant": {"n_first_rpm": 900.0, "n_last_rpm": 1100.0, "n_step_rpm": 200.0,
                  "n_plunge_rpm": 900.0, "level_s": 2.0, "first_level_s": 2.0,
                  "pyramid": False, "seed": 5},
    })
    r = sim.simulate(exp, duration_s=14.0)
    assert r.number is None and r.seed == 5
    assert r.experiment.experiment.simulated is True
    assert r.experiment.plant["torque_offset_nm"] == pytest.approx(
        sim.pl.torque_mismatch_nm(300.0, 8000.0, "EN AW-6082-T6"))
    assert sim.default_stem(r) == "weld_simulated"
    with pytest.raises(ParameterError, match="duration_s"):
        sim.simulate(exp, duration_s=0.0)
    with pytest.raises(ParameterError, match=r"\[plant\] bogus"):
        sim.simulate(params.replace(exp, plant={"bogus": 1.0}))


def test_main_usage(capsys):
    assert sim.main([]) == 2
    assert "SIMULATED" in capsys.readouterr().out


def test_paper_experiment_smooth_mismatch():
    exp = sim.paper_experiment(12, "smooth")
    assert exp.plant["torque_offset_nm"] == pl.smooth_torque_mismatch_nm(
        exp.experiment.welding_speed_mm_min, exp.experiment.axial_force_n, exp.experiment.alloy)
    assert sim.paper_experiment(12).plant["torque_offset_nm"] == -10.5


def test_air_run_has_no_contact_and_visits_every_table_speed():
    res = sim.air_run(level_s=0.2)
    n_set = res.columns["spindle_speed_set_rpm"]
    for speed, _ in params.IDLE_TORQUE_TABLE:
        assert np.any(n_set == speed)
    assert np.all(res.columns["axial_force_n"] == 0.0)
    assert "temperature_c" not in res.columns


def test_simulate_files_keeps_the_names_under_overrides_and_ingests_on_request(tmp_path):
    from fswlog import simulate as sim

    lines: list[str] = []
    written = sim.simulate_files(tmp_path, numbers=(1, 2), duration_s=3.0,
                                 overrides=("twin.K_i=800",), write_mcap=True,
                                 progress=lines.append)
    names = [Path(p).name for p in written]
    assert names == ["exp01_simulated.csv.gz", "exp01_simulated.toml", "exp01_simulated.mcap",
                     "exp02_simulated.csv.gz", "exp02_simulated.toml", "exp02_simulated.mcap"]
    assert all(Path(p).is_file() for p in written)
    assert lines == ["[1/2] simulating exp01_simulated …", "[2/2] simulating exp02_simulated …"]
    assert "K_i = 800.0" in (tmp_path / "exp01_simulated.toml").read_text()
