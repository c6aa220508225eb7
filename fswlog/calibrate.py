"""Calibrating the twin to a machine and a process (spec §9 extensions; docs/calibration.md).

* :func:`fit_correction` — a torque-correction submodel ΔM(v, F_z) of the twin's model
  error, fitted on welds with a thermocouple (weld phase only, as ``report rmspe``), per
  alloy where the data allow, with an optional leave-one-out cross-validation whose
  held-out figures are exactly those of ``report rmspe --calibration``.
* :func:`fit_spindle` — the idle-torque table and the rotating inertia from an air run
  (spindle turning in air through speed steps and ramps; ``fswlog simulate --air-run``).

Both return an experiment-file fragment (:func:`fragment_toml`) that ``--calibration``
applies as parameter overrides (:func:`fswlog.params.calibration_assignments`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from . import analysis, stats
from . import params as params_mod
from .dataset import WeldLog, load
from .errors import InputError, ParameterError
from .io import load_mapping
from .model.correction import correction_row, process_point, torque_correction_at
from .model.spindle import idle_table_arrays
from .outputs import atomic_output
from .parallel import Jobs, map_files
from .replay import nominal_period, replay_log
from .report.compute import report_file, thermocouple_samples
from .report.records import FileReport, ReportOptions

#: Search interval of a weld's own torque offset ΔM_w. [N·m]
OFFSET_BRACKET_NM = (-200.0, 200.0)
#: |held-out mean error| above which a held-out weld counts as not predicted. [K]
GENERALISE_TOLERANCE_K = 5.0
_T_HAT = "temperature_hat_replay_c"


# --- correction: per-weld data ------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class WeldPoint:
    """One weld of a correction fit.

    Attributes
    ----------
    path, id, alloy
        The file, its experiment id, its alloy.
    v_mm_min, F_z_n
        Nominal welding speed [mm/min] and axial force [N].
    offset_nm
        The torque offset ΔM_w that makes the weld's mean error over the weld phase
        zero (:func:`weld_offset`). [N·m]
    n_samples
        Thermocouple samples used (the weight of the weld in the fit).
    """

    path: str
    id: str
    alloy: str
    v_mm_min: float
    F_z_n: float
    offset_nm: float
    n_samples: int


def _with_offset(exp: params_mod.Experiment, offset_nm: float) -> params_mod.Experiment:
    cal = params_mod.Calibration(model="constant", alloys=("*",),
                                 coefficients_nm=((float(offset_nm),),))
    return dataclasses.replace(exp, calibration=cal)


def _weld_bias(log: WeldLog, exp: params_mod.Experiment, tc_rows: np.ndarray,
               tc_t: np.ndarray, tc_T: np.ndarray, window: tuple[float, float]) -> stats.ErrorStats:
    work, _ = replay_log(dataclasses.replace(log, experiment=exp, replay=None), mode="off")
    rep = work.replay or {}
    T_hat = np.asarray(rep[_T_HAT], dtype=float)
    excl = np.zeros(log.n_rows, dtype=bool)
    for flag in ("input_held", "step_skipped"):
        if flag in rep:
            excl |= np.asarray(rep[flag]) != 0
    return stats.error_statistics(tc_t, T_hat[tc_rows], tc_T, window=window,
                                  exclude=excl[tc_rows])


def weld_offset(path: str, overrides: tuple[str, ...] = (),
                mapping: str | None = None) -> WeldPoint:
    """The weld of *path* and its own torque offset ΔM_w: the root of its mean error
    (T̂ − T over the weld phase at the thermocouple's samples) in ΔM, by
    :func:`scipy.optimize.brentq` in :data:`OFFSET_BRACKET_NM` (the mean error rises
    monotonically with ΔM: more model torque, a hotter estimate). A raw log is read with
    the MAP file *mapping* (default: its own, see ``docs/mapping.md``).

    Raises
    ------
    InputError
        No thermocouple samples in the weld phase, or no root in the bracket.
    ParameterError
        The weld's experiment lacks its nominal welding speed or axial force.
    """
    log = load(path, overrides=overrides, mapping=mapping)
    exp = log.experiment or params_mod.Experiment()
    try:
        v, F = process_point(exp)
    except ParameterError as err:
        raise ParameterError(err.message, path=path, where=err.where) from None
    tc = thermocouple_samples(log)
    found = analysis.phases(log)
    window = (float(found.weld[0]), float(found.weld[1]))
    base = dataclasses.replace(exp, calibration=None)

    def bias(offset: float) -> float:
        es = _weld_bias(log, _with_offset(base, offset), tc.rows, tc.time_s, tc.T_c, window)
        if es.n_used == 0:
            raise InputError("has no thermocouple sample in the weld phase", path=path)
        return float(es.bias_k)

    lo, hi = OFFSET_BRACKET_NM
    b_lo, b_hi = bias(lo), bias(hi)
    if not (b_lo < 0.0 < b_hi):
        raise InputError(f"no torque offset in {lo:g}…{hi:g} N·m zeroes its mean error "
                         f"(mean error {b_lo:+.1f} K … {b_hi:+.1f} K)", path=path)
    root = float(scipy.optimize.brentq(bias, lo, hi, xtol=1e-6))
    n_used = _weld_bias(log, _with_offset(base, root), tc.rows, tc.time_s, tc.T_c,
                        window).n_used
    fid = exp.experiment.id or os.path.basename(path)
    return WeldPoint(path, fid, exp.experiment.alloy, v, F, root, int(n_used))


# --- correction: the submodel ---------------------------------------------------------------


def _design(points: list[WeldPoint], model: str, v_ref: float,
            F_ref: float) -> tuple[np.ndarray, list[int]]:
    """Design matrix [1, v − v_ref, F − F_ref] (``linear``) or [1] (``constant``), and the
    columns kept (a column with no spread among *points* is left out: its coefficient is
    0, the data cannot tell it)."""
    cols = [np.ones(len(points))]
    if model == "linear":
        cols.append(np.array([p.v_mm_min - v_ref for p in points]))
        cols.append(np.array([p.F_z_n - F_ref for p in points]))
    X = np.column_stack(cols)
    keep = [0] + [j for j in range(1, X.shape[1]) if np.ptp(X[:, j]) > 0.0]
    if len(keep) >= len(points):  # as many unknowns as welds: keep the intercept only
        keep = [0]
    return X[:, keep], keep


def _fit_rows(points: list[WeldPoint], model: str, v_ref: float,
              F_ref: float) -> tuple[float, ...]:
    """Weighted least squares (:func:`scipy.linalg.lstsq`, weights √n_samples) of the
    welds' offsets on the design of *model*."""
    width = 1 if model == "constant" else 3
    X, keep = _design(points, model, v_ref, F_ref)
    w = np.sqrt(np.array([max(p.n_samples, 1) for p in points], dtype=float))
    y = np.array([p.offset_nm for p in points])
    coef, *_ = scipy.linalg.lstsq(X * w[:, None], y * w)
    out = [0.0] * width
    for j, c in zip(keep, coef, strict=True):
        out[j] = float(c)
    return tuple(out)


def fit_submodel(points: list[WeldPoint], model: str = "linear") -> params_mod.Calibration:
    """The ``[calibration]`` section fitted on *points*: one row per alloy with at least
    two welds, plus a pooled ``"*"`` row for every other alloy.

    Raises
    ------
    ParameterError
        Unknown *model*, or no weld.
    """
    if model not in params_mod.CORRECTION_MODELS:
        raise ParameterError(f"unknown correction model {model!r}; expected one of "
                             f"{', '.join(params_mod.CORRECTION_MODELS)}", where="--model")
    if not points:
        raise ParameterError("a correction needs at least one weld")
    v_ref = float(np.mean([p.v_mm_min for p in points]))
    F_ref = float(np.mean([p.F_z_n for p in points]))
    alloys: list[str] = []
    rows: list[tuple[float, ...]] = []
    for alloy in sorted({p.alloy for p in points}):
        group = [p for p in points if p.alloy == alloy]
        if len(group) >= 2:
            alloys.append(alloy)
            rows.append(_fit_rows(group, model, v_ref, F_ref))
    alloys.append("*")
    rows.append(_fit_rows(points, model, v_ref, F_ref))
    vs = [p.v_mm_min for p in points]
    Fs = [p.F_z_n for p in points]
    return params_mod.Calibration(
        model=model, alloys=tuple(alloys), coefficients_nm=tuple(rows), v_ref_mm_min=v_ref,
        F_ref_n=F_ref, v_range_mm_min=(min(vs), max(vs)), F_range_n=(min(Fs), max(Fs)),
        welds=tuple(p.id for p in points))


def calibration_sets(cal: params_mod.Calibration | None) -> tuple[str, ...]:
    """``--set`` assignments that apply *cal* (what ``--calibration`` of its fragment
    does, without the ``source`` record)."""
    if cal is None:
        return ()
    d = params_mod.to_dict(params_mod.Experiment(calibration=cal)).get("calibration", {})
    return tuple(f"calibration.{k}={params_mod.toml_literal(v)}" for k, v in d.items()
                 if k != "source")


def fragment_toml(sections: dict[str, dict[str, Any]], header: str) -> str:
    """An experiment-file fragment: *sections* as TOML under a comment *header*."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()] + [""]
    for section, content in sections.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {params_mod.toml_literal(v)}" for k, v in content.items()]
        lines.append("")
    return "\n".join(lines)


def write_fragment(text: str, output: str, *, force: bool = False) -> None:
    """Write a fragment atomically (an existing *output* needs *force*)."""
    with atomic_output(output, force=force) as f:
        f.write(text.encode("utf-8"))


# --- correction: the job ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CorrectionRow:
    """One weld of a correction fit: its figures before, with the fitted submodel, and
    (cross-validation) with the submodel fitted without it.

    Attributes
    ----------
    rmspe_*_percent, bias_*_k
        RMSPE [%] and mean error T̂ − T [K] as ``report rmspe`` gives them: without a
        calibration (``before``), with the one fitted on every weld (``fitted``), with the
        one fitted without this weld (``held_out``, NaN without cross-validation).
    offset_nm, predicted_nm
        The weld's own offset ΔM_w and the held-out submodel's ΔM for it. [N·m]
    inside_range
        The weld's (v, F_z) lies inside the range the held-out submodel was fitted on.
    generalises
        The held-out mean error is within ±:data:`GENERALISE_TOLERANCE_K`.
    """

    id: str
    path: str
    alloy: str
    v_mm_min: float
    F_z_n: float
    offset_nm: float
    rmspe_before_percent: float
    bias_before_k: float
    rmspe_fitted_percent: float
    bias_fitted_k: float
    predicted_nm: float = math.nan
    rmspe_held_out_percent: float = math.nan
    bias_held_out_k: float = math.nan
    inside_range: bool | None = None
    generalises: bool | None = None


@dataclass(frozen=True)
class CorrectionFit:
    """Result of :func:`fit_correction`: the submodel, one row per weld, the campaign
    row (means over the welds) and notes."""

    calibration: params_mod.Calibration
    rows: list[CorrectionRow]
    campaign: dict[str, float]
    notes: list[str] = field(default_factory=list)
    cross_validated: bool = False


def _report(path: str, sets: tuple[str, ...], mapping: str | None) -> tuple[float, float]:
    r = report_file(path, ReportOptions(kind="rmspe", overrides=sets, mapping=mapping))
    if not isinstance(r, FileReport) or r.error_stats is None:
        raise InputError(getattr(r, "message", "cannot be reported"), path=path)
    return float(r.error_stats.rmspe_percent), float(r.error_stats.bias_k)


def _inside(p: WeldPoint, others: list[WeldPoint]) -> bool:
    same = [o for o in others if o.alloy == p.alloy] or others
    vs = [o.v_mm_min for o in same]
    Fs = [o.F_z_n for o in same]
    return min(vs) <= p.v_mm_min <= max(vs) and min(Fs) <= p.F_z_n <= max(Fs)


def _predicted(cal: params_mod.Calibration, p: WeldPoint) -> float:
    return torque_correction_at(correction_row(cal, p.alloy), p.v_mm_min, p.F_z_n,
                                cal.v_ref_mm_min, cal.F_ref_n)


def fit_correction(paths: list[str], *, model: str = "linear", cross_validate: bool = False,
                   overrides: tuple[str, ...] = (), jobs: Jobs = 1,
                   mapping: str | None = None) -> CorrectionFit:
    """Fit the torque-correction submodel on the welds of *paths* (docs/calibration.md).

    Parameters
    ----------
    paths
        Welds with a thermocouple and nominal v and F_z (MCAP or raw log with its TOML).
    model
        ``constant`` or ``linear`` (:data:`fswlog.params.CORRECTION_MODELS`).
    cross_validate
        Also fit leave-one-out: each weld's figures with the submodel fitted on the
        others (needs at least two welds).
    overrides
        ``--set`` assignments applied to every weld first (e.g. a spindle calibration).
    jobs
        Where the welds run (:data:`fswlog.parallel.Jobs`): a process count or an open
        :class:`fswlog.parallel.Workers` (local processes, a Dask cluster), used by both
        fan-outs (the offsets, then the figures).
    mapping
        MAP file of the raw logs (default: each log's own, see ``docs/mapping.md``).
    """
    if cross_validate and len(paths) < 2:
        raise ParameterError("--cross-validate needs at least two welds")
    if mapping:  # a bad MAP file: one error before any work
        load_mapping(mapping)
    points = map_files(partial(weld_offset, overrides=overrides, mapping=mapping),
                       list(paths), jobs)
    cal = fit_submodel(points, model)
    fitted_sets = overrides + calibration_sets(cal)
    held: list[params_mod.Calibration | None] = []
    for i in range(len(points)):
        held.append(fit_submodel(points[:i] + points[i + 1:], model)
                    if cross_validate else None)
    jobs_list = [(p.path, overrides) for p in points]
    jobs_list += [(p.path, fitted_sets) for p in points]
    jobs_list += [(p.path, overrides + calibration_sets(h)) for p, h in zip(points, held,
                                                                              strict=True)
                  if h is not None]
    figures = map_files(partial(_report_job, mapping=mapping), jobs_list, jobs,
                        name=lambda item, _r: os.path.basename(item[0]))
    n = len(points)
    rows: list[CorrectionRow] = []
    for i, p in enumerate(points):
        before, fitted = figures[i], figures[n + i]
        row = CorrectionRow(p.id, p.path, p.alloy, p.v_mm_min, p.F_z_n, p.offset_nm,
                            before[0], before[1], fitted[0], fitted[1])
        h = held[i]
        if h is not None:
            ho = figures[2 * n + i]
            others = points[:i] + points[i + 1:]
            row = dataclasses.replace(
                row, predicted_nm=_predicted(h, p), rmspe_held_out_percent=ho[0],
                bias_held_out_k=ho[1], inside_range=_inside(p, others),
                generalises=abs(ho[1]) <= GENERALISE_TOLERANCE_K)
        rows.append(row)
    notes: list[str] = []
    if cross_validate:
        for r in rows:
            if not r.generalises:
                where = ("inside" if r.inside_range else "outside") + " the others' range"
                notes.append(f"{r.id}: does not generalise — held-out mean error "
                             f"{r.bias_held_out_k:+.1f} K (own offset {r.offset_nm:+.2f} N·m, "
                             f"predicted {r.predicted_nm:+.2f} N·m; v, F_z {where})")
    campaign = {key: float(np.mean([getattr(r, key) for r in rows]))
                for key in ("rmspe_before_percent", "bias_before_k", "rmspe_fitted_percent",
                            "bias_fitted_k", "rmspe_held_out_percent", "bias_held_out_k")}
    return CorrectionFit(cal, rows, campaign, notes, cross_validate)


def _report_job(item: tuple[str, tuple[str, ...]], *,
                mapping: str | None = None) -> tuple[float, float]:
    return _report(item[0], item[1], mapping)


def correction_fragment(fit: CorrectionFit) -> str:
    """The CAL.toml of a correction fit."""
    d = params_mod.to_dict(params_mod.Experiment(calibration=fit.calibration))["calibration"]
    header = (f"fswlog calibrate correction: torque correction ΔM(v, F_z), model "
              f"{fit.calibration.model}, fitted on {len(fit.rows)} weld(s) "
              "(docs/calibration.md). Apply with --calibration.")
    return fragment_toml({"calibration": d}, header)


# --- spindle: idle torque and inertia from an air run ---------------------------------------


@dataclass(frozen=True)
class SpindleFit:
    """Result of :func:`fit_spindle`.

    Attributes
    ----------
    idle_torque_table
        (n [1/min], M_I [N·m]) at the speeds of the twin's table.
    inertia_kg_m2
        Rotating inertia I. [kg·m²]
    samples_per_speed
        Air-run samples near each table speed (0: not visited; the twin's value is kept).
    rms_residual_nm
        RMS of the fit's torque residual. [N·m]
    """

    idle_torque_table: tuple[tuple[float, float], ...]
    inertia_kg_m2: float
    samples_per_speed: tuple[int, ...]
    rms_residual_nm: float


#: Savitzky–Golay window of the speed derivative. [s]
DERIVATIVE_WINDOW_S = 0.021


def _air_rows(path: str, overrides: tuple[str, ...], mapping: str | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, params_mod.Experiment]:
    log = load(path, overrides=overrides, mapping=mapping)
    for name in ("spindle_torque_nm", "spindle_speed_rpm"):
        if not log.has(name):
            raise InputError(f"has no {name}: not an air run", path=path)
    exp = log.experiment or params_mod.Experiment()
    T_s, _ = nominal_period(exp, log.time_s, path)
    M = np.asarray(log.signal("spindle_torque_nm")[0], dtype=float)
    n = np.asarray(log.signal("spindle_speed_rpm")[0], dtype=float)
    win = max(5, int(round(DERIVATIVE_WINDOW_S / T_s)) | 1)
    if n.size <= win or not np.all(np.isfinite(n)):
        raise InputError("too short or has gaps in spindle_speed_rpm for an air-run fit",
                         path=path)
    n_s = scipy.signal.savgol_filter(n, win, 2)
    n_dot = scipy.signal.savgol_filter(n, win, 2, deriv=1, delta=T_s)
    ok = np.isfinite(M) & (M > 0.0)  # a logged 0 may be a clipped negative torque
    ok[: win] = ok[-win:] = False
    return M[ok], n_s[ok], n_dot[ok], exp


def fit_spindle(paths: list[str], *, overrides: tuple[str, ...] = (),
                mapping: str | None = None) -> SpindleFit:
    """Fit M_s = M_I(n) + I·ṅ·2π/60 (spec §4 steps 3–4 with the idle torque free) to air
    runs by linear least squares (:func:`scipy.linalg.lstsq`): M_I piecewise linear
    between the twin's table speeds (one unknown per speed, hat functions), ṅ from a
    Savitzky–Golay derivative of the measured speed (:func:`scipy.signal.savgol_filter`).
    Raw logs are read with the MAP file *mapping* (default: each log's own).

    Raises
    ------
    InputError
        A file is not an air run (no torque or speed, too short).
    """
    Ms, ns, nds = [], [], []
    exp = params_mod.Experiment()
    for path in paths:
        M, n, nd, exp = _air_rows(path, overrides, mapping)
        Ms.append(M)
        ns.append(n)
        nds.append(nd)
    M = np.concatenate(Ms)
    n = np.concatenate(ns)
    nd = np.concatenate(nds)
    xs, ys = idle_table_arrays(exp.twin.idle_torque_table)
    # hat functions of linear interpolation with end values held (spec §4 step 4)
    hats = np.eye(xs.size)
    X = np.column_stack([np.interp(n, xs, hats[i]) for i in range(xs.size)]
                        + [nd * 2.0 * math.pi / 60.0])
    weight = X[:, :-1].sum(axis=0)
    visited = weight > 0.5
    cols = np.flatnonzero(np.append(visited, True))
    coef, *_ = scipy.linalg.lstsq(X[:, cols], M)
    full = np.append(ys, 0.0).astype(float)
    full[cols] = coef
    resid = M - X[:, cols] @ coef
    counts = tuple(int(c) for c in np.round(weight))
    table = tuple((float(x), float(y)) for x, y in zip(xs, full[:-1], strict=True))
    return SpindleFit(table, float(full[-1]), counts, float(np.sqrt(np.mean(resid ** 2))))


def spindle_fragment(fit: SpindleFit, n_files: int) -> str:
    """The CAL.toml of a spindle fit: ``[twin] inertia_kg_m2`` and ``idle_torque_table``."""
    header = (f"fswlog calibrate spindle: idle torque and inertia fitted on {n_files} air "
              "run(s) (docs/calibration.md). Apply with --calibration.")
    return fragment_toml({"twin": {"inertia_kg_m2": fit.inertia_kg_m2,
                                   "idle_torque_table": [list(r) for r in fit.idle_torque_table]}},
                         header)


# --- output -------------------------------------------------------------------------------


def _f(v: float, spec: str) -> str:
    return "-" if not math.isfinite(v) else format(v, spec)


def _correction_table(fit: CorrectionFit) -> str:
    head = ["weld", "alloy", "v [mm/min]", "F_z [kN]", "ΔM_w [N·m]", "RMSPE before [%]",
            "mean error before [K]", "RMSPE fitted [%]", "mean error fitted [K]"]
    if fit.cross_validated:
        head += ["ΔM held-out [N·m]", "RMSPE held-out [%]", "mean error held-out [K]",
                 "inside range", "generalises"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in fit.rows:
        cells = [r.id, r.alloy, f"{r.v_mm_min:g}", f"{r.F_z_n / 1000:g}",
                 f"{r.offset_nm:+.2f}", _f(r.rmspe_before_percent, ".2f"),
                 _f(r.bias_before_k, "+.1f"), _f(r.rmspe_fitted_percent, ".2f"),
                 _f(r.bias_fitted_k, "+.1f")]
        if fit.cross_validated:
            cells += [_f(r.predicted_nm, "+.2f"), _f(r.rmspe_held_out_percent, ".2f"),
                      _f(r.bias_held_out_k, "+.1f"), "yes" if r.inside_range else "no",
                      "yes" if r.generalises else "NO"]
        out.append("| " + " | ".join(cells) + " |")
    c = fit.campaign
    cells = ["campaign (mean)", "", "", "", "", _f(c["rmspe_before_percent"], ".2f"),
             _f(c["bias_before_k"], "+.1f"), _f(c["rmspe_fitted_percent"], ".2f"),
             _f(c["bias_fitted_k"], "+.1f")]
    if fit.cross_validated:
        cells += ["", _f(c["rmspe_held_out_percent"], ".2f"), _f(c["bias_held_out_k"], "+.1f"),
                  "", ""]
    out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _vars_of(obj: object) -> dict[str, object]:
    return {f.name: _nan_none(getattr(obj, f.name)) for f in dataclasses.fields(obj)}  # type: ignore[arg-type]


def _nan_none(v: object) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def format_correction(fit: CorrectionFit, fmt: str = "table") -> str:
    """A correction fit as a markdown ``table`` (before / fitted / held-out per weld and
    the campaign row) or as ``json`` (non-finite numbers as null)."""
    if fmt == "json":
        doc = {"calibration": dict(_vars_of(fit.calibration)),
               "rows": [_vars_of(r) for r in fit.rows], "campaign": fit.campaign,
               "notes": fit.notes}
        return json.dumps(doc, indent=2, ensure_ascii=False, default=_nan_none)
    return _correction_table(fit)


def format_spindle(fit: SpindleFit) -> str:
    """A spindle fit: the inertia and the residual, then the idle-torque table."""
    out = [f"inertia_kg_m2 = {fit.inertia_kg_m2:.6g}; rms residual "
           f"{fit.rms_residual_nm:.3f} N·m", "| n [1/min] | M_I [N·m] | samples |", "|---|---|---|"]
    for (n, m), c in zip(fit.idle_torque_table, fit.samples_per_speed, strict=True):
        out.append(f"| {n:g} | {m:.4f} | {c} |")
    return "\n".join(out)


__all__ = ["OFFSET_BRACKET_NM", "GENERALISE_TOLERANCE_K", "DERIVATIVE_WINDOW_S", "WeldPoint",
           "weld_offset", "fit_submodel", "calibration_sets", "fragment_toml",
           "write_fragment", "CorrectionRow", "CorrectionFit", "fit_correction",
           "correction_fragment", "SpindleFit", "fit_spindle", "spindle_fragment",
           "format_correction", "format_spindle"]
