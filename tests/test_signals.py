"""fswlog.signals: the canonical data model."""

from __future__ import annotations

from fswlog.signals import (
    CONTROLLER_OUTPUTS,
    LOG_BY_NAME,
    LOG_SIGNALS,
    MAGNITUDE_SIGNALS,
    REPLAY_BY_NAME,
    REPLAY_SIGNALS,
    TWIN_REQUIRED,
    is_canonical,
)
from fswlog.units import CANONICAL_UNITS


def test_time_first_and_field_numbers_in_order():
    for table in (LOG_SIGNALS, REPLAY_SIGNALS):
        assert table[0].name == "time_s"
        assert [s.field_number for s in table] == list(range(1, len(table) + 1))


def test_one_unit_per_quantity_among_log_signals():
    for s in LOG_SIGNALS:
        assert CANONICAL_UNITS[s.quantity] == s.unit, s.name


def test_named_sets_refer_to_known_signals():
    assert set(TWIN_REQUIRED) <= set(LOG_BY_NAME)
    assert MAGNITUDE_SIGNALS <= set(LOG_BY_NAME)
    assert set(CONTROLLER_OUTPUTS) <= set(REPLAY_BY_NAME)
    assert is_canonical("axial_force_n") and not is_canonical("temperature_hat_replay_c")
