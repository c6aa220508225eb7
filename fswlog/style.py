"""The one figure style of fswlog: sizes, print resolution, colours and line styles, the
paper's symbols and unit-labelled axes.

Every figure (:mod:`fswlog.plots`, and through it ``fswlog report --plot`` and
``fswlog sweep``) is drawn inside :func:`rc_context` and saved by :func:`save`, so they
share one look:

- **Sizes**: :data:`FULL_WIDTH_IN` (a full text width) and :data:`HALF_WIDTH_IN` (one
  column); fonts 8 pt, so the text stays readable when the figure is printed at that size.
- **Resolution**: PNGs at :data:`PRINT_DPI` = 300 dpi at the figure's physical size (a
  full-width figure is 2100 px wide); SVG and PDF are vector graphics with the fonts
  embedded (``pdf.fonttype`` 42, TrueType; SVG text as paths).
- **Colours**: the Okabe–Ito palette (distinguishable for the common colour-vision
  deficiencies), and every line role also has its own line style and width, so the
  lines stay distinguishable when printed in grey.
- **Symbols**: the paper's T, T̂, T_set, T_corr, n, n_set as mathtext (:data:`SYMBOLS`);
  axis labels are ``quantity symbol [unit]`` (:func:`axis_label`).
- **Determinism**: no creation date or software version in the files; the same figure
  gives the same bytes.

References
----------
M. Okabe, K. Ito, "Color Universal Design (CUD): how to make figures and presentations
that are friendly to colorblind people", J*Fly, 2008.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import FswlogError, ParameterError
from .outputs import atomic_path

#: Full text width of a journal page. [in]
FULL_WIDTH_IN = 7.0
#: One column of a two-column page. [in]
HALF_WIDTH_IN = 3.4
#: Resolution of the PNGs at the figure's physical size. [dpi]
PRINT_DPI = 300
#: Figure file formats, in the order they are written.
FORMATS = ("png", "svg", "pdf")
#: Base font size. [pt]
FONT_SIZE_PT = 8.0

#: The Okabe–Ito palette.
PALETTE = {
    "black": "#000000", "orange": "#E69F00", "sky_blue": "#56B4E9",
    "bluish_green": "#009E73", "yellow": "#F0E442", "blue": "#0072B2",
    "vermillion": "#D55E00", "reddish_purple": "#CC79A7",
}


@dataclass(frozen=True, slots=True)
class LineStyle:
    """How one line role is drawn: colour, dash pattern, width [pt], marker, z-order."""

    color: str
    linestyle: str | tuple[float, tuple[float, ...]] = "-"
    linewidth: float = 1.0
    marker: str = ""
    markersize: float = 0.0
    zorder: float = 2.0

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``Axes.plot``."""
        return {"color": self.color, "linestyle": self.linestyle,
                "linewidth": self.linewidth, "marker": self.marker or "None",
                "markersize": self.markersize, "zorder": self.zorder}


#: Line roles of the figures. Each differs from the others in colour *and* in dash
#: pattern or width, so none depends on colour alone.
LINES: dict[str, LineStyle] = {
    # measured temperature: the reference, solid black, drawn over the estimate
    "T": LineStyle(PALETTE["black"], "-", 1.1, zorder=5.0),
    # soft-sensor estimate: blue, thin (a noisy estimate would fill in dashes)
    "T_hat": LineStyle(PALETTE["blue"], "-", 0.7, zorder=4.0),
    # controlled signal T̂ + T_corr: sky blue, dash-dot
    "T_controlled": LineStyle(PALETTE["sky_blue"], (0, (4.0, 1.2, 1.0, 1.2)), 0.9,
                              zorder=4.2),
    # set point: vermillion, dotted
    "T_set": LineStyle(PALETTE["vermillion"], (0, (1.0, 1.2)), 1.4, zorder=5.5),
    # edges of the deviation band around the set point: vermillion, thin dashes
    "band": LineStyle(PALETTE["vermillion"], (0, (3.0, 2.0)), 0.6, zorder=5.4),
    # error T̂ − T: bluish green, thin solid with dots
    "error": LineStyle(PALETTE["bluish_green"], "-", 0.6, ".", 1.5),
    # commanded spindle speed: a wide orange line (steps) ...
    "n_set": LineStyle(PALETTE["orange"], "-", 2.0, zorder=3.0),
    # ... with the measured speed as a thin black line over it, so both stay visible
    "n": LineStyle(PALETTE["black"], "-", 0.6, zorder=4.0),
    # markers: controller switch-on, n_set steps, window bounds, bounds like the 8 % line
    "switch_on": LineStyle(PALETTE["reddish_purple"], (0, (6.0, 2.0)), 1.2, zorder=2.5),
    "step": LineStyle("0.45", "-", 0.5, zorder=1.5),
    "window": LineStyle(PALETTE["black"], (0, (1.0, 2.0)), 0.9, zorder=1.5),
    "bound": LineStyle(PALETTE["vermillion"], (0, (5.0, 2.0)), 1.0, zorder=3.0),
    "mean": LineStyle(PALETTE["black"], (0, (3.0, 1.5)), 0.9, zorder=3.0),
}

#: Shaded spans (face colour, alpha, hatch): light enough to keep the lines readable,
#: and different in lightness or hatch so they stay apart in grey print.
SPANS: dict[str, tuple[str, float, str]] = {
    "plunge": ("0.55", 0.25, ""),
    "dwell": ("0.75", 0.25, ""),
    "weld": (PALETTE["sky_blue"], 0.14, ""),
    "retract": ("0.55", 0.25, ""),
    "evaluation": (PALETTE["bluish_green"], 0.12, ""),
    "steady": (PALETTE["blue"], 0.16, ""),
    "saturation": (PALETTE["vermillion"], 0.22, "////"),
    "band": (PALETTE["vermillion"], 0.14, ""),
}

