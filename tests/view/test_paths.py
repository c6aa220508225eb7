"""fswlog.view.paths: the one entity-path mapping and the experiment roots."""

from __future__ import annotations

import numpy as np

from fswlog import params, view
from fswlog.dataset import WeldLog
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS


def test_entity_paths_follow_the_data_model():
    paths = {s.name: view.entity_path("exp01", s) for s in LOG_SIGNALS[1:] + REPLAY_SIGNALS[1:]}
    assert len(set(paths.values())) == len(paths)
    expected = {
        "temperature_c": "/exp01/temperature/measured",
        "temperature_hat_replay_c": "/exp01/temperature/twin",
        "temperature_hat_c": "/exp01/temperature/online_twin",
        "temperature_set_c": "/exp01/temperature/set",
        "spindle_torque_nm": "/exp01/torque/measured",
        "spindle_torque_model_nm": "/exp01/torque/model",
        "process_torque_model_nm": "/exp01/torque/process_model",
        "spindle_speed_rpm": "/exp01/speed/actual",
        "spindle_speed_set_rpm": "/exp01/speed/set",
        "spindle_speed_set_replay_rpm": "/exp01/speed/replay_set",
        "axial_force_n": "/exp01/force/actual",
        "axial_force_set_n": "/exp01/force/set",
        "soft_sensor_ill_conditioned": "/exp01/soft_sensor/ill_conditioned",
        "observer_saturated": "/exp01/soft_sensor/saturated",
        "controller_active": "/exp01/controller/active",
        "l1_sigma_hat_rpm": "/exp01/controller/sigma_hat",
        "welding_speed_mm_min": "/exp01/motion/welding_speed",
    }
    for name, path in expected.items():
        assert paths[name] == path
    assert view.entity_path("exp01", view.TEMPERATURE_ERROR) == "/exp01/temperature/error"
    twin = REPLAY_SIGNALS[1]
    assert view.entity_path("exp01", twin, "K_i_800") == "/exp01/temperature/twin_K_i_800"


def test_sanitise_and_experiment_root():
    assert view.sanitise("exp 01/a.b") == "exp_01_a_b"
    assert view.sanitise("…") == "log"
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), path="/x/weld 3.replay.mcap")) \
        == "weld_3"
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), path="run-7.csv.gz")) == "run-7"
    exp = params.with_overrides(params.Experiment(), ["experiment.id=Exp #2"])
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), experiment=exp,
                                        path="a.mcap")) == "Exp_2"


def test_experiment_root_strips_only_weld_log_endings():
    def root(path):
        return view.experiment_root(WeldLog(time_s=np.zeros(1), path=path))

    assert root("w.parquet") == "w" and root("w.MF4") == "w" and root("w.tsv.gz") == "w"
    assert root("w.bin") == "w_bin"  # not a weld-log ending: kept, sanitised
    assert root(".mcap") == "mcap"  # nothing left: the name itself
    assert view.experiment_root(WeldLog(time_s=np.zeros(1))) == "log"
