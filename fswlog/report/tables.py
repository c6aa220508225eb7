"""A report run as rows, as the JSON document and as text: ``table`` (aligned, names and
units), ``csv``, ``json``, ``markdown``. Formatting only: every number comes from the
:class:`~fswlog.report.FileReport` records."""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .. import __version__, stats
from .. import params as params_mod
from ..errors import ParameterError
from .records import FORMATS, CampaignReport, FileReport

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


def rows(report: CampaignReport) -> list[dict[str, Any]]:
    """Flat rows with unit-suffixed keys (NaN → None): one per experiment (``rmspe``,
    ``control``) or per step (``steps``); ``rmspe`` adds the campaign rows
    ``row_type = "pooled"`` and ``"mean_of_experiments"``."""
    out: list[dict[str, Any]] = []
    if report.kind == "rmspe":
        out = [_rmspe_row(f) for f in report.files]
        if report.summary is not None and out:
            out += _summary_rows(report.summary, out[0])
    elif report.kind == "steps":
        for f in report.files:
            out += _step_rows(f)
    else:
        out = [_control_row(f) for f in report.files]
    return [_clean(r) for r in out]


def to_dict(report: CampaignReport) -> dict[str, Any]:
    """The machine-readable report (the ``--format json`` document)."""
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
    return _clean(doc)


# --- text -----------------------------------------------------------------------------


