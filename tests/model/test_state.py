"""The replay state record (fswlog.model.state)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fswlog.model.state import ReplayState, Slot, index_enum


def test_slots_follow_the_fields_after_step():
    names = [f.name for f in dataclasses.fields(ReplayState)][1:]
    assert [s.name for s in Slot] == names
    assert [int(s) for s in Slot] == list(range(len(names)))


def test_array_round_trip_keeps_every_bit_and_the_flag_type():
    s = dataclasses.replace(ReplayState.start(25.0), step=7, n_f_rpm=1000.5,
                            l1_active_prev=True, l1_s1=-0.0, n_set_hold_rpm=math.inf)
    arr = s.to_array()
    assert arr.dtype == np.float64 and arr.shape == (len(Slot),)
    assert arr[Slot.l1_active_prev] == 1.0 and arr[Slot.n_f_rpm] == 1000.5
    back = ReplayState.from_array(7, arr)
    assert back.bits() == s.bits() and back.l1_active_prev is True
    assert ReplayState.from_array(7, s.to_list()).bits() == s.bits()


def test_start_and_seen_flags():
    s = ReplayState.start(30.0)
    assert (s.step, s.x_c, s.T_hat_c) == (0, 30.0, 30.0)
    assert not (s.started or s.M_s_seen or s.n_seen or s.F_z_seen or s.l1_active_prev)


def test_index_enum_numbers_from_zero():
    e = index_enum("E", ("a", "b"), __name__)
    assert (e.a, e.b) == (0, 1) and e.b.name == "b"
