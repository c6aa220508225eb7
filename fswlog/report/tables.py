"""A report run as rows, as the JSON document and as text: ``table`` (aligned, names and
units, fitted to a terminal width), ``csv``, ``json``, ``markdown``. Formatting only:
every number comes from the :class:`~fswlog.report.FileReport` records.

Numbers are rounded to what they mean (:func:`round_value`: times to the sample
period, temperatures to 0.1 K, RMSPE to 0.01 %, …) in every text format, so the table,
markdown, CSV and JSON show the same numbers; ``precision="full"`` keeps every digit.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
import textwrap
import unicodedata
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import __version__, stats
from .. import params as params_mod
from ..errors import ParameterError
from .records import FORMATS, CampaignReport, FileReport

#: ``precision`` of the text formats: rounded to what the numbers mean, or every digit.
PRECISIONS = ("rounded", "full")
#: ``columns`` of the table and markdown: a compact set (widened to fit the terminal)
#: or every column (wrapped into blocks that fit).
COLUMN_SETS = ("compact", "all")

# --- rounding ---------------------------------------------------------------------------

#: Decimals per unit suffix of a key (first match wins); ``None``: the sample period's.
_SUFFIX_DECIMALS: tuple[tuple[str, int | None], ...] = (
    ("_percent", 2),       # RMSPE: 0.01 %
    ("_share", 4),         # a share: 0.01 %
    ("_mm_min", 0),        # welding speed: 1 mm/min
    ("_rpm", 0),           # spindle speed: 1 1/min
    ("_k", 1),             # temperature difference: 0.1 K
    ("_c", 1),             # temperature: 0.1 K
    ("_n", -2),            # axial force: 0.1 kN
    ("_s", None),          # time: the sample period
)
#: Keys whose meaning is finer than their suffix's.
_KEY_DECIMALS: dict[str, int] = {"n_set_oscillation_rpm": 1, "observer_loop_gain_max": 2}
#: Subtrees of the JSON document that are inputs, not results: never rounded.
_VERBATIM = frozenset({"parameters", "window_option", "overrides", "settle_s"})


def time_decimals(sample_period_s: float) -> int:
    """Decimals of a time rounded to the sample period *sample_period_s* [s]: 0.01 s →
    2, 0.001 s → 3, 0.005 s → 3; 3 (1 ms) if the period is unknown."""
    if not (math.isfinite(sample_period_s) and sample_period_s > 0):
        return 3
    p = float(f"{sample_period_s:.6g}")  # a median step of 0.009999999999999787 s is 0.01 s
    return max(0, math.ceil(-math.log10(p) - 1e-9))


def decimals(key: str, time_digits: int) -> int | None:
    """Decimals a value of *key* is rounded to (by its unit suffix); None: not a
    rounded quantity (a count, a flag, text)."""
    if key in _KEY_DECIMALS:
        return _KEY_DECIMALS[key]
    for suffix, d in _SUFFIX_DECIMALS:
        if key.endswith(suffix):
            return time_digits if d is None else d
    return None


def round_value(v: Any, digits: int | None) -> Any:
    """A float rounded to *digits* decimals (negative: tens, hundreds), ``-0.0`` as
    ``0.0``; anything else (ints, flags, None, text) unchanged."""
    if digits is None or isinstance(v, bool) or not isinstance(v, float):
        return v
    if not math.isfinite(v):
        return v
    return round(v, digits) + 0.0


def _round_tree(x: Any, key: str, time_digits: int) -> Any:
    """Every float of a (cleaned) document rounded by its key, or by its parent's key
    where its own has no unit suffix (``{"min": .., "max": ..}``, list items)."""
    if isinstance(x, dict):
        return {k: v if k in _VERBATIM else
                _round_tree(v, k if decimals(k, time_digits) is not None else key,
                            time_digits)
                for k, v in x.items()}
    if isinstance(x, list):
        return [_round_tree(v, key, time_digits) for v in x]
    return round_value(x, decimals(key, time_digits))


def _check_precision(precision: str) -> None:
    if precision not in PRECISIONS:
        raise ParameterError(f"unknown precision {precision!r}; expected one of "
                             f"{', '.join(PRECISIONS)}")


def _file_time_digits(f: FileReport) -> int:
    return time_decimals(f.sample_period_s)


def _report_time_digits(report: CampaignReport) -> int:
    """The finest sample period's decimals over the report's files (summary rows)."""
    return max((_file_time_digits(f) for f in report.files), default=3)

# --- rows -------------------------------------------------------------------------------


def _clean(x: Any) -> Any:
    """JSON-able: NaN/inf → None, numpy scalars → Python, tuples → lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_clean(v) for v in x.tolist()]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def _common(f: FileReport) -> dict[str, Any]:
    return {
        "id": f.id, "path": f.path, "alloy": f.info.alloy,
        "welding_speed_mm_min": f.info.welding_speed_mm_min,
        "axial_force_n": f.info.axial_force_n,
        "n_set_min_rpm": f.info.n_set_min_rpm,
        "n_set_max_rpm": f.info.n_set_max_rpm,
        "window_start_s": f.window[0], "window_end_s": f.window[1],
        "window_source": f.window_source, "phase_method": f.phases.method,
        "replay_source": f.replay.source,
    }


