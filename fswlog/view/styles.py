"""The layout's panels and how each entity is drawn in them: one table for all signals.

The blueprint (:mod:`fswlog.view.layout`) places the panels; the preparation
(:mod:`fswlog.view.preparation`) gives each series its panel, legend name and colour here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..signals import Signal

#: An RGB colour, 0–255 per channel.
Colour = tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class Panel:
    """One time-series view of the layout.

    Attributes
    ----------
    key
        The panel's name in :data:`STYLES`.
    title
        The view's display name (units in brackets).
    place
        The column or tab it goes in: ``main`` (the paper's figures), ``internals`` or
        ``motion``.
    y
        Y-range rule: ``data`` (the data's range), ``error`` (symmetric about zero),
        ``flag`` (0–1).
    """

    key: str
    title: str
    place: Literal["main", "internals", "motion"]
    y: Literal["data", "error", "flag"]


#: The views, in layout order. The main column mirrors the paper's Figs. 4–6.
PANELS: tuple[Panel, ...] = (
    Panel("temperature", "Temperature T, T̂ [°C]", "main", "data"),
    Panel("error", "Error T̂ − T [K]", "main", "error"),
    Panel("speed", "Spindle speed n, n_set [1/min]", "main", "data"),
    Panel("torque", "Spindle torque: measured vs model [N·m]", "main", "data"),
    Panel("force", "Axial force F_z [N]", "main", "data"),
    Panel("flags", "Soft-sensor and controller flags [0/1]", "internals", "flag"),
    Panel("torque_terms", "Torque terms M_a, M_I and observer error e [N·m]", "internals",
          "data"),
    Panel("sensitivity", "Sensitivity |∂M_p/∂T| [N·m/K]", "internals", "data"),
    Panel("controller", "L1 controller σ̂, u [1/min]", "internals", "data"),
    Panel("welding_speed", "Welding speed v [mm/min]", "motion", "data"),
    Panel("tool_position", "Tool position [mm]", "motion", "data"),
)
PANEL_BY_KEY: dict[str, Panel] = {p.key: p for p in PANELS}


@dataclass(frozen=True, slots=True)
class SeriesStyle:
    """How one entity is drawn.

    Attributes
    ----------
    panel
        Key of the :class:`Panel` it is shown in.
    name
        Legend name.
    colour
        Line or point colour.
    kind
        ``line`` (``rr.SeriesLines``) or ``points`` (``rr.SeriesPoints``).
    step
        Draw the line as a staircase (commands and flags change at a step).
    visible
        Shown when the recording opens (else hidden until switched on in the legend).
    """

    panel: str
    name: str
    colour: Colour
    kind: Literal["line", "points"] = "line"
    step: bool = False
    visible: bool = True


_GREY: Colour = (127, 127, 127)

#: (group, label) of an entity → its style.
STYLES: dict[tuple[str, str], SeriesStyle] = {
    ("temperature", "measured"): SeriesStyle("temperature", "T (thermocouple)", (214, 39, 40)),
    ("temperature", "twin"): SeriesStyle("temperature", "T̂ (replay)", (31, 119, 180)),
    ("temperature", "online_twin"): SeriesStyle("temperature", "T̂ (online, logged)",
                                                (23, 190, 207)),
    ("temperature", "set"): SeriesStyle("temperature", "T_set", (40, 40, 40), step=True),
    ("temperature", "error"): SeriesStyle("error", "T̂ − T", (148, 103, 189), kind="points"),
    ("speed", "actual"): SeriesStyle("speed", "n (measured)", (44, 160, 44)),
    ("speed", "set"): SeriesStyle("speed", "n_set (logged)", (40, 40, 40), step=True),
    ("speed", "replay_set"): SeriesStyle("speed", "n_set (replay)", (255, 127, 14), step=True),
    ("torque", "measured"): SeriesStyle("torque", "M_s (measured)", _GREY),
    ("torque", "model"): SeriesStyle("torque", "M̂_s (model)", (31, 119, 180)),
    ("torque", "process_model"): SeriesStyle("torque", "M_p (process model)", (140, 86, 75)),
    ("torque", "acceleration"): SeriesStyle("torque_terms", "M_a (acceleration)",
                                            (227, 119, 194)),
    ("torque", "idle"): SeriesStyle("torque_terms", "M_I (idle)", (188, 189, 34)),
    ("torque", "error"): SeriesStyle("torque_terms", "e = M̂_s − M_s", (148, 103, 189)),
    ("force", "actual"): SeriesStyle("force", "F_z (measured)", (31, 119, 180)),
    ("force", "set"): SeriesStyle("force", "F_z,set", (40, 40, 40), step=True),
    ("soft_sensor", "sensitivity"): SeriesStyle("sensitivity", "|∂M_p/∂T|", (140, 86, 75)),
    ("soft_sensor", "ill_conditioned"): SeriesStyle("flags", "ill-conditioned", (214, 39, 40),
                                                    step=True),
    ("soft_sensor", "saturated"): SeriesStyle("flags", "observer saturated", (255, 127, 14),
                                              step=True),
    ("soft_sensor", "input_held"): SeriesStyle("flags", "input held", _GREY, step=True),
    ("soft_sensor", "step_skipped"): SeriesStyle("flags", "step skipped", (188, 189, 34),
                                                 step=True),
    ("controller", "active"): SeriesStyle("flags", "controller on (logged)", (44, 160, 44),
                                          step=True),
    ("controller", "active_replay"): SeriesStyle("flags", "controller on (replay)",
                                                 (31, 119, 180), step=True),
    ("controller", "sigma_hat"): SeriesStyle("controller", "σ̂ (L1 estimate)",
                                             (148, 103, 189)),
    ("controller", "filter_output"): SeriesStyle("controller", "u (filter output)",
                                                 (255, 127, 14)),
    ("controller", "predictor"): SeriesStyle("temperature", "ŷ (L1 predictor)", (188, 189, 34),
                                             visible=False),
    ("motion", "welding_speed"): SeriesStyle("welding_speed", "v", (31, 119, 180)),
    ("motion", "tool_position"): SeriesStyle("tool_position", "x", (31, 119, 180)),
}

#: Colours of the ``--compare`` replays, in order.
VARIANT_COLOURS: tuple[Colour, ...] = (
    (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)


def style_of(signal: Signal) -> SeriesStyle:
    """The style of *signal*'s entity; a grey line named after the signal for one not in
    :data:`STYLES` (a torque term in ``torque_terms``, anything else in ``flags``)."""
    found = STYLES.get((signal.group, signal.label))
    if found is not None:
        return found
    return SeriesStyle("torque_terms" if signal.group == "torque" else "flags", signal.name,
                       _GREY)
