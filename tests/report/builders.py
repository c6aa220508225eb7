"""Synthetic logs for the report tests, with their numbers worked out by hand.

The hand log (``hand_log``): base clock 0–3 s at 100 Hz (301 rows); a 10 Hz thermocouple
(multi-rate) at 0.0, 0.1, …, 3.0 s with a dropout (1.1–1.4 s missing) and a NaN value
at 1.7 s; T = 500 °C. T̂ is 900 °C on every row *except* the thermocouple's rows, where
T̂ = 500 + e with e = +15 K at 0.5 s, −15 K at 2.0 s, +30 K at 2.5 s and 0 elsewhere —
so any evaluation on the base clock (zero-order-held T) or at a held row gives wildly
different numbers. Row 1.6 s has input_held = 1 (T̂ 900 there), row 2.2 s step_skipped
= 1 (T̂ 900). The experiment's weld window is 0.5–2.5 s (no phase signal is logged, so
the ``experiment`` method applies).

In the window: 17 native samples (0.5–1.0 → 6, 1.5–2.5 → 11); missing 1 (1.7), masked
2 (1.6, 2.2) → 14 used with errors [+15, −15, +30, 0 × 11]:
    bias = 30/14; mean(e²) = 1350/14; RMSE = sqrt(1350/14); RMSPE = RMSE/500·100;
    MAE = 60/14; std = sqrt(1350/14 − (30/14)²); min −15, max 30;
    p05: position 0.05·13 = 0.65 → −15 + 0.65·15 = −5.25;
    p95: position 0.95·13 = 12.35 → 15 + 0.35·15 = 20.25.
Dropouts (finite samples only, gaps > 1.5·0.1 s): 1.0→1.5 (0.5 s) and 1.6→1.8 (0.2 s,
the NaN at 1.7) → 2 dropouts, (0.5 − 0.1) + (0.2 − 0.1) = 0.5 s, longest gap 0.5 s.
"""

from __future__ import annotations

import math
import os

import numpy as np

from fswlog import params
from fswlog.dataset import WeldLog, write_mcap

T_BASE = np.round(np.arange(301) * 0.01, 10)
ERRORS_AT = {0.5: 15.0, 2.0: -15.0, 2.5: 30.0}
USED_ERRORS = [15.0, -15.0, 30.0] + [0.0] * 11


def _row(t: float) -> int:
    return int(round(t * 100))


def hand_log(*, offset_k: float = 0.0, flags: bool = True, exp_id: str = "hand-01",
             weld: tuple[float, float] = (0.5, 2.5)) -> WeldLog:
    t_tc = np.round(np.arange(31) * 0.1, 10)
    t_tc = t_tc[~((t_tc > 1.05) & (t_tc < 1.45))]
    T = np.full(t_tc.size, 500.0)
    T[np.isclose(t_tc, 1.7)] = np.nan
    T_hat = np.full(T_BASE.size, 900.0)
    for tt in t_tc:
        T_hat[_row(tt)] = 500.0 + ERRORS_AT.get(round(float(tt), 1), 0.0) + offset_k
    held = np.zeros(T_BASE.size)
    skipped = np.zeros(T_BASE.size)
    held[_row(1.6)] = 1.0
    skipped[_row(2.2)] = 1.0
    T_hat[_row(1.6)] = T_hat[_row(2.2)] = 900.0
    ill = np.zeros(T_BASE.size)
    ill[[_row(0.6), _row(0.7)]] = 1.0
    replay = {"temperature_hat_replay_c": T_hat}
    if flags:
        replay.update(input_held=held, step_skipped=skipped,
                      soft_sensor_ill_conditioned=ill, observer_saturated=np.zeros(T_BASE.size))
    n_set = np.where(T_BASE < 2.0, 800.0, 900.0)
    exp = params.from_dict({"experiment": {
        "id": exp_id, "alloy": "EN AW-5083-H111", "welding_speed_mm_min": 200.0,
        "axial_force_n": 7800.0, "weld_start_s": weld[0], "weld_end_s": weld[1]}})
    return WeldLog(time_s=T_BASE.copy(), signals={"spindle_speed_set_rpm": n_set},
                   sparse={"temperature_c": (t_tc, T)}, replay=replay, experiment=exp)


def write(log: WeldLog, path) -> str:
    with open(path, "wb") as f:
        write_mcap(log, f)
    return os.fspath(path)


def hand_expected(errors, T=500.0):
    n = len(errors)
    bias = sum(errors) / n
    ms = sum(e * e for e in errors) / n
    return dict(bias_k=bias, rmse_k=math.sqrt(ms), rmspe_percent=math.sqrt(ms) / T * 100,
                mae_k=sum(abs(e) for e in errors) / n, std_k=math.sqrt(ms - bias * bias),
                min_k=min(errors), max_k=max(errors))


def lag_signal(t):
    """A smooth, non-periodic temperature course [°C]."""
    return 400 + 30 * np.tanh((t - 8.0) / 1.5) + 10 * np.sin(2 * np.pi * t / 7.3)


def step_log() -> WeldLog:
    # n_set 500 → 700 at 10 s; T and T̂ are first-order lags (τ = 1 s) from 450 to 500 °C
    # (T̂ 8 K above T), T sampled at 10 Hz. Steady states: last 3 s before the end.
    t = np.round(np.arange(2001) * 0.01, 10)
    n_set = np.where(t < 10.0, 500.0, 700.0)
    rise = np.where(t < 10.0, 0.0, 1.0 - np.exp(-(t - 10.0) / 1.0))
    T_true = 450.0 + 50.0 * rise
    t_tc = t[::10]
    exp = params.from_dict({"experiment": {"id": "step", "weld_start_s": 2.0,
                                           "weld_end_s": 20.0}})
    return WeldLog(time_s=t, signals={"spindle_speed_set_rpm": n_set},
                   sparse={"temperature_c": (t_tc, T_true[::10])},
                   replay={"temperature_hat_replay_c": T_true + 8.0,
                           "input_held": np.zeros(t.size), "step_skipped": np.zeros(t.size)},
                   experiment=exp)


def control_log(*, logged: bool = True) -> WeldLog:
    # controller on from 5 s; T = 495 °C, T̂ = 502 °C after it, T_set 500 °C; n_set 800
    # then 600 (dips to 450 at 6 s) → T − T_set = −5 K, T̂ − T_set = +2 K after 15 s.
    t = np.round(np.arange(3001) * 0.01, 10)
    active = (t >= 5.0).astype(float)
    n_set = np.where(t < 5.0, 800.0, 600.0)
    n_set[(t >= 6.0) & (t < 6.5)] = 450.0
    exp = params.from_dict({"experiment": {"id": "ctl", "weld_start_s": 1.0,
                                           "weld_end_s": 30.0},
                            "controller": {"enabled": True, "T_set_c": 500.0,
                                           "T_corr_k": -3.0}})
    sig = {"spindle_speed_set_rpm": n_set, "controller_active": active,
           "temperature_hat_c": np.full(t.size, 502.0)}
    return WeldLog(time_s=t, signals=sig if logged else {},
                   sparse={"temperature_c": (t[::10], np.full(t[::10].size, 495.0))},
                   experiment=exp)
