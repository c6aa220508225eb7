"""Tests of fswlog.phases on a synthetic weld, one test per method, with noise.

The synthetic weld, at 1 kHz for 100 s:

- plunge: axial force ramps linearly 0 -> 8300 N from 2 s to 10 s;
- dwell: force 8300 N, tool standing, 10 s to 15 s;
- weld: welding speed 400 mm/min from 15 s to 85 s;
- retract: force ramps 8300 N -> 0 from 85 s to 88 s; idle to 100 s.

With the default thresholds the expected boundaries follow by hand:

- contact (force ≥ 0.1·8300 N): 2 + 0.1·8 = 2.8 s up to 88 - 0.1·3 = 87.7 s;
- plateau on (≥ 0.9·8300 N) at 2 + 0.9·8 = 9.2 s; off (< 0.8·8300 N) at 85 + 0.2·3 = 85.6 s;
- moving (v ≥ 0.5·400 mm/min): 15 s to 85 s (v is a step).
"""

from __future__ import annotations

import numpy as np
import pytest

from fswlog.errors import FswlogWarning, InputError, ParameterError
from fswlog.phases import METHODS, Phases, PhaseSettings, detect_phases

RNG = np.random.default_rng(11)
T = np.arange(100_000) * 0.001
MOVING = (T >= 15.0) & (T < 85.0)
FORCE = np.interp(T, [0, 2, 10, 85, 88, 100], [0, 0, 8300, 8300, 0, 0]) \
    + RNG.normal(0, 100.0, T.size)
FORCE[(T > 30.0) & (T < 31.0)] = np.nan  # a gap in the force log
SPEED = np.where(MOVING, 400.0, 0.0) + RNG.normal(0, 10.0, T.size)
POSITION = np.cumsum(np.where(MOVING, 400.0, 0.0)) * 0.001 / 60.0 \
    + RNG.normal(0, 0.05, T.size)  # 70 s · 400/60 mm/s = 466.7 mm of path
SPINDLE = np.where((T >= 1.0) & (T < 90.0), 800.0, 0.0) + RNG.normal(0, 5.0, T.size)

TOL = 0.06  # one 0.05 s bin plus rounding


def approx(iv, tol=TOL):
    return pytest.approx(iv, abs=tol)


def test_welding_speed_method():
    p = detect_phases(T, welding_speed_mm_min=SPEED, axial_force_n=FORCE,
                      spindle_speed_rpm=SPINDLE, tool_position_mm=POSITION,
                      weld_start_s=1.0, weld_end_s=2.0)  # the welding speed wins
    assert p.method == "welding_speed"
    assert p.weld == approx((15.0, 85.0))
    assert p.plunge == approx((2.8, 9.2))  # contact start -> plateau reached
    assert p.dwell == approx((9.2, 15.0))  # plateau, v ~ 0, until the weld
    assert p.retract == approx((85.0, 87.7))  # weld end -> contact end


def test_welding_speed_without_force_has_no_plunge():
    p = detect_phases(T, welding_speed_mm_min=SPEED)
    assert p.method == "welding_speed"
    assert p.weld == approx((15.0, 85.0))
    assert (p.plunge, p.dwell, p.retract) == (None, None, None)


def test_tool_position_method():
    p = detect_phases(T, tool_position_mm=POSITION, axial_force_n=FORCE)
    assert p.method == "tool_position"
    # speed from the slope over ±0.25 s: on at 0.5·400 when the centre is at 15.0 s; off
    # at 0.25·400, i.e. when a quarter of the 0.5 s baseline still moves: 85.125 s
    assert p.weld == approx((15.0, 85.125))
    assert p.plunge == approx((2.8, 9.2))
    assert p.retract == approx((85.125, 87.7))


def test_standing_welding_speed_falls_through_to_position():
    # v logged but the tool never moves (noise only): not a motion signal
    p = detect_phases(T, welding_speed_mm_min=RNG.normal(0, 2.0, T.size),
                      tool_position_mm=POSITION)
    assert p.method == "tool_position"


