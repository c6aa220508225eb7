"""Tests of fswlog.stats, pinned to values worked out by hand in the comments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fswlog.errors import FswlogWarning, InputError, ParameterError
from fswlog.stats import (
    ErrorStats,
    campaign_summary,
    control_performance,
    detect_steps,
    error_statistics,
    estimate_lag,
    pooled_error_statistics,
    step_response,
)

# --- error_statistics on a tiny array --------------------------------------------------

T_TINY = np.array([100.0, 200.0, np.nan, 400.0, 500.0, 0.0, 250.0, 300.0])
TH_TINY = np.array([110.0, 190.0, 300.0, 440.0, 480.0, 5.0, np.nan, 330.0])
EXCL_TINY = np.array([0, 0, 0, 0, 1, 0, 0, 0])
t_TINY = np.arange(8.0)


def tiny(**kw) -> ErrorStats:
    return error_statistics(t_TINY, TH_TINY, T_TINY, exclude=EXCL_TINY, lag=False, **kw)


def test_tiny_counts():
    s = tiny()
    # sample 2: T NaN, sample 6: T̂ NaN -> missing 2; sample 4 masked -> 1
    # used: 0, 1, 3, 5, 7 -> 5; sample 5 has T = 0 °C -> left out of the RMSPE only
    assert (s.n_used, s.n_missing, s.n_masked, s.n_outside_window) == (5, 2, 1, 0)
    assert s.n_excluded == 3
    assert s.n_zero_temperature == 1
    assert (s.window_start_s, s.window_end_s) == (0.0, 7.0)
    assert s.rmspe_kelvin is False


def test_tiny_rmspe_celsius():
    s = tiny()
    # e/T at samples 0, 1, 3, 7: 10/100, -10/200, 40/400, 30/300 = .1, -.05, .1, .1
    # mean of squares = (.01 + .0025 + .01 + .01)/4 = .008125; sqrt = .0901388
    assert s.rmspe_percent == pytest.approx(9.013878, rel=1e-6)


def test_tiny_error_moments_and_percentiles():
    s = tiny()
    # e = [10, -10, 40, 5, 30] (samples 0, 1, 3, 5, 7; the T = 0 sample stays in)
    assert s.bias_k == pytest.approx(15.0)  # 75 / 5
    assert s.mae_k == pytest.approx(19.0)  # 95 / 5
    # mean square = (100 + 100 + 1600 + 25 + 900)/5 = 545
    assert s.rmse_k == pytest.approx(math.sqrt(545.0))
    # population std (ddof = 0): sqrt(545 - 15²) = sqrt(320)
    assert s.std_k == pytest.approx(math.sqrt(320.0))
    assert (s.min_k, s.max_k) == (-10.0, 40.0)
    # sorted [-10, 5, 10, 30, 40]; linear: p05 at 0.05·4 = 0.2 -> -10 + 0.2·15 = -7
    # p95 at 0.95·4 = 3.8 -> 30 + 0.8·10 = 38
    assert s.p05_k == pytest.approx(-7.0)
    assert s.p95_k == pytest.approx(38.0)


def test_tiny_window():
    s = tiny(window=(1.0, 5.0))
    # in window: samples 1..5 (both ends included) -> outside 0, 6, 7
    # sample 2 missing, sample 4 masked; used 1, 3, 5; sample 5 T = 0
    assert (s.n_used, s.n_outside_window, s.n_missing, s.n_masked) == (3, 3, 1, 1)
    assert s.n_excluded == 5
    # e/T: -10/200, 40/400 -> (.0025 + .01)/2 = .00625 -> sqrt = .0790569
    assert s.rmspe_percent == pytest.approx(7.905694, rel=1e-6)
    assert s.bias_k == pytest.approx((-10 + 40 + 5) / 3)
    assert (s.window_start_s, s.window_end_s) == (1.0, 5.0)


def test_tiny_kelvin():
    s = tiny(kelvin=True)
    # reference T + 273.15: 373.15, 473.15, 673.15, 273.15, 573.15 (none is 0)
    rel = np.array([10 / 373.15, -10 / 473.15, 40 / 673.15, 5 / 273.15, 30 / 573.15])
    # = .026799, -.021135, .059422, .018305, .052342
    # squares 7.182e-4 + 4.467e-4 + 3.5310e-3 + 3.351e-4 + 2.7397e-3 = 7.7707e-3
    # mean 1.55414e-3 -> sqrt = .039423 -> 3.9423 %
    assert s.n_zero_temperature == 0
    assert s.rmspe_kelvin is True
    assert s.rmspe_percent == pytest.approx(math.sqrt(np.mean(rel**2)) * 100, rel=1e-12)
    assert s.rmspe_percent == pytest.approx(3.9423, abs=1e-4)
    assert s.bias_k == pytest.approx(15.0)  # the errors are the same in K


def test_as_dict_keys_carry_units_and_are_json_safe():
    d = tiny().as_dict()
    for key in ("rmspe_percent", "bias_k", "std_k", "mae_k", "rmse_k", "min_k", "max_k",
                "p05_k", "p95_k", "lag_s", "ill_conditioned_share", "saturated_share",
                "n_used", "n_excluded", "window_start_s", "window_end_s", "rmspe_kelvin"):
        assert key in d
    assert d["lag_s"] is None  # not computed -> NaN -> None
    assert "errors_k" not in d


def test_flag_shares():
    ill = np.array([1, 1, 1, 0, 0, 0, 0, 0])  # used samples 0, 1 flagged (2 is missing)
    sat = np.array([0, 0, 0, 0, 0, 0, 0, np.nan])  # NaN counts as not set
    s = tiny(ill_conditioned=ill, saturated=sat)
    assert s.ill_conditioned_share == pytest.approx(2 / 5)
    assert s.saturated_share == 0.0
    assert tiny().ill_conditioned_share is None


def test_no_sample_warns_and_gives_nan():
    with pytest.warns(FswlogWarning, match="no sample to evaluate"):
        s = error_statistics([0.0, 1.0], [np.nan, 1.0], [1.0, np.nan])
    assert math.isnan(s.rmspe_percent) and s.n_used == 0 and s.n_missing == 2


def test_bad_inputs():
    with pytest.raises(InputError, match="T_c has shape"):
        error_statistics([0.0, 1.0], [1.0, 2.0], [1.0])
    with pytest.raises(InputError, match="time_s decreases at sample 1"):
        error_statistics([1.0, 0.0], [1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ParameterError, match="before its start"):
        error_statistics([0.0, 1.0], [1.0, 2.0], [1.0, 2.0], window=(1.0, 0.0))


# --- lag --------------------------------------------------------------------------------


def test_lag_of_shifted_sinusoid():
    t = np.arange(0.0, 60.0, 0.01)
    T = 500 + 20 * np.sin(2 * np.pi * t / 20)
    T_hat = 500 + 20 * np.sin(2 * np.pi * (t - 1.5) / 20)  # T̂(t) = T(t - 1.5 s)
    assert estimate_lag(t, T_hat, T) == pytest.approx(1.5, abs=0.01)
    assert estimate_lag(t, T, T_hat) == pytest.approx(-1.5, abs=0.01)


def test_lag_of_step_with_noise_and_gaps_through_error_statistics():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, 0.001)  # 1 kHz
    T = np.where(t >= 10.0, 550.0, 450.0)
    # thermocouple at 10 Hz (zero-order hold on the 1 kHz clock) with a NaN gap
    T = T[(np.floor(t * 10) / 10 * 1000).astype(int)]
    T[(t > 20.0) & (t < 21.0)] = np.nan
    T_hat = np.where(t >= 10.7, 540.0, 440.0) + rng.normal(0, 2.0, t.size)
    s = error_statistics(t, T_hat, T)
    assert s.lag_s == pytest.approx(0.7, abs=0.02)
    # e = -10 K except 10.0 <= t < 10.7 (700 samples), where e = 440 - 550 = -110 K
    # -> bias = -10 - 100·700 / n_used (the gap only removes e = -10 samples)
    assert s.n_missing == 999  # 20.001 .. 20.999 s
    assert s.bias_k == pytest.approx(-10.0 - 100.0 * 700 / s.n_used, abs=0.05)


def test_lag_capped_at_max_lag():
    t = np.arange(0.0, 40.0, 0.01)
    T = np.where(t >= 10.0, 1.0, 0.0)
    T_hat = np.where(t >= 18.0, 1.0, 0.0)  # 8 s behind, search only ±5 s
    assert estimate_lag(t, T_hat, T, max_lag_s=5.0) == pytest.approx(5.0)


# --- pooling ----------------------------------------------------------------------------


def _two_experiments() -> tuple[ErrorStats, ErrorStats]:
    a = error_statistics([0.0, 1.0], [110.0, 190.0], [100.0, 200.0], lag=False)
    b = error_statistics(np.arange(4.0), [120.0] * 4, [100.0] * 4, lag=False)
    return a, b


def test_campaign_pooled_vs_mean_of_experiments():
    a, b = _two_experiments()
    # A: e = [10, -10], e/T = [.1, -.05] -> RMSPE sqrt((.01 + .0025)/2) = 7.9057 %
    # B: e = [20]*4, e/T = .2 -> RMSPE 20 %
    assert a.rmspe_percent == pytest.approx(7.905694, rel=1e-6)
    assert b.rmspe_percent == pytest.approx(20.0)
    c = campaign_summary([a, b], labels=["A", "B"])
    pooled, mean = c["pooled"], c["mean_of_experiments"]
    # pooled: e = [10, -10, 20, 20, 20, 20]; sum of (e/T)² = .01 + .0025 + 4·.04 = .1725
    # RMSPE = sqrt(.1725/6) = sqrt(.02875) = 16.956 %; bias = (10 - 10 + 4·20)/6 = 80/6
    assert pooled["rmspe_percent"] == pytest.approx(16.955825, rel=1e-6)
    assert pooled["bias_k"] == pytest.approx(80 / 6)
    assert pooled["n_used"] == 6
    assert pooled["min_k"] == -10.0 and pooled["max_k"] == 20.0
    assert pooled["lag_s"] is None and "window_start_s" not in pooled
    # mean of experiments: RMSPE (7.9057 + 20)/2 = 13.9528; bias (0 + 20)/2 = 10
    assert mean["rmspe_percent"] == pytest.approx(13.952847, rel=1e-6)
    assert mean["bias_k"] == pytest.approx(10.0)
    assert mean["n_experiments"] == 2
    assert c["range_of_experiments"]["bias_k"] == {"min": 0.0, "max": 20.0}
    assert [e["label"] for e in c["experiments"]] == ["A", "B"]
    assert c["n_experiments"] == 2 and c["rmspe_kelvin"] is False


def test_pooling_refuses_mixed_kelvin():
    a, _ = _two_experiments()
    k = error_statistics([0.0, 1.0], [110.0, 190.0], [100.0, 200.0], kelvin=True, lag=False)
    with pytest.raises(ParameterError, match="rmspe_kelvin differs"):
        pooled_error_statistics([a, k])


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(2, 40),
              elements=st.floats(-50, 50, allow_nan=False)))
def test_property_rmse_identity_and_single_pool(err):
    t = np.arange(err.size, dtype=float)
    T = np.full(err.size, 400.0)
    s = error_statistics(t, T + err, T, lag=False)
    # population std: rmse² = bias² + std²
    assert s.rmse_k**2 == pytest.approx(s.bias_k**2 + s.std_k**2, rel=1e-9, abs=1e-9)
    # RMSPE with constant T = rmse / T · 100
    assert s.rmspe_percent == pytest.approx(s.rmse_k / 400.0 * 100, rel=1e-9, abs=1e-12)
    p = pooled_error_statistics([s])
    assert p.rmspe_percent == pytest.approx(s.rmspe_percent, rel=1e-12, abs=1e-12)
    assert p.p95_k == pytest.approx(s.p95_k, rel=1e-12, abs=1e-12)


# --- step response ----------------------------------------------------------------------

LEVELS = [(0.0, 800.0), (20.0, 1200.0), (40.0, 1600.0), (60.0, 1500.0)]


def _staircase(t: np.ndarray) -> np.ndarray:
    n = np.zeros_like(t)
    for start, value in LEVELS:
        n[t >= start] = value
    return n


def _first_order(t: np.ndarray, tau: float, dead: float, offset: float) -> np.ndarray:
    """Steady state 300 °C + 0.25 K·min·n + offset, reached with lag tau after dead time."""
    def ss(n: float) -> float:
        return 300.0 + 0.25 * n + offset

    y = np.full(t.size, ss(LEVELS[0][1]))
    for i, (start, value) in enumerate(LEVELS[1:], start=1):
        m = t >= start + dead
        prev = ss(LEVELS[i - 1][1])
        y[m] = ss(value) + (prev - ss(value)) * np.exp(-(t[m] - start - dead) / tau)
    return y


def _step_data(noise: float = 0.5):
    rng = np.random.default_rng(7)
    t = np.arange(8000) * 0.01  # 0 .. 79.99 s at 100 Hz
    n_set = _staircase(t) + rng.normal(0, 5.0, t.size)
    n_set[3000] += 300.0  # a one-sample spike at 30 s: not a step
    T = _first_order(t, tau=2.0, dead=0.0, offset=0.0)
    T[(t > 25.0) & (t < 25.5)] = np.nan  # thermocouple gap
    T_hat = _first_order(t, tau=0.5, dead=0.1, offset=-20.0) + rng.normal(0, noise, t.size)
    return t, n_set, T, T_hat


def test_detect_steps_on_noisy_staircase():
    t, n_set, _, _ = _step_data()
    steps = detect_steps(t, n_set)
    assert [s[0] for s in steps] == pytest.approx([20.0, 40.0, 60.0], abs=0.011)
    assert [round(s[1]) for s in steps] == [800, 1200, 1600]
    assert [round(s[2]) for s in steps] == [1200, 1600, 1500]
    # a window keeps only the steps inside it
    assert [round(s[0]) for s in detect_steps(t, n_set, window=(30.0, 79.99))] == [40, 60]
    # a step below min_step_rpm/2 is not one
    assert detect_steps(t, n_set, min_step_rpm=250.0)[-1][0] == pytest.approx(40.0, abs=0.011)


def test_step_response_steady_state_settling_and_delay():
    t, n_set, T, T_hat = _step_data()
    steps = step_response(t, n_set, T, T_hat)
    assert len(steps) == 3
    s1, s2, s3 = steps
    # steady states: 300 + 0.25·n (T), 20 K less for T̂; last 3 s before the next step
    assert s1.T_before_c == pytest.approx(500.0, abs=0.01)
    # T after step 1 on 37..40 s: 600 - 100·e^(-(t-20)/2); mean of the residual
    # = 100·(2/3)·(e^-8.5 - e^-10) = 66.67·(2.035e-4 - 0.454e-4) = 0.0105 K
    assert s1.T_after_c == pytest.approx(600.0 - 0.0105, abs=1e-3)
    assert s1.T_hat_after_c == pytest.approx(580.0, abs=0.1)
    assert s1.steady_error_k == pytest.approx(-20.0, abs=0.1)
    assert (s1.steady_start_s, s1.steady_end_s) == pytest.approx((37.0, 40.0), abs=0.011)
    assert s1.delta_n_rpm == pytest.approx(400.0, abs=2)
    # band: max(5 % of 100 K, 3 K) = 5 K -> t_settle = tau·ln(1/0.05) = tau·ln 20
    # T: 2·ln 20 = 5.991 s; T̂: 0.1 s dead time + 0.5·ln 20 = 1.598 s
    assert s1.settle_band_T_k == pytest.approx(5.0, abs=0.01)
    assert s1.settling_time_T_s == pytest.approx(2.0 * math.log(20), abs=0.02)
    # (T̂ carries 0.5 K noise: "last sample outside the band" errs late, by ~0.03 s here)
    assert s1.settling_time_T_hat_s == pytest.approx(0.1 + 0.5 * math.log(20), abs=0.05)
    # delay to 10 % of the change: tau·ln(1/0.9) (+ dead time)
    # T: 2·0.10536 = 0.211 s; T̂: 0.1 + 0.5·0.10536 = 0.153 s
    assert s1.delay_T_s == pytest.approx(2.0 * math.log(1 / 0.9), abs=0.02)
    assert s1.delay_T_hat_s == pytest.approx(0.1 + 0.5 * math.log(1 / 0.9), abs=0.03)
    assert s2.settling_time_T_s == pytest.approx(2.0 * math.log(20), abs=0.02)
    # last step 1600 -> 1500: change 25 K, 5 % = 1.25 K < 3 K -> band 3 K
    # t_settle = tau·ln(25/3): T 4.2405 s, T̂ 0.1 + 0.5·ln(25/3) = 1.160 s
    assert s3.settle_band_T_k == 3.0
    assert s3.settling_time_T_s == pytest.approx(2.0 * math.log(25 / 3), abs=0.02)
    assert s3.settling_time_T_hat_s == pytest.approx(0.1 + 0.5 * math.log(25 / 3), abs=0.05)
    assert s3.steady_end_s == pytest.approx(79.99)
    assert s3.as_dict()["delta_n_rpm"] == pytest.approx(-100.0, abs=2)


def test_step_response_never_settling_is_nan():
    t = np.arange(4000) * 0.01
    n_set = np.where(t >= 10.0, 1000.0, 800.0)
    T = np.where(t >= 10.0, 500.0 + 10.0 * (t - 10.0), 500.0)  # keeps rising
    (s,) = step_response(t, n_set, T, T)
    assert math.isnan(s.settling_time_T_s)


# --- control performance --------------------------------------------------------------


def _closed_loop():
    t = np.arange(6301) * 0.01  # 0 .. 63 s at 100 Hz
    active = t >= 3.0
    # n_set: 1000 until 3 s, down to n_min = 400 at 5 s, held until 6 s, up to 650 at 8 s,
    # then 670 + 20·cos(π(t - 13)) (period 2 s; 650 at 8 s)
    n_set = np.interp(t, [0, 3, 5, 6, 8], [1000, 1000, 400, 400, 650])
    late = t >= 8.0
    n_set[late] = 670 + 20 * np.cos(np.pi * (t[late] - 13.0))
    osc = np.cos(np.pi * (t - 13.0))
    T = np.where(t < 13.0, 480.0, 508.0 + 2.0 * osc)
    T[(t > 5.9) & (t < 6.1)] = 560.0  # a transient spike, before settling: ignored
    T[(t >= 20.0) & (t < 21.0)] = np.nan  # thermocouple gap, 100 samples
    T_hat = np.where(t < 13.0, 520.0, 531.0 + 1.0 * osc)  # T̂ + T_corr = 500 + cos
    return t, T, T_hat, active, n_set


def test_control_performance_synthetic_loop():
    t, T, T_hat, active, n_set = _closed_loop()
    c = control_performance(t, T, T_hat, 500.0, active, n_set, n_min_rpm=400.0,
                            n_max_rpm=3000.0, T_corr_k=-31.0, settle_s=10.0)
    assert c.t_on_s == 3.0
    assert (c.settled_start_s, c.settled_end_s) == pytest.approx((13.0, 63.0))
    # settled samples 13.00 .. 63.00: 5001; T has a 100-sample gap -> 4901
    assert (c.n_used_T, c.n_used_controlled) == (4901, 5001)
    # T - T_set = 8 + 2·cos: mean ≈ 8, max |·| = 10, rms ≈ sqrt(64 + 2²/2) = sqrt(66)
    assert c.deviation_T_mean_k == pytest.approx(8.0, abs=2e-3)
    assert c.deviation_T_max_abs_k == pytest.approx(10.0)
    assert c.deviation_T_rms_k == pytest.approx(math.sqrt(66.0), abs=2e-3)
    # (T̂ + T_corr) - T_set = (531 - 31) - 500 + cos = cos: mean ≈ 0, max 1
    assert c.deviation_controlled_mean_k == pytest.approx(0.0, abs=1e-3)
    assert c.deviation_controlled_max_abs_k == pytest.approx(1.0)
    # steady n_set: median of 670 + 20 cos over 25 full periods = 670
    assert c.n_set_steady_rpm == pytest.approx(670.0, abs=0.05)
    # transient 3..13 s: min 400 -> undershoot 670 - 400 = 270, limited by n_min
    assert c.n_set_min_transient_rpm == pytest.approx(400.0)
    assert c.n_set_undershoot_rpm == pytest.approx(270.0, abs=0.05)
    assert c.undershoot_at_n_min is True
    # at n_min (≤ 401): ramp down 300/s reaches 401 at 4.9967 s, ramp up 125/s leaves it
    # at 6.008 s -> samples 5.00 .. 6.00 = 101 samples · 10 ms = 1.01 s
    assert c.time_at_n_min_s == pytest.approx(1.01, abs=1e-9)
    assert c.time_at_n_max_s == 0.0
    assert c.saturation_time_s == pytest.approx(1.01, abs=1e-9)
    # oscillation: half (p99 - p1) of 20·cos -> 20·cos(0.01·π) = 19.990
    assert c.n_set_oscillation_rpm == pytest.approx(20 * math.cos(0.01 * math.pi), abs=0.02)
    assert c.T_corr_applied is True and c.T_corr_k == -31.0
    assert c.as_dict()["n_set_undershoot_rpm"] == pytest.approx(270.0, abs=0.05)


def test_control_performance_never_active():
    t, T, T_hat, _, n_set = _closed_loop()
    with pytest.raises(InputError, match="never active"):
        control_performance(t, T, T_hat, 500.0, np.zeros(t.size), n_set, n_min_rpm=400.0,
                            n_max_rpm=3000.0, T_corr_k=0.0)


def test_control_performance_too_short_warns():
    t, T, T_hat, active, n_set = _closed_loop()
    with pytest.warns(FswlogWarning, match="no active sample"):
        c = control_performance(t, T, T_hat, 500.0, active, n_set, n_min_rpm=400.0,
                                n_max_rpm=3000.0, T_corr_k=0.0, settle_s=100.0)
    assert math.isnan(c.deviation_T_mean_k) and c.T_corr_applied is False