#: Bars of the campaign figure (RMSPE; mean error above / below zero).
BARS = {"rmspe": PALETTE["blue"], "positive": PALETTE["vermillion"],
        "negative": PALETTE["sky_blue"]}
#: Colour map of heat maps: perceptually uniform, monotonic in lightness (grey-safe)
#: and colour-blind safe.
COLORMAP = "cividis"

#: The paper's symbols as mathtext.
SYMBOLS = {
    "T": r"$T$", "T_hat": r"$\hat{T}$", "T_set": r"$T_\mathrm{set}$",
    "T_corr": r"$T_\mathrm{corr}$", "n": r"$n$", "n_set": r"$n_\mathrm{set}$",
    "error": r"$\hat{T} - T$", "v": r"$v$", "F_z": r"$F_z$", "t": r"$t$",
}

#: matplotlib settings of every fswlog figure.
RC: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": FONT_SIZE_PT,
    "axes.titlesize": FONT_SIZE_PT,
    "axes.labelsize": FONT_SIZE_PT,
    "xtick.labelsize": FONT_SIZE_PT - 1,
    "ytick.labelsize": FONT_SIZE_PT - 1,
    "legend.fontsize": FONT_SIZE_PT - 1,
    "legend.framealpha": 0.9,
    "figure.titlesize": FONT_SIZE_PT + 1,
    "mathtext.fontset": "dejavusans",
    "axes.linewidth": 0.6,
    "grid.linewidth": 0.3,
    "grid.alpha": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "lines.linewidth": 1.0,
    "hatch.linewidth": 0.5,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "svg.fonttype": "path",
    "svg.hashsalt": "fswlog",
    "savefig.dpi": PRINT_DPI,
}

#: File metadata per format: no dates or versions, so the bytes are reproducible.
_METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None},
}


def axis_label(quantity: str, unit: str, symbol: str | None = None) -> str:
    """``quantity symbol [unit]``, e.g. ``axis_label("temperature", "°C", "T")`` →
    ``temperature $T$ [°C]``; *symbol* is a key of :data:`SYMBOLS` or mathtext."""
    sym = "" if symbol is None else " " + SYMBOLS.get(symbol, symbol)
    return f"{quantity}{sym} [{unit}]"


def parse_formats(text: str | Sequence[str]) -> tuple[str, ...]:
    """Figure formats from ``"png,svg,pdf"`` (or a sequence), deduplicated in
    :data:`FORMATS` order.

    Raises
    ------
    ParameterError
        An unknown or no format.
    """
    items = text.split(",") if isinstance(text, str) else list(text)
    names = {s.strip().lower().lstrip(".") for s in items if s.strip()}
    bad = sorted(names - set(FORMATS))
    if bad or not names:
        raise ParameterError(f"unknown figure format {', '.join(bad) or '(none)'}; "
                             f"expected one or more of {','.join(FORMATS)}")
    return tuple(f for f in FORMATS if f in names)


def require_matplotlib() -> tuple[Any, Any]:
    """matplotlib's ``Figure`` and the Agg canvas class.

    Raises
    ------
    FswlogError
        If matplotlib is not installed, with the command that installs it.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise FswlogError("figures need matplotlib, which is not installed: "
                          "pip install 'fswlog[plot]'") from err
    return Figure, FigureCanvasAgg


@contextlib.contextmanager
def rc_context() -> Iterator[None]:
    """:data:`RC` in force for the figures drawn and saved inside (matplotlib's global
    settings are restored afterwards)."""
    import matplotlib

    with matplotlib.rc_context():
        params: Any = matplotlib.rcParams  # typed by key; RC's keys are checked at runtime
        params.update(RC)
        yield


def figure(width_in: float = FULL_WIDTH_IN, height_in: float = 5.0) -> Any:
    """A new matplotlib ``Figure`` of *width_in* × *height_in* [in] on the Agg canvas
    (no pyplot, no global backend switch), constrained layout; draw it inside
    :func:`rc_context`."""
    Figure, Canvas = require_matplotlib()
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    Canvas(fig)
    return fig


def save(fig: Any, base: str | os.PathLike[str], formats: Sequence[str] = ("png",)
         ) -> list[str]:
    """Write *fig* as ``<base>.<format>`` for each of *formats* with :data:`RC` in force,
    atomically (files of the same name are overwritten); PNGs at :data:`PRINT_DPI`.
    Returns the written paths.

    Raises
    ------
    ParameterError
        An unknown format.
    """
    written = []
    with rc_context():
        for fmt in parse_formats(formats):
            path = f"{os.fspath(base)}.{fmt}"
            with atomic_path(path, force=True, what=" the figure") as tmp, \
                    open(tmp, "xb") as f:
                fig.savefig(f, format=fmt, dpi=PRINT_DPI, metadata=_METADATA[fmt])
            written.append(path)
    return written


__all__ = ["FULL_WIDTH_IN", "HALF_WIDTH_IN", "PRINT_DPI", "FORMATS", "FONT_SIZE_PT",
           "PALETTE", "LineStyle", "LINES", "SPANS", "BARS", "COLORMAP", "SYMBOLS", "RC",
           "axis_label", "parse_formats", "require_matplotlib", "rc_context", "figure",
           "save"]