def _rmspe_row(f: FileReport) -> dict[str, Any]:
    es = f.error_stats
    assert es is not None
    d = es.as_dict()
    row = {"row_type": "experiment", **_common(f)}
    for k in ("rmspe_kelvin", "rmspe_percent", "bias_k", "std_k", "mae_k", "rmse_k",
              "min_k", "max_k", "p05_k", "p95_k", "lag_s", "ill_conditioned_share",
              "saturated_share", "n_used"):
        row[k] = d[k]
    row["n_excluded_in_window"] = es.n_missing + es.n_masked
    for k in ("n_missing", "n_masked", "n_outside_window", "n_zero_temperature"):
        row[k] = d[k]
    row.update({k: v for k, v in f.thermocouple.as_dict().items()
                if k != "thermocouple_source"})
    obs = f.observer
    row["observer_loop_gain_max"] = None if obs is None else obs.max_gain
    row["observer_substeps"] = None if obs is None else obs.substeps
    row["n_experiments"] = None
    return row


_SUMMARY_IDS = {"pooled": "POOLED", "mean_of_experiments": "MEAN"}


def _summary_rows(summary: dict[str, Any], template: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for kind in ("pooled", "mean_of_experiments"):
        src = summary[kind]
        row = dict.fromkeys(template)
        row.update(row_type=kind, id=_SUMMARY_IDS[kind], rmspe_kelvin=summary["rmspe_kelvin"])
        for k in template:
            if k in src and k not in ("row_type", "id"):
                row[k] = src[k]
        if kind == "pooled":
            row["n_excluded_in_window"] = src["n_missing"] + src["n_masked"]
            row["n_experiments"] = summary["n_experiments"]
        else:
            row["n_experiments"] = src["n_experiments"]
        out.append(row)
    return out


def _step_rows(f: FileReport) -> list[dict[str, Any]]:
    out = []
    for i, s in enumerate(f.steps, 1):
        row = {"row_type": "step", **_common(f), "step": i}
        row.update(s.as_dict())
        out.append(row)
    return out


def _control_row(f: FileReport) -> dict[str, Any]:
    cs, cs0 = f.control, f.control_T_hat
    assert cs is not None and cs0 is not None
    ci = f.control_info
    assert ci is not None
    row = {"row_type": "experiment", **_common(f), "mode": ci.mode,
           "controller_applied": ci.controller_applied,
           "n_set_source": ci.n_set_source, "T_hat_source": ci.T_hat_source,
           "T_set_source": ci.T_set_source, "settle_s": ci.settle_s}
    row.update(cs.as_dict())
    row["deviation_T_hat_mean_k"] = cs0.deviation_controlled_mean_k
    row["deviation_T_hat_max_abs_k"] = cs0.deviation_controlled_max_abs_k
    row["deviation_T_hat_rms_k"] = cs0.deviation_controlled_rms_k
    return row


def rows(report: CampaignReport, *, precision: str = "full") -> list[dict[str, Any]]:
    """Flat rows with unit-suffixed keys (NaN → None): one per experiment (``rmspe``,
    ``control``) or per step (``steps``); ``rmspe`` adds the campaign rows
    ``row_type = "pooled"`` and ``"mean_of_experiments"``. *precision* ``"rounded"``
    rounds each number to what it means (:func:`decimals`; times to the file's sample
    period), as the text formats do.

    Raises
    ------
    ParameterError
        Unknown *precision*.
    """
    _check_precision(precision)
    out: list[tuple[dict[str, Any], int]] = []
    if report.kind == "rmspe":
        out = [(_rmspe_row(f), _file_time_digits(f)) for f in report.files]
        if report.summary is not None and out:
            digits = _report_time_digits(report)
            out += [(r, digits) for r in _summary_rows(report.summary, out[0][0])]
    elif report.kind == "steps":
        for f in report.files:
            out += [(r, _file_time_digits(f)) for r in _step_rows(f)]
    else:
        out = [(_control_row(f), _file_time_digits(f)) for f in report.files]
    if precision == "full":
        return [_clean(r) for r, _d in out]
    return [_round_tree(_clean(r), "", d) for r, d in out]


def to_dict(report: CampaignReport, *, precision: str = "full") -> dict[str, Any]:
    """The machine-readable report (the ``--format json`` document); *precision* as in
    :func:`rows` (the experiment file's parameters are never rounded).

    Raises
    ------
    ParameterError
        Unknown *precision*.
    """
    _check_precision(precision)
    o = report.options
    doc: dict[str, Any] = {
        "report": report.kind, "fswlog_version": __version__, "spec": params_mod.SPEC_ID,
        "window_option": None if o.window is None else {"start_s": o.window[0],
                                                       "end_s": o.window[1]},
        "overrides": list(o.overrides),
    }
    if report.kind == "rmspe":
        doc["rmspe_variant"] = ("kelvin: relative to T + 273.15 K" if o.kelvin
                                else "celsius: eq. (A1) with T in °C (paper)")
    if report.kind == "control":
        doc["settle_s"] = o.settle_s
    doc["evaluation"] = ("thermocouple native samples; T̂ at the same base-clock rows; rows "
                         "with input_held or step_skipped excluded" if report.kind != "control"
                         else "thermocouple native samples; T̂, n_set, controller_active "
                         "logged if logged, else replayed")
    exps = []
    for f in report.files:
        e: dict[str, Any] = {
            "id": f.id, "path": f.path, **f.info.as_dict(),
            "window_start_s": f.window[0], "window_end_s": f.window[1],
            "window_source": f.window_source,
            "phases": {**f.phases.as_dict(), "text": f.phases.describe()},
            "replay": {k: v for k, v in f.replay.as_dict().items() if k != "text"},
            "replay_text": f.replay.text,
            "thermocouple": f.thermocouple.as_dict(),
        }
        common = _common(f)
        if f.kind == "rmspe":
            row = _rmspe_row(f)
            e.update({k: row[k] for k in row if k not in common and k not in
                      ("row_type", "n_experiments") and not k.startswith("thermocouple")})
        elif f.kind == "steps":
            e["steps"] = [{"step": i, **s.as_dict()} for i, s in enumerate(f.steps, 1)]
        else:
            row = _control_row(f)
            e.update({k: row[k] for k in row if k not in common and k != "row_type"})
            assert f.control_info is not None
            e["mode_label"] = f.control_info.mode_label
        e["notes"] = list(f.notes)
        e["parameters"] = f.parameters
        exps.append(e)
    doc["experiments"] = exps
    if report.summary is not None:
        doc["campaign"] = {k: v for k, v in report.summary.items() if k != "experiments"}
    doc["skipped"] = [{"path": s.path, "reason": s.reason} for s in report.skipped]
    doc["errors"] = [{"path": e.path, "message": e.message} for e in report.errors]
    doc["figures"] = list(report.figures)
    if report.notes:
        doc["notes"] = list(report.notes)
    doc = _clean(doc)
    if precision == "full":
        return doc
    doc["experiments"] = [_round_tree(e, "", _file_time_digits(f))
                          for e, f in zip(doc["experiments"], report.files, strict=True)]
    return _round_tree(doc, "", _report_time_digits(report))


# --- text -----------------------------------------------------------------------------


def format_fixed(v: float | None, digits: int) -> str:
    """*v* with *digits* decimals (none for negative *digits*); ``–`` for None, NaN and
    infinity (a value the report could not compute)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{round_value(float(v), digits):.{max(digits, 0)}f}"


def format_full(v: float | None, digits: int = 0) -> str:
    """*v* with every digit (the shortest text that reads back as the same float;
    *digits* is ignored); ``–`` as in :func:`format_fixed`."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return repr(float(v))


#: A number formatter: ``(value, decimals) -> text``.
_Fmt = Callable[[Any, int], str]


def _range(a: Any, b: Any, digits: int, fx: _Fmt) -> str:
    if a is None and b is None:
        return "–"
    if a == b:
        return fx(a, digits)
    return f"{fx(a, digits)}–{fx(b, digits)}"


def _short_alloy(a: Any) -> str:
    return "–" if a is None else str(a).removeprefix("EN AW-")


@dataclass(frozen=True, slots=True)
class Column:
    """One column of the table and markdown: *header* and *unit* (the two header
    lines), *cell* (row → text), *align* (``<`` or ``>``), *priority* (0: always shown,
    1: the compact set, higher: added while the terminal is wide enough) and *legend*
    (what the header means, for the legend line; empty if the header says it)."""

    header: str
    unit: str
    cell: Callable[[dict[str, Any]], str]
    align: str = ">"
    priority: int = 1
    legend: str = ""


def _numbers(fx: _Fmt) -> Callable[..., Callable[[dict[str, Any]], str]]:
    def num(key: str, digits: int, *, only: str | None = None, per: float = 1.0
            ) -> Callable[[dict[str, Any]], str]:
        """Cell of a number with *digits* decimals (divided by *per*); blank for the
        rows whose ``row_type`` is not *only*."""
        def cell(r: dict[str, Any]) -> str:
            if only is not None and r["row_type"] != only:
                return ""
            v = r.get(key)
            return fx(None if v is None else float(v) / per, digits)
        return cell
    return num


def _rmspe_cols(kelvin: bool, td: int, fx: _Fmt) -> list[Column]:
    _num = _numbers(fx)
    exp = "experiment"
    return [
        Column("id", "", lambda r: str(r["id"]), "<", 0),
        Column("alloy", "", lambda r: "" if r["row_type"] != exp
               else _short_alloy(r["alloy"]), "<", 6),
        Column("v", "mm/min", _num("welding_speed_mm_min", 0, only=exp), priority=1,
               legend="welding speed"),
        Column("F_z", "kN", _num("axial_force_n", 1, only=exp, per=1000.0), priority=1,
               legend="axial force"),
        Column("n_set", "1/min", lambda r: "" if r["row_type"] != exp
               else _range(r["n_set_min_rpm"], r["n_set_max_rpm"], 0, fx), priority=4,
               legend="spindle speed command, range in the window"),
        Column("window", "s", lambda r: "" if r["row_type"] != exp
               else _range(r["window_start_s"], r["window_end_s"], td, fx), priority=7),
        Column("n_used", "", lambda r: "" if r["row_type"] == "mean_of_experiments"
               else str(r["n_used"]), priority=1,
               legend="thermocouple samples evaluated"),
        Column("RMSPE_K" if kelvin else "RMSPE", "%", _num("rmspe_percent", 2), priority=0,
               legend="RMSPE relative to T + 273.15 K" if kelvin else ""),
        Column("bias", "K", _num("bias_k", 1), priority=1, legend="mean error T̂ − T"),
        Column("std", "K", _num("std_k", 1), priority=1,
               legend="standard deviation of T̂ − T"),
        Column("MAE", "K", _num("mae_k", 1), priority=2, legend="mean absolute error"),
        Column("RMSE", "K", _num("rmse_k", 1), priority=3, legend="root-mean-square error"),
        Column("min", "K", _num("min_k", 1), priority=5, legend="smallest error"),
        Column("max", "K", _num("max_k", 1), priority=5, legend="largest error"),
        Column("p05", "K", _num("p05_k", 1), priority=8, legend="5th percentile of the error"),
        Column("p95", "K", _num("p95_k", 1), priority=8,
               legend="95th percentile of the error"),
        Column("lag", "s", _num("lag_s", td), priority=3,
               legend="lag of T̂ behind T (positive: T̂ later)"),
        Column("ill-conditioned", "%", _num("ill_conditioned_share", 2, per=0.01),
               priority=9, legend="samples where T̂ cannot be resolved"),
        Column("saturated", "%", _num("saturated_share", 2, per=0.01), priority=9,
               legend="samples with T̂ at a clamp"),
        Column("excluded", "missing/held", lambda r: "" if r["row_type"] ==
               "mean_of_experiments" else f"{r['n_missing']}/{r['n_masked']}", priority=9,
               legend="samples left out: no T̂ / held or skipped input"),
        Column("dropouts", "count/s", lambda r: "" if r["row_type"] != exp
               else f"{r['thermocouple_dropouts']}/"
                    f"{fx(r['thermocouple_dropout_s'], td)}", priority=4,
               legend="thermocouple gaps and the time lost to them"),
        Column("g_max", "", _num("observer_loop_gain_max", 2, only=exp), priority=9,
               legend="largest observer loop gain K_i·T_s/N·|∂M_p/∂T| in the window"),
        Column("N", "", lambda r: "" if r["row_type"] != exp or r["observer_substeps"] is None
               else str(r["observer_substeps"]), priority=9,
               legend="observer sub-steps per logged sample"),
    ]


def _steps_cols(td: int, fx: _Fmt) -> list[Column]:
    _num = _numbers(fx)
    return [
        Column("id", "", lambda r: str(r["id"]), "<", 0),
        Column("step", "#", lambda r: str(r["step"]), priority=0),
        Column("t_step", "s", _num("step_time_s", td), priority=1, legend="time of the step"),
        Column("n_before", "1/min", _num("n_before_rpm", 0), priority=2,
               legend="n_set before the step"),
        Column("n_after", "1/min", _num("n_after_rpm", 0), priority=1,
               legend="n_set after the step"),
        Column("steady", "s",
               lambda r: _range(r["steady_start_s"], r["steady_end_s"], td, fx), priority=5,
               legend="steady window"),
        Column("T_ss", "°C", _num("T_after_c", 1), priority=1, legend="steady T"),
        Column("T̂_ss", "°C", _num("T_hat_after_c", 1), priority=1, legend="steady T̂"),
        Column("err_ss", "K", _num("steady_error_k", 1), priority=1,
               legend="steady-state error T̂ − T"),
        Column("settle_T", "s", _num("settling_time_T_s", td), priority=1,
               legend="settling time of T"),
        Column("settle_T̂", "s", _num("settling_time_T_hat_s", td), priority=2,
               legend="settling time of T̂"),
        Column("delay_T", "s", _num("delay_T_s", td), priority=3, legend="delay of T"),
        Column("delay_T̂", "s", _num("delay_T_hat_s", td), priority=3, legend="delay of T̂"),
    ]


def _control_cols(td: int, fx: _Fmt) -> list[Column]:
    _num = _numbers(fx)
    return [
        Column("id", "", lambda r: str(r["id"]), "<", 0),
        Column("mode", "", lambda r: "closed loop" if r["controller_applied"]
               else "shadow: not applied", "<", 1),
        Column("t_on", "s", _num("t_on_s", td), priority=1, legend="controller switch-on"),
        Column("evaluated", "s", lambda r: _range(r["settled_start_s"], r["settled_end_s"],
                                                  td, fx), priority=4,
               legend="evaluation window"),
        Column("T−T_set", "K", _num("deviation_T_mean_k", 1), priority=1,
               legend="mean deviation of T"),
        Column("max|T−T_set|", "K", _num("deviation_T_max_abs_k", 1), priority=1),
        Column("T̂−T_set", "K", _num("deviation_T_hat_mean_k", 1), priority=2,
               legend="mean deviation of T̂"),
        Column("max|T̂−T_set|", "K", _num("deviation_T_hat_max_abs_k", 1), priority=3),
        Column("n_set", "1/min", _num("n_set_steady_rpm", 0), priority=1,
               legend="median n_set in the evaluation window"),
        Column("undershoot", "1/min", lambda r: fx(r["n_set_undershoot_rpm"], 0)
               + (" (n_min)" if r["undershoot_at_n_min"] else ""), priority=3,
               legend="n_set undershoot after switch-on"),
        Column("saturated", "s", _num("saturation_time_s", td), priority=2,
               legend="time with n_set at n_min or n_max"),
        Column("oscillation", "1/min", _num("n_set_oscillation_rpm", 1), priority=4,
               legend="amplitude of n_set"),
        Column("T_corr", "K", lambda r: fx(r["T_corr_k"], 1)
               + (" applied" if r["T_corr_applied"] else " (none)"), priority=2,
               legend="offset added to T̂"),
        Column("n_set/T̂", "source", lambda r: f"{r['n_set_source']}/{r['T_hat_source']}",
               "<", 5, legend="logged or replayed"),
    ]


def _columns(report: CampaignReport, time_digits: int, fx: _Fmt) -> list[Column]:
    if report.kind == "rmspe":
        return _rmspe_cols(report.options.kelvin, time_digits, fx)
    if report.kind == "steps":
        return _steps_cols(time_digits, fx)
    return _control_cols(time_digits, fx)


def _title(report: CampaignReport) -> list[str]:
    if report.kind == "rmspe":
        variant = ("RMSPE_K: Kelvin variant, relative to T + 273.15 K" if report.options.kelvin
                   else "RMSPE: eq. (A1) with T in °C")
        return [f"{variant}; errors e = T̂ − T [K] at the thermocouple's native samples in "
                "the window (held/skipped input rows excluded)"]
    if report.kind == "steps":
        p = inspect.signature(stats.step_response).parameters
        return [f"Step response per n_set step: steady state = mean over the last "
                f"{p['steady_window_s'].default:g} s before the next step; settling band "
                f"max({100 * p['settle_band_fraction'].default:g} % of the change, "
                f"{p['settle_band_min_k'].default:g} K); delay = "
                f"{100 * p['delay_fraction'].default:g} % of the change"]
    return [f"Control: deviations over the active samples from t_on + {report.options.settle_s:g}"
            " s in the window; T − T_set at the thermocouple's native samples"]


def _footer(report: CampaignReport) -> list[str]:
    lines = []
    if report.kind == "rmspe" and report.summary is not None:
        n = report.summary["mean_of_experiments"]["n_experiments"]
        lines.append("POOLED = every used sample of every experiment as one series (lag not "
                     f"defined); MEAN = unweighted mean of the {n} experiments' values")
    if report.kind == "steps":
        empty = [f.id for f in report.files if not f.steps]
        if empty:
            lines.append(f"no n_set step found: {', '.join(empty)}")
    return lines


def _legend(cols: Sequence[Column]) -> str:
    """One line spelling out the shown headers that need it."""
    parts = [f"{c.header}{f' [{c.unit}]' if c.unit else ''} = {c.legend}"
             for c in cols if c.legend]
    return "legend: " + "; ".join(parts) if parts else ""


def text_width(s: str) -> int:
    """Terminal columns of *s* (combining marks such as the hat of T̂ take none)."""
    return sum(0 if unicodedata.combining(ch) else 1 for ch in s)


def _pad(s: str, width: int, align: str) -> str:
    fill = " " * max(0, width - text_width(s))
    return s + fill if align == "<" else fill + s


@dataclass(frozen=True, slots=True)
class _Laid:
    """Columns with their cells and widths."""

    cols: list[Column]
    cells: list[list[str]]
    widths: list[int]

    def width_of(self, idx: Sequence[int]) -> int:
        return sum(self.widths[i] for i in idx) + 2 * max(len(idx) - 1, 0)


def _lay_out(cols: list[Column], data: list[dict[str, Any]]) -> _Laid:
    cells = [[c.cell(r) for c in cols] for r in data]
    widths = [max([text_width(c.header), text_width(f"[{c.unit}]" if c.unit else ""),
                   *(text_width(row[i]) for row in cells)]) for i, c in enumerate(cols)]
    return _Laid(cols, cells, widths)


def _fit(laid: _Laid, width: int | None) -> list[int]:
    """The compact set: every column of priority ≤ 1, then further columns by priority
    while the table stays within *width* (None: the compact set only); table order."""
    chosen = [i for i, c in enumerate(laid.cols) if c.priority <= 1]
    if width is not None:
        for i in sorted((i for i, c in enumerate(laid.cols) if c.priority > 1),
                        key=lambda i: (laid.cols[i].priority, i)):
            trial = sorted(chosen + [i])
            if laid.width_of(trial) > width:
                break
            chosen = trial
    return chosen


def _blocks(laid: _Laid, width: int | None) -> list[list[int]]:
    """Every column, wrapped into blocks within *width* (each block repeats the
    columns of priority 0, e.g. the id)."""
    n = len(laid.cols)
    if width is None or laid.width_of(list(range(n))) <= width:
        return [list(range(n))]
    keys = [i for i, c in enumerate(laid.cols) if c.priority == 0]
    rest = [i for i in range(n) if i not in keys]
    blocks: list[list[int]] = []
    cur: list[int] = []
    for i in rest:
        if cur and laid.width_of(sorted(keys + cur + [i])) > width:
            blocks.append(sorted(keys + cur))
            cur = []
        cur.append(i)
    blocks.append(sorted(keys + cur))
    return blocks


def _text_block(laid: _Laid, idx: list[int], rule_before: int | None) -> list[str]:
    def line(vals: list[str]) -> str:
        return "  ".join(_pad(v, laid.widths[i], laid.cols[i].align)
                         for v, i in zip(vals, idx, strict=True)).rstrip()

    rule = "  ".join("-" * laid.widths[i] for i in idx)
    out = [line([laid.cols[i].header for i in idx]),
           line([f"[{laid.cols[i].unit}]" if laid.cols[i].unit else "" for i in idx]), rule]
    for k, row in enumerate(laid.cells):
        if rule_before is not None and k == rule_before:
            out.append(rule)
        out.append(line([row[i] for i in idx]))
    return out


def _markdown(laid: _Laid, idx: list[int], data: list[dict[str, Any]]) -> str:
    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    cols = [laid.cols[i] for i in idx]
    heads = [esc(f"{c.header} [{c.unit}]" if c.unit else c.header) for c in cols]
    align = ["---:" if c.align == ">" else "---" for c in cols]
    out = ["| " + " | ".join(heads) + " |", "|" + "|".join(align) + "|"]
    for r, row in zip(data, laid.cells, strict=True):
        vals = [esc(row[i]) for i in idx]
        if r.get("row_type") in _SUMMARY_IDS:
            vals[0] = f"**{vals[0]}**"
        out.append("| " + " | ".join(vals) + " |")
    return "\n".join(out)


def _csv(data: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    if not data:
        return ""
    keys: list[str] = []
    for r in data:
        for k in r:
            if k not in keys:
                keys.append(k)
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in data:
        w.writerow({k: ("" if r.get(k) is None else
                        repr(r[k]) if isinstance(r.get(k), float) else
                        ("true" if r[k] is True else "false" if r[k] is False else r[k]))
                    for k in keys})
    return buf.getvalue()


def _wrap(text: str, width: int | None) -> list[str]:
    if not text:
        return []
    if width is None:
        return [text]
    return textwrap.wrap(text, width=max(width, 40), subsequent_indent="  ",
                         break_on_hyphens=False)


def format_rows(report: CampaignReport, fmt: str = "table", *, precision: str = "rounded",
                columns: str | None = None, width: int | None = None) -> str:
    """The report as text: ``table`` (aligned, two header lines: names and units, a
    legend line), ``csv`` (the :func:`rows`), ``json`` (:func:`to_dict`) or ``markdown``
    (a pipe table with a header row).

    Numbers are rounded to what they mean (*precision* ``"rounded"``, :func:`rows`) in
    every format, so all four show the same numbers; ``"full"`` keeps every digit.
    *columns* ``"compact"`` shows the essential columns and, in a table, as many more as
    fit *width* [characters] (None: the essential ones only); ``"all"`` shows every
    column, a table wrapped into blocks of at most *width* (each repeating the id).
    None: ``"compact"`` for a table, ``"all"`` for markdown (a document, no width).

    Raises
    ------
    ParameterError
        Unknown *fmt*, *precision* or *columns*.
    """
    if fmt not in FORMATS:
        raise ParameterError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if columns is None:
        columns = "all" if fmt == "markdown" else "compact"
    if columns not in COLUMN_SETS:
        raise ParameterError(f"unknown column set {columns!r}; expected one of "
                             f"{', '.join(COLUMN_SETS)}")
    if fmt == "json":
        return json.dumps(to_dict(report, precision=precision), indent=2, ensure_ascii=False)
    data = rows(report, precision=precision)
    if fmt == "csv":
        return _csv(data)
    fx = format_fixed if precision == "rounded" else format_full
    laid = _lay_out(_columns(report, _report_time_digits(report), fx), data)
    n_exp = sum(1 for r in data if r.get("row_type") not in _SUMMARY_IDS)
    rule = n_exp if n_exp < len(data) else None
    if columns == "all":
        blocks = _blocks(laid, width if fmt == "table" else None)
    else:
        blocks = [_fit(laid, width if fmt == "table" else None)]
    shown = sorted({i for b in blocks for i in b})
    left_out = len(laid.cols) - len(shown)
    legend = _legend([laid.cols[i] for i in shown])
    foot = _footer(report)
    if left_out:
        foot.append(f"{left_out} more column(s) with --columns all")
    if fmt == "markdown":
        body = _markdown(laid, shown, data) if data else "(no experiment reported)"
        return "\n\n".join(["\n".join(_title(report)), body]
                           + (["\n".join([legend, *foot] if legend else foot)]
                              if legend or foot else []))
    lines = _wrap(_title(report)[0], width)
    if data:
        for k, b in enumerate(blocks):
            if k:
                lines.append("")
            lines += _text_block(laid, b, rule)
    else:
        lines.append("(no experiment reported)")
    lines += _wrap(legend, width)
    for f in foot:
        lines += _wrap(f, width)
    return "\n".join(lines)


def describe_file(f: FileReport) -> str:
    """One line about a file: window, phases found, where T̂ came from."""
    src = "weld phase" if f.window_source == "weld_phase" else "--window"
    return (f"{f.id}: window {f.window[0]:.2f}–{f.window[1]:.2f} s ({src}); phases: "
            f"{f.phases.describe()}; {f.replay.text}")


__all__ = ["PRECISIONS", "COLUMN_SETS", "Column", "rows", "to_dict", "format_rows",
           "describe_file", "format_fixed", "time_decimals", "decimals", "round_value",
           "text_width"]
