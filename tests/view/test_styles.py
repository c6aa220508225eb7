"""fswlog.view.styles: every entity has a style in a panel of the layout."""

from __future__ import annotations

from fswlog import view
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS, Signal
from fswlog.view.styles import STYLES, style_of


def test_every_style_is_in_a_panel_and_every_signal_has_one():
    assert {s.panel for s in STYLES.values()} <= set(view.PANEL_BY_KEY)
    for s in (*LOG_SIGNALS[1:], *REPLAY_SIGNALS[1:], view.TEMPERATURE_ERROR):
        assert (s.group, s.label) in STYLES, s.name
    assert style_of(view.TEMPERATURE_ERROR).kind == "points"
    assert style_of(REPLAY_SIGNALS[1]).name == "T̂ (replay)"


def test_a_signal_without_a_style_is_a_grey_line():
    extra = Signal("torque_extra_nm", "N·m", "torque", "torque", "extra", 0, "a test signal")
    st = style_of(extra)
    assert (st.panel, st.name, st.colour, st.kind) == ("torque_terms", "torque_extra_nm",
                                                       (127, 127, 127), "line")
    flag = Signal("flag_x", "1", "flag", "soft_sensor", "x", 0, "a test flag")
    assert style_of(flag).panel == "flags"