def format_fixed(v: float | None, digits: int) -> str:
    """*v* with *digits* decimals; ``–`` for None, NaN and infinity (a value the report
    could not compute)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{float(v):.{digits}f}"


def _pct(v: Any) -> str:
    return "–" if v is None else format_fixed(100.0 * float(v), 1)


def _range(a: Any, b: Any, digits: int = 0) -> str:
    if a is None and b is None:
        return "–"
    if a == b:
        return format_fixed(a, digits)
    return f"{format_fixed(a, digits)}–{format_fixed(b, digits)}"


def _short_alloy(a: Any) -> str:
    return "–" if a is None else str(a).removeprefix("EN AW-")


def _kn(v: Any) -> str:
    return "–" if v is None else format_fixed(float(v) / 1000.0, 1)


# (header, unit, formatter(row) -> str, align) per kind
_Col = tuple[str, str, Callable[[dict[str, Any]], str], str]


def _id_col() -> _Col:
    return ("id", "", lambda r: str(r["id"]), "<")


def _rmspe_cols(kelvin: bool) -> list[_Col]:
    return [
        _id_col(),
        ("alloy", "", lambda r: "" if r["row_type"] != "experiment"
         else _short_alloy(r["alloy"]), "<"),
        ("v", "mm/min", lambda r: "" if r["row_type"] != "experiment"
         else format_fixed(r["welding_speed_mm_min"], 0), ">"),
        ("F_z", "kN", lambda r: "" if r["row_type"] != "experiment"
         else _kn(r["axial_force_n"]), ">"),
        ("n_set", "1/min", lambda r: "" if r["row_type"] != "experiment"
         else _range(r["n_set_min_rpm"], r["n_set_max_rpm"]), ">"),
        ("window", "s", lambda r: "" if r["row_type"] != "experiment"
         else _range(r["window_start_s"], r["window_end_s"], 1), ">"),
        ("n_used", "", lambda r: "" if r["row_type"] == "mean_of_experiments"
         else str(r["n_used"]), ">"),
        ("RMSPE_K" if kelvin else "RMSPE", "%", lambda r: format_fixed(r["rmspe_percent"], 2), ">"),
        ("bias", "K", lambda r: format_fixed(r["bias_k"], 1), ">"),
        ("std", "K", lambda r: format_fixed(r["std_k"], 1), ">"),
        ("MAE", "K", lambda r: format_fixed(r["mae_k"], 1), ">"),
        ("RMSE", "K", lambda r: format_fixed(r["rmse_k"], 1), ">"),
        ("min", "K", lambda r: format_fixed(r["min_k"], 1), ">"),
        ("max", "K", lambda r: format_fixed(r["max_k"], 1), ">"),
        ("p05", "K", lambda r: format_fixed(r["p05_k"], 1), ">"),
        ("p95", "K", lambda r: format_fixed(r["p95_k"], 1), ">"),
        ("lag", "s", lambda r: format_fixed(r["lag_s"], 2), ">"),
        ("ill", "%", lambda r: _pct(r["ill_conditioned_share"]), ">"),
        ("sat", "%", lambda r: _pct(r["saturated_share"]), ">"),
        ("excl", "miss/held", lambda r: "" if r["row_type"] == "mean_of_experiments"
         else f"{r['n_missing']}/{r['n_masked']}", ">"),
        ("drop", "n/s", lambda r: "" if r["row_type"] != "experiment"
         else f"{r['thermocouple_dropouts']}/{format_fixed(r['thermocouple_dropout_s'], 1)}", ">"),
    ]


def _steps_cols() -> list[_Col]:
    return [
        _id_col(),
        ("step", "#", lambda r: str(r["step"]), ">"),
        ("t_step", "s", lambda r: format_fixed(r["step_time_s"], 2), ">"),
        ("n_before", "1/min", lambda r: format_fixed(r["n_before_rpm"], 0), ">"),
        ("n_after", "1/min", lambda r: format_fixed(r["n_after_rpm"], 0), ">"),
        ("steady", "s", lambda r: _range(r["steady_start_s"], r["steady_end_s"], 1), ">"),
        ("T_ss", "°C", lambda r: format_fixed(r["T_after_c"], 1), ">"),
        ("T̂_ss", "°C", lambda r: format_fixed(r["T_hat_after_c"], 1), ">"),
        ("err_ss", "K", lambda r: format_fixed(r["steady_error_k"], 1), ">"),
        ("settle_T", "s", lambda r: format_fixed(r["settling_time_T_s"], 2), ">"),
        ("settle_T̂", "s", lambda r: format_fixed(r["settling_time_T_hat_s"], 2), ">"),
        ("delay_T", "s", lambda r: format_fixed(r["delay_T_s"], 2), ">"),
        ("delay_T̂", "s", lambda r: format_fixed(r["delay_T_hat_s"], 2), ">"),
    ]


def _control_cols() -> list[_Col]:
    return [
        _id_col(),
        ("mode", "", lambda r: "closed loop" if r["controller_applied"]
         else "shadow: not applied", "<"),
        ("t_on", "s", lambda r: format_fixed(r["t_on_s"], 2), ">"),
        ("evaluated", "s", lambda r: _range(r["settled_start_s"], r["settled_end_s"], 1), ">"),
        ("T−T_set", "mean K", lambda r: format_fixed(r["deviation_T_mean_k"], 1), ">"),
        ("T−T_set", "max|·| K", lambda r: format_fixed(r["deviation_T_max_abs_k"], 1), ">"),
        ("T̂−T_set", "mean K", lambda r: format_fixed(r["deviation_T_hat_mean_k"], 1), ">"),
        ("T̂−T_set", "max|·| K", lambda r: format_fixed(r["deviation_T_hat_max_abs_k"], 1), ">"),
        ("n_set", "steady 1/min", lambda r: format_fixed(r["n_set_steady_rpm"], 0), ">"),
        ("undershoot", "1/min", lambda r: format_fixed(r["n_set_undershoot_rpm"], 0)
         + (" (n_min)" if r["undershoot_at_n_min"] else ""), ">"),
        ("saturated", "s", lambda r: format_fixed(r["saturation_time_s"], 2), ">"),
        ("oscill.", "1/min", lambda r: format_fixed(r["n_set_oscillation_rpm"], 1), ">"),
        ("T_corr", "K", lambda r: format_fixed(r["T_corr_k"], 1)
         + (" applied" if r["T_corr_applied"] else " (none)"), ">"),
        ("n_set/T̂", "source", lambda r: f"{r['n_set_source']}/{r['T_hat_source']}", "<"),
    ]


def _columns(report: CampaignReport) -> list[_Col]:
    if report.kind == "rmspe":
        return _rmspe_cols(report.options.kelvin)
    if report.kind == "steps":
        return _steps_cols()
    return _control_cols()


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


def _footer(report: CampaignReport, table_rows: list[dict[str, Any]]) -> list[str]:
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


def _text_table(cols: list[_Col], data: list[dict[str, Any]], *, rule_before: int | None
                ) -> str:
    heads = [c[0] for c in cols]
    units = [f"[{c[1]}]" if c[1] else "" for c in cols]
    cells = [[c[2](r) for c in cols] for r in data]
    widths = [max(len(h), len(u), *(len(row[i]) for row in cells)) if cells
              else max(len(h), len(u)) for i, (h, u) in enumerate(zip(heads, units,
                                                                        strict=True))]

    def line(vals: list[str]) -> str:
        parts = [(v.ljust(w) if c[3] == "<" else v.rjust(w))
                 for v, w, c in zip(vals, widths, cols, strict=True)]
        return "  ".join(parts).rstrip()

    out = [line(heads), line(units), "  ".join("-" * w for w in widths)]
    for i, row in enumerate(cells):
        if rule_before is not None and i == rule_before:
            out.append("  ".join("-" * w for w in widths))
        out.append(line(row))
    return "\n".join(out)


def _markdown(cols: list[_Col], data: list[dict[str, Any]]) -> str:
    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    heads = [esc(f"{c[0]} [{c[1]}]" if c[1] else c[0]) for c in cols]
    align = ["---:" if c[3] == ">" else "---" for c in cols]
    out = ["| " + " | ".join(heads) + " |", "|" + "|".join(align) + "|"]
    for r in data:
        vals = [esc(c[2](r)) for c in cols]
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


def format_rows(report: CampaignReport, fmt: str = "table") -> str:
    """The report as text: ``table`` (aligned, two header lines: names and units),
    ``csv`` (the :func:`rows`, full precision), ``json`` (:func:`to_dict`) or
    ``markdown`` (a pipe table with a header row).

    Raises
    ------
    ParameterError
        Unknown *fmt*.
    """
    if fmt not in FORMATS:
        raise ParameterError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if fmt == "json":
        return json.dumps(to_dict(report), indent=2, ensure_ascii=False)
    data = rows(report)
    if fmt == "csv":
        return _csv(data)
    cols = _columns(report)
    n_exp = sum(1 for r in data if r.get("row_type") not in _SUMMARY_IDS)
    rule = n_exp if n_exp < len(data) else None
    if fmt == "markdown":
        body = _markdown(cols, data) if data else "(no experiment reported)"
        foot = _footer(report, data)
        return "\n\n".join(["\n".join(_title(report)), body]
                           + (["\n".join(foot)] if foot else []))
    lines = _title(report)
    if data:
        lines.append(_text_table(cols, data, rule_before=rule))
    else:
        lines.append("(no experiment reported)")
    lines += _footer(report, data)
    return "\n".join(lines)


def describe_file(f: FileReport) -> str:
    """One line about a file: window, phases found, where T̂ came from."""
    src = "weld phase" if f.window_source == "weld_phase" else "--window"
    return (f"{f.id}: window {f.window[0]:.2f}–{f.window[1]:.2f} s ({src}); phases: "
            f"{f.phases.describe()}; {f.replay.text}")


__all__ = ["rows", "to_dict", "format_rows", "describe_file", "format_fixed"]