def test_force_speed_method():
    p = detect_phases(T, axial_force_n=FORCE, spindle_speed_rpm=SPINDLE)
    assert p.method == "force_speed"
    # plateau 9.2 .. 85.6 s; weld from settle_s = 5 s after the plateau is reached
    assert p.plunge == approx((2.8, 9.2))
    assert p.dwell == approx((9.2, 14.2))
    assert p.weld == approx((14.2, 85.6))
    assert p.retract == approx((85.6, 87.7))
    q = detect_phases(T, axial_force_n=FORCE, settings=PhaseSettings(settle_s=2.0))
    assert q.weld == approx((11.2, 85.6))


def test_force_speed_needs_the_spindle_turning():
    # the spindle stops at 50 s: contact and plateau end there
    spindle = np.where((T >= 1.0) & (T < 50.0), 800.0, 0.0)
    p = detect_phases(T, axial_force_n=FORCE, spindle_speed_rpm=spindle)
    assert p.weld == approx((14.2, 50.0))


def test_short_plateau_warns():
    # plateau 10..20 s, ramp down to 0 at 23 s: at plateau 9.2 .. 20 + 0.2·3 = 20.6 s,
    # 11.4 s, shorter than settle_s = 15 s -> weld = the whole plateau
    force = np.interp(T, [0, 2, 10, 20, 23, 100], [0, 0, 8300, 8300, 0, 0])
    with pytest.warns(FswlogWarning, match="not longer than the assumed dwell"):
        p = detect_phases(T, axial_force_n=force, settings=PhaseSettings(settle_s=15.0))
    assert p.dwell is None and p.weld == approx((9.2, 20.6))


def test_experiment_fallback():
    p = detect_phases(T, weld_start_s=12.0, weld_end_s=80.0)
    assert (p.method, p.weld, p.plunge, p.dwell, p.retract) == (
        "experiment", (12.0, 80.0), None, None, None)
    # a missing end is the log's end; a force below min_force_n is no weld signal
    q = detect_phases(T, weld_start_s=12.0, axial_force_n=RNG.normal(0, 10, T.size))
    assert (q.method, q.weld) == ("experiment", (12.0, 99.999))
    with pytest.raises(ParameterError, match="empty"):
        detect_phases(T, weld_start_s=50.0, weld_end_s=40.0)


def test_whole_log_fallback():
    p = detect_phases(T, welding_speed_mm_min=np.full(T.size, np.nan))
    assert p.method == "whole_log"
    assert p.weld == (0.0, 99.999)
    assert p.describe() == "weld 0.00–100.00 s whole log (no phase signal)"


def test_describe_and_as_dict():
    p = Phases((2.8, 9.2), (9.2, 15.0), (15.0, 85.0), None, "welding_speed")
    assert p.describe() == ("weld 15.00–85.00 s by welding speed; plunge 2.80–9.20 s; "
                            "dwell 9.20–15.00 s")
    d = p.as_dict()
    assert d["weld_start_s"] == 15.0 and d["retract_end_s"] is None
    assert d["method"] == "welding_speed"
    assert set(METHODS) == {"welding_speed", "tool_position", "force_speed", "experiment",
                            "whole_log"}


def test_ten_hz_log_and_bad_time():
    # a 10 Hz log: bins grow to the sample period
    t = np.arange(1000) * 0.1
    v = np.where((t >= 20.0) & (t < 70.0), 200.0, 0.0)
    assert detect_phases(t, welding_speed_mm_min=v).weld == approx((20.0, 70.0), 0.11)
    with pytest.raises(InputError, match="not finite at sample 1"):
        detect_phases([0.0, np.nan, 2.0])


@pytest.mark.parametrize("bad", [dict(speed_on_fraction=0.2), dict(contact_fraction=0.85),
                                 dict(resolution_s=0.0), dict(settle_s=-1.0)])
def test_settings_are_checked_when_made(bad):
    with pytest.raises(ParameterError, match="need|must be"):
        PhaseSettings(**bad)
